"""A cell's record files: environment capture, record.json and the tidy CSVs (no Hydra here).

The file layout is documented in :mod:`regen_bench.tracking.records`; this
module turns a computed cell (its spec, dataset, prepared data, searches,
stages and metric rows) into those files.
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from regen_bench.tracking.records import (FIGURE_FLOAT_FORMAT, FORMAT_VERSION, METRIC_COLUMNS, write_csv,
                                          write_examples, write_json)

__all__ = ["cell_axes", "capture_environment", "git_state", "CODE_PATHS", "base_record", "write_record", "select_examples",
           "zcv_frame", "write_per_recording", "write_kfold_record", "pool_fold_metrics"]

# stage: refit (seed = refit seed) or search (trial x fold; seed empty); records before issue 24: refits only
_HISTORY_COLUMNS = ["cell", "seed", "role", "epoch", "split", "loss", "recon", "mmd", "cel", "stage", "trial", "fold"]


def cell_axes(spec) -> dict:
    """The grid axes of a cell: data, segmentation and model (recogniser) names, the BIP filter and
    library, the generator."""
    return {"data": spec.data["name"], "segmentation": spec.segmentation_name, "model": spec.model_name,
            "filter": str(spec.bip.get("filter", "ekf")), "library": str(spec.bip.get("library", "per_class")),
            "generator": spec.generator_name}


#: what decides the numbers: uncommitted changes here make a record's git revision not its code
CODE_PATHS = ("regen_bench", "conf", "pyproject.toml")


def git_state(where: Path) -> tuple[str | None, bool | None]:
    """``(HEAD revision, whether the tracked files of CODE_PATHS differ from it)`` of the checkout
    holding ``where``; ``(None, None)`` outside git. Untracked and ignored files (results/, sweeps/)
    do not count."""
    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", *args], capture_output=True, text=True, timeout=10, cwd=where)
    try:
        rev = git("rev-parse", "HEAD").stdout.strip() or None
        if rev is None:
            return None, None
        # ":/" pathspecs are relative to the checkout's top, wherever ``where`` lies in it
        status = git("status", "--porcelain", "--untracked-files=no", "--", *(f":/{p}" for p in CODE_PATHS))
        return rev, (bool(status.stdout.strip()) if status.returncode == 0 else None)
    except (OSError, subprocess.SubprocessError):
        return None, None


def capture_environment(code_dir: Path | None = None) -> dict:
    """Package versions, git revision, Python, platform, CPU/GPU and host of this process.

    code_dir: where the git state is read (default: this package's folder)."""
    import importlib.metadata as md

    versions = {}
    for pkg in ("regen_bench", "numpy", "scipy", "torch", "optuna", "hydra-core", "pandas"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = None
    rev, dirty = git_state(Path(__file__).resolve().parent if code_dir is None else Path(code_dir))
    gpu = None
    try:
        import torch

        if torch.cuda.is_available():
            gpu = torch.cuda.get_device_name(0)
    except (ImportError, RuntimeError):
        gpu = None
    return {"versions": versions, "git_revision": rev, "git_dirty": dirty, "python": sys.version.split()[0],
            "platform": platform.platform(), "cpu": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "gpu": gpu, "host": socket.gethostname()}


def base_record(spec, ds) -> dict:
    """The part of record.json known before (or without) computing: config, seeds, environment."""
    from regen_bench.stages import derive_seed

    return {"format_version": FORMAT_VERSION, "cell": spec.cell, "sweep": spec.sweep_name,
            "axes": cell_axes(spec),
            "config": spec.extra.get("config", {}), "seed": spec.seed,
            "refit_seeds": [derive_seed(spec.seed, "refit", s) for s in range(spec.refit_seeds)],
            "search_space": spec.space, "environment": capture_environment(),
            "dataset": None if ds is None else {"fingerprint": ds.fingerprint(), "name": spec.data["name"],
                                                "recordings": len(ds.recordings), "fps": ds.fps}}


def _search_rows(spec, searches) -> tuple[dict, list, list]:
    """(best params per network, trials.csv rows, history.csv rows) of the cell's searches."""
    best, trial_rows, hist_rows = {}, [], []
    for role, (_, meta, _) in searches.items():
        name = {"mtl": "rwae", "rwae": "rwae", "classifier": "classifier"}.get(role, role)  # + generator stages
        params = dict(meta["best"]["params"])
        if role == "classifier":
            params = {k: v for k, v in params.items() if k in ("lr", "dropout")}
        best[name] = params
        for t in meta["trials"]:
            row = {"cell": spec.cell, "role": role, "trial": t["trial"], "state": t["state"],
                   "value": t["value"], "reason": t["reason"]}
            row.update({f"param_{k}": v for k, v in sorted(t["params"].items())})
            row.update({f"fold_{i}": v for i, v in enumerate(t["folds"])})
            row.update({f"best_epoch_{i}": v for i, v in enumerate(t.get("best_epochs") or [])})
            trial_rows.append(row)
        for h in meta["history"]:  # the refits, then every search trial x fold (issue 24)
            hist_rows.append({"cell": spec.cell, "stage": "refit", **h})
        for h in (meta.get("search_history", []) if _learning_curves(spec) == "all" else []):
            hist_rows.append({"cell": spec.cell, "stage": "search", **h})
    return best, trial_rows, hist_rows


def _learning_curves(spec) -> str:
    """``records.learning_curves`` of the cell (``all`` where absent)."""
    return str(((spec.extra.get("config") or {}).get("records") or {}).get("learning_curves") or "all")


def _class_distribution(spec, prep) -> pd.DataFrame:
    """Timesteps per interaction class (and per segment class when segmented)."""
    dist = []
    for i in range(len(prep.targets)):
        dist.append(("interaction", prep.interaction_names[int(prep.interaction[i])], len(prep.targets[i])))
    rows = pd.DataFrame(dist, columns=["level", "class", "timesteps"]).groupby(
        ["level", "class"], sort=True)["timesteps"].sum().reset_index()
    if spec.level == "segment":
        counts = np.bincount(np.concatenate(prep.targets), minlength=len(prep.class_names))
        rows = pd.concat([rows, pd.DataFrame({"level": "segment", "class": list(prep.class_names),
                                              "timesteps": counts})], ignore_index=True)
    rows.insert(0, "cell", spec.cell)
    return rows


def _zcv_threshold(spec) -> float:
    if spec.zcv_threshold is not None:
        return float(spec.zcv_threshold)
    from regen_bench.segmentation import DEFAULT_ZCV_THRESHOLD

    return float(DEFAULT_ZCV_THRESHOLD)


def _write_examples(out: Path, prep, examples) -> None:
    edges = None
    try:
        from regen_bench.data import skeleton_edges

        if prep.raw_observed[0].shape[1] == 45:
            edges = np.asarray(skeleton_edges())
    except ImportError:
        edges = None
    write_examples(out / "examples.npz", examples, fps=prep.fps,
                   dof_names_observed=list(prep.dof_names_observed) if prep.dof_names_observed else None,
                   dof_names_controlled=list(prep.dof_names_controlled) if prep.dof_names_controlled else None,
                   skeleton_edges=edges)


def write_per_recording(out: Path, rows: list[dict]) -> None:
    """per_recording.csv: the long-format per test recording values (columns in
    :mod:`regen_bench.tracking.records`), sorted by classification, metric, fold, seed, recording."""
    from regen_bench.evaluation.recording_metrics import PER_RECORDING_COLUMNS

    frame = pd.DataFrame(rows, columns=PER_RECORDING_COLUMNS)
    frame = frame.sort_values(["classification", "metric", "fold", "seed", "recording"], kind="stable")
    write_csv(out / "per_recording.csv", frame.reset_index(drop=True))


def pool_fold_metrics(fold_rows: pd.DataFrame, test_frames: dict[int, int]) -> pd.DataFrame:
    """metrics.csv rows of a K-fold cell from its per-fold rows (``METRIC_COLUMNS`` + ``fold``).

    Per (seed, table, classification, metric), the mean of the folds' values weighted by each
    fold's test frames ``test_frames[fold]``: for every metric that is a mean over test frames
    (accuracy, CEL, the MSEs, coverage) exactly the value over all test recordings at once; for
    the others (balanced accuracy, macro F1, time percentiles, realtime margin) the frame-weighted
    mean of the fold values. NaN fold values are left out (all NaN: NaN).
    """
    frame = fold_rows.copy()
    frame["weight"] = frame["fold"].map(test_frames).astype(float)
    frame.loc[~np.isfinite(frame["value"]), "weight"] = 0.0
    frame["weighted"] = frame["value"].fillna(0.0) * frame["weight"]
    keys = [c for c in METRIC_COLUMNS if c != "value"]
    g = frame.groupby(keys, sort=False, dropna=False)[["weighted", "weight"]].sum().reset_index()
    g["value"] = np.where(g["weight"] > 0, g["weighted"] / g["weight"].where(g["weight"] > 0, 1.0), np.nan)
    return g[METRIC_COLUMNS].sort_values(_ROW_ORDER, kind="stable").reset_index(drop=True)


_ROW_ORDER = ["seed", "table", "classification", "metric"]


def _with_fold(rows: list[dict], fold: int) -> list[dict]:
    return [{**r, "fold": int(fold)} for r in rows]


def write_kfold_record(spec, out: Path, folds: list[dict], search: str, seconds: float) -> None:
    """The record of a cell over K outer folds (``folds``: per fold ``ds, prep, searches, stages,
    rows, examples`` as :func:`regen_bench.cell._compute_fold` returns them); the layout is in
    :mod:`regen_bench.tracking.records`."""
    first = folds[0]
    rows = {name: [r for k, f in enumerate(folds) for r in _with_fold(f["rows"][name], k)]
            for name in ("metrics", "per_class", "confusion")}
    # a cached stage adds its rows in another order than a computed one: sorted, resumes match
    fold_rows = pd.DataFrame(rows["metrics"], columns=METRIC_COLUMNS + ["fold"]).sort_values(
        ["fold"] + _ROW_ORDER, kind="stable").reset_index(drop=True)
    frames = {k: int(sum(len(f["prep"].targets[i]) for i in f["prep"].test_idx)) for k, f in enumerate(folds)}
    pooled = pool_fold_metrics(fold_rows, frames)
    stages = [{**st, "fold": k} for k, f in enumerate(folds) for st in f["stages"]]
    per_fold = [_search_rows(spec, f["searches"]) for f in folds]  # (best, trials, history) per fold
    trials = [r for k, (_, t, _) in enumerate(per_fold) for r in _with_fold(t, k)]
    # history's "fold" is the search's inner CV fold: the outer one goes into "outer_fold"
    history = [{**r, "outer_fold": k} for k, (_, _, h) in enumerate(per_fold) for r in h]
    write_record(spec, out, first["ds"], first["prep"], first["searches"], stages,
                 {**rows, "metrics": pooled.to_dict("records")}, first["examples"], seconds,
                 extra={"outer_folds": {"k": len(folds), "search": search, "folds": [
                     {"fold": k, "train": len(f["prep"].train_idx), "test": len(f["prep"].test_idx),
                      "test_frames": frames[k], "test_recordings": [int(i) for i in f["prep"].test_idx],
                      "best_params": per_fold[k][0]} for k, f in enumerate(folds)]}},
                 search_tables=(trials, pd.DataFrame(history).reindex(columns=_HISTORY_COLUMNS + ["outer_fold"])))
    write_csv(out / "fold_metrics.csv", fold_rows)


def write_record(spec, out: Path, ds, prep, searches, stages, rows: dict, examples, seconds: float,
                 extra: dict | None = None, search_tables: tuple | None = None) -> None:
    """Write record.json and the tidy files of a computed cell into ``out``.

    ``rows``: ``{"metrics", "per_class", "confusion"}`` lists of row dicts;
    ``searches``: ``{role: (models, search.json dict, CacheHit)}``; ``extra``: more record.json keys;
    ``search_tables``: ``(trials.csv rows, history.csv frame)`` to write instead of ``searches``'
    (the K outer folds' own, :func:`write_kfold_record`).
    """
    from regen_bench.segmentation import zcv_signals

    rec = base_record(spec, ds)
    best, trial_rows, hist_rows = _search_rows(spec, searches)
    rec.update({"best_params": best, "classes": list(prep.class_names), "class_names": list(prep.class_names),
                "class_cyclic": [bool(c) for c in prep.class_cyclic],
                "interaction_names": list(prep.interaction_names), "stages": stages,
                "timings": {"cell_seconds": seconds}, "fps": prep.fps,
                "split": {"train": len(prep.train_idx), "test": len(prep.test_idx)},
                "segmentation": prep.segmentation, "frame": ds.meta.get("frame"),
                # tuning.refit_epochs and the MTL / RWAE loss balance (issue 24), per network role
                "refit_epochs": {r: m.get("refit_epochs") for r, (_, m, _) in searches.items()},
                "loss_shares": {r: m.get("loss_shares") for r, (_, m, _) in searches.items() if r != "classifier"}})
    rec.update(extra or {})
    write_json(out / "record.json", rec)
    if ds.meta.get("frame_transforms"):  # per recording: p' = R (p - o), so a robot can map back
        transforms = ds.meta["frame_transforms"]
        write_json(out / "frames.json", {r.name: transforms[r.name].to_dict() for r in ds.recordings
                                         if r.name in transforms})
    write_csv(out / "metrics.csv", pd.DataFrame(rows["metrics"], columns=METRIC_COLUMNS))
    write_csv(out / "per_class.csv", pd.DataFrame(rows["per_class"]))
    write_csv(out / "confusion.csv", pd.DataFrame(rows["confusion"]))
    trials, history = search_tables or (trial_rows, pd.DataFrame(hist_rows).reindex(columns=_HISTORY_COLUMNS))
    write_csv(out / "trials.csv", pd.DataFrame(trials))
    write_csv(out / "history.csv", history, float_format=FIGURE_FLOAT_FORMAT)
    write_csv(out / "class_distribution.csv", _class_distribution(spec, prep))
    # Figure 3.2: the zero-velocity segmentation of one DOF of one training recording
    r = int(prep.train_idx[0])
    dof = int(np.argmax(np.var(prep.raw_observed[r], axis=0)))
    write_csv(out / "zcv_example.csv", zcv_frame(zcv_signals(prep.observed[r][:, dof], _zcv_threshold(spec))))
    _write_examples(out, prep, examples)


def select_examples(prep, test, generated_nn) -> list[dict]:
    """One test interaction per interaction class (metres)."""
    out, seen = [], set()
    for j, i in enumerate(test):
        c = int(prep.interaction[i])
        if c in seen:
            continue
        seen.add(c)
        out.append({"name": f"test{i}", "class": prep.interaction_names[c],
                    "observed": prep.raw_observed[i], "recorded": prep.raw_controlled[i],
                    "generated": generated_nn[j],
                    "labels": np.array([prep.class_names[k] for k in prep.targets[i]])})
    return out


def zcv_frame(sig) -> pd.DataFrame:
    """Figure 3.2 signals as a tidy frame: t, position, velocity, threshold, event."""
    pos = np.asarray(sig.position)
    vel = np.asarray(sig.velocity)
    thr = float(sig.threshold)
    enter = np.asarray(sig.entries, dtype=int)
    exit_ = np.asarray(sig.exits, dtype=int)
    n = min(len(pos), len(vel))
    event = np.array([""] * n, dtype=object)
    event[enter[enter < n]] = "enter"
    event[exit_[exit_ < n]] = "exit"
    return pd.DataFrame({"t": np.arange(n), "position": pos[:n], "velocity": vel[:n],
                         "threshold": thr, "event": event})
