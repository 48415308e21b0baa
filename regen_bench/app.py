"""Run one grid cell: load -> segment -> tune -> refit -> BIP library -> evaluate -> record.

This is the only module besides ``__main__`` that sees a Hydra ``DictConfig``;
it converts it to a :class:`~regen_bench.stages.CellSpec` of plain values.
A cell that fails is recorded as failed (status + reason), never raised, so
the rest of a sweep still runs. Finished cells are skipped on rerun.
"""

from __future__ import annotations

import contextlib
import logging
import os
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np
import pandas as pd

from regen_bench.stages import (STAGE_VERSIONS, CellSpec, baseline_metric_rows, basis_rows, derive_seed,
                                load_search, run_baselines_stage, run_library_stage, run_search_stage,
                                search_key)
from regen_bench.tracking.records import (FORMAT_VERSION, METRIC_COLUMNS, write_csv, write_examples,
                                          write_json, write_status)

__all__ = ["spec_from_config", "run_cell", "compute_cell"]

log = logging.getLogger("regen_bench")

DATA_META_KEYS = {"name", "loader", "target_fps", "observed_dofs", "controlled_dofs"}


def spec_from_config(cfg) -> CellSpec:
    """DictConfig -> CellSpec (validates the values a cell reads)."""
    from omegaconf import OmegaConf

    c = OmegaConf.to_container(cfg, resolve=True)
    prof, seg, model = c["profile"], c["segmentation"], c["model"]
    if model["kind"] not in ("mtl_rwae", "rwae_cl", "cl"):
        raise ValueError(f"model.kind must be mtl_rwae, rwae_cl or cl; got {model['kind']!r} "
                         f"(in conf/model/{model.get('name')}.yaml)")
    if seg["setting"] not in ("seg", "segw", "noseg"):
        raise ValueError(f"segmentation.setting must be seg, segw or noseg; got {seg['setting']!r}")
    recon, imq = str(model.get("recon", "sum")), str(model.get("imq_scale", "raw"))
    if recon not in ("sum", "mean") or imq not in ("raw", "dim"):
        raise ValueError(f"model.recon must be sum or mean and model.imq_scale raw or dim; got "
                         f"{recon!r}, {imq!r} (in conf/model/{model.get('name')}.yaml)")
    for k in ("epochs", "n_trials", "n_folds", "refit_seeds", "batch_size"):
        if int(prof[k]) < 1:
            raise ValueError(f"profile.{k} must be >= 1, got {prof[k]}")
    if int(prof["n_folds"]) < 2:
        raise ValueError(f"profile.n_folds must be >= 2 for cross-validation, got {prof['n_folds']}")
    return CellSpec(
        data=c["data"], setting=seg["setting"], zcv_threshold=seg.get("zcv_threshold"),
        segment_source=seg.get("segment_source", "auto"), model_name=model["name"],
        model_kind=model["kind"], hidden=int(model.get("hidden", 64)), bip=c["bip"], gate=c["gating"],
        space=c["tuning"]["space"], epochs=int(prof["epochs"]), batch_size=int(prof["batch_size"]),
        n_trials=int(prof["n_trials"]), n_folds=int(prof["n_folds"]),
        test_fraction=float(prof["test_fraction"]), refit_seeds=int(prof["refit_seeds"]),
        patience=prof.get("patience"), max_recordings=prof.get("max_recordings"), seed=int(c["seed"]),
        device=str(c["device"]), cache=bool(c["cache"]), storage=c["tuning"].get("storage"),
        sweeps=str(c["paths"]["sweeps"]), results=str(c["paths"]["results"]),
        sweep_name=str(c["sweep_name"]), segmentation_name=seg["name"],
        extra={"config": c, "torch_threads": int(c.get("torch_threads", 1)),
               "max_parallel_cells": int(c.get("max_parallel_cells", 2)),
               "progress": bool(c.get("progress", False)),
               "profile_name": prof["name"]}, recon=recon, imq_scale=imq)


@contextlib.contextmanager
def _cell_slot(root: Path, n_slots: int):
    """Hold one of ``n_slots`` machine-wide slots (a cap on concurrently computing cells)."""
    from filelock import FileLock, Timeout

    root.mkdir(parents=True, exist_ok=True)
    host = socket.gethostname()
    while True:
        for i in range(max(1, n_slots)):
            lock = FileLock(root / f"{host}-slot{i}.lock")
            try:
                lock.acquire(timeout=0)
            except Timeout:
                continue
            try:
                yield i
            finally:
                lock.release()
            return
        time.sleep(0.5)


def run_cell(cfg) -> float | None:
    """Hydra job body: run (or skip) one cell and write its record; returns the cell's seconds."""
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] %(message)s")
    spec = spec_from_config(cfg)
    out_dir = Path(spec.results) / spec.sweep_name / spec.cell
    done = _finished_seconds(out_dir)
    if done is not None:
        log.info("cell %s already done (%s); skipping", spec.cell, out_dir / "status.json")
        return done
    from regen_bench.nets import limit_threads

    limit_threads(spec.extra["torch_threads"])
    job_dir = _job_dir(spec)
    from filelock import FileLock

    cell_lock = FileLock(_ensure(Path(spec.sweeps) / "locks") / f"{spec.sweep_name}--{spec.cell}.lock")
    with cell_lock, _cell_slot(Path(spec.sweeps) / "slots", spec.extra["max_parallel_cells"]):
        done = _finished_seconds(out_dir)  # another process may have finished it while we waited
        if done is not None:
            log.info("cell %s was finished by another process; skipping", spec.cell)
            return done
        # a run killed mid-cell left its temporary record folder: nobody else owns it now
        for stale in out_dir.parent.glob(f".tmp-{spec.cell}-*"):
            log.info("removing %s left by an interrupted run", stale)
            shutil.rmtree(stale, ignore_errors=True)
        t0, started = time.perf_counter(), time.time()
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{spec.cell}-", dir=_ensure(out_dir.parent)))
        try:
            summary = compute_cell(spec, tmp, job_dir)
            seconds = time.perf_counter() - t0
            write_status(tmp, status="done", reason="", cell=spec.cell, sweep=spec.sweep_name,
                         seconds=seconds, axes=_axes(spec), started=started, finished=time.time())
            log.info("cell %s done in %.1f s (%s)", spec.cell, seconds, summary)
        except Exception as exc:  # recorded, not fatal: the sweep goes on
            seconds = time.perf_counter() - t0
            reason = f"{type(exc).__name__}: {exc}"
            log.error("cell %s failed: %s\n%s", spec.cell, reason, traceback.format_exc())
            for p in tmp.iterdir():
                if p.name != "record.json":
                    p.unlink()
            write_json(tmp / "record.json", _base_record(spec, None))
            write_status(tmp, status="failed", reason=reason, cell=spec.cell, sweep=spec.sweep_name,
                         seconds=seconds, axes=_axes(spec), started=started, finished=time.time())
        _publish(tmp, out_dir)
    return seconds


def _finished_seconds(out_dir: Path) -> float | None:
    """Seconds of a finished (done, current format) record in ``out_dir``, else None."""
    import json

    path = out_dir / "status.json"
    if not path.is_file():
        return None
    status = json.loads(path.read_text())
    if status.get("status") == "done" and status.get("format_version") == FORMAT_VERSION:
        return float(status.get("seconds", 0.0))
    return None


def _axes(spec: CellSpec) -> dict:
    return {"data": spec.data["name"], "segmentation": spec.segmentation_name, "model": spec.model_name}


def _ensure(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def _publish(tmp: Path, out_dir: Path) -> None:
    """Swap the finished temp dir into place (the old record, if any, is removed first)."""
    if out_dir.exists():
        old = out_dir.with_name(f".old-{out_dir.name}-{os.getpid()}")
        os.replace(out_dir, old)
        shutil.rmtree(old, ignore_errors=True)
    os.replace(tmp, out_dir)


def _job_dir(spec: CellSpec) -> Path:
    try:
        from hydra.core.hydra_config import HydraConfig

        return Path(HydraConfig.get().runtime.output_dir)
    except Exception:
        return Path(spec.sweeps) / spec.sweep_name / "runs" / spec.cell


def load_prepared(spec: CellSpec):
    """Load the dataset, subsample it per the profile, prepare it for the setting."""
    from regen_bench.data import load_dataset, prepare_dataset

    options = {k: v for k, v in spec.data.items() if k not in DATA_META_KEYS}
    ds = load_dataset(spec.data["loader"], **options)
    if spec.max_recordings and len(ds.recordings) > spec.max_recordings:
        ds = _subsample(ds, int(spec.max_recordings), spec.seed)
    kwargs = dict(setting=spec.setting, target_fps=float(spec.data.get("target_fps", 5.0)),
                  test_fraction=spec.test_fraction, n_folds=spec.n_folds, seed=spec.seed,
                  segment_source=spec.segment_source)
    if spec.zcv_threshold is not None:
        kwargs["zcv_threshold"] = float(spec.zcv_threshold)
    for key in ("observed_dofs", "controlled_dofs"):  # DOF names or indices to keep (null: all)
        if spec.data.get(key) is not None:
            kwargs[key] = list(spec.data[key])
    prep = prepare_dataset(ds, **kwargs)
    from regen_bench.cache import stage_key

    key_cfg = {"target_fps": kwargs["target_fps"], "test_fraction": spec.test_fraction,
               "n_folds": spec.n_folds, "max_recordings": spec.max_recordings}
    key_cfg.update({k: kwargs[k] for k in ("observed_dofs", "controlled_dofs") if k in kwargs})
    data_key = stage_key("data", "1", key_cfg,
                         fingerprint=ds.fingerprint(), seed=spec.seed)
    return ds, prep, data_key


def _subsample(ds, n: int, seed: int):
    """A deterministic class-balanced subset of ``n`` recordings (profile.max_recordings)."""
    rng = np.random.default_rng(derive_seed(seed, "subsample"))
    labels = np.array([r.label for r in ds.recordings])
    classes = np.unique(labels)
    per = int(np.ceil(n / len(classes)))
    keep = []
    for c in classes:
        idx = np.flatnonzero(labels == c)
        keep.extend(sorted(rng.permutation(idx)[:per].tolist()))
    keep = sorted(keep)[:n] if len(keep) > n else sorted(keep)
    return ds.with_recordings([ds.recordings[i] for i in keep])


def _storage(spec: CellSpec):
    from filelock import FileLock

    from regen_bench.tuning import open_storage

    root = Path(spec.sweeps) / "optuna"
    root.mkdir(parents=True, exist_ok=True)
    # an RDB schema created by two jobs at once races: create it under a machine-wide lock
    with FileLock(root / "storage.lock"):
        return open_storage(spec.storage, root / "journal.log")


def compute_cell(spec: CellSpec, out: Path, job_dir: Path) -> dict:
    """All stages of one cell; writes the record files into ``out``."""
    from regen_bench.cache import StageCache
    from regen_bench.evaluation import evaluate_networks
    from regen_bench.nets import SequenceSet, evaluate_rwae
    from regen_bench.pipeline import GateConfig, MtlPerception, RawPerception, ReGenPipeline, SeparatePerception
    from regen_bench.pipeline.artifacts import load_library, save_pipeline

    t_start = time.perf_counter()
    ds, prep, data_key = load_prepared(spec)
    kind = spec.model_kind
    if kind in ("mtl_rwae", "rwae_cl") and prep.observed[0].shape[1] != prep.controlled[0].shape[1]:
        raise ValueError(f"model {spec.model_name}: the shared RWAE encoder needs the same number of DOFs "
                         f"for both agents; data {spec.data['name']} has {prep.observed[0].shape[1]} observed "
                         f"and {prep.controlled[0].shape[1]} controlled (use model=cl)")
    cache = StageCache(Path(spec.sweeps) / "cache", enabled=spec.cache)
    storage = _storage(spec)
    stages = [{"stage": "prep", "key": prep.fingerprint, "reused": False, "seconds": 0.0}]
    roles = {"mtl_rwae": ["mtl"], "rwae_cl": ["rwae", "classifier"], "cl": ["classifier"]}[kind]
    searches = {}
    for role in roles:
        hit, key = run_search_stage(cache, spec, role, prep, data_key, storage)
        models, meta = load_search(hit)
        searches[role] = (models, meta, hit)
        stages.append({"stage": role, "key": key, "reused": bool(hit.reused),
                       "seconds": float(hit.meta.get("seconds", 0.0)), "wall_seconds": float(hit.seconds)})
    baselines, bhit, bkey = run_baselines_stage(cache, spec, prep)
    stages.append({"stage": "baselines", "key": bkey, "reused": bool(bhit.reused),
                   "seconds": float(bhit.meta.get("seconds", 0.0)), "wall_seconds": float(bhit.seconds)})
    gate = GateConfig(**{k: float(v) for k, v in spec.gate.items()})
    test = list(prep.test_idx)
    metric_rows, per_class_rows, confusion_rows, examples = baseline_metric_rows(spec, baselines), [], [], []
    basis = []
    for s in range(spec.refit_seeds):
        if kind == "mtl_rwae":
            net = searches["mtl"][0][s]
            perception, nets = MtlPerception(net), {"rwae": net}
            rep_key = f"{search_key(spec, 'mtl', data_key, prep.fingerprint)}/s{s}"
        elif kind == "rwae_cl":
            rwae, clf = searches["rwae"][0][s], searches["classifier"][0][s]
            perception, nets = SeparatePerception(rwae, clf), {"rwae": rwae, "classifier": clf}
            rep_key = f"{search_key(spec, 'rwae', data_key, prep.fingerprint)}/s{s}"
        else:
            clf = searches["classifier"][0][s]
            perception, nets = RawPerception(clf), {"classifier": clf}
            rep_key = "raw"
        if kind == "cl":
            obs_rep, ctl_rep = list(prep.observed), list(prep.controlled)
        else:
            enc = nets["rwae"]
            obs_rep = [enc.encode(x).astype(np.float64) for x in prep.observed]
            ctl_rep = [enc.encode(x).astype(np.float64) for x in prep.controlled]
        lhit, lkey = run_library_stage(cache, spec, prep, rep_key, data_key, obs_rep, ctl_rep)
        stages.append({"stage": "library", "key": lkey, "reused": bool(lhit.reused), "seed": s,
                       "seconds": float(lhit.meta.get("seconds", 0.0)), "wall_seconds": float(lhit.seconds)})
        library = load_library(lhit.path)
        basis.extend(basis_rows(spec, s, library))
        pipe = ReGenPipeline(perception, library, gate, prep.norm_observed, prep.norm_controlled)
        save_pipeline(job_dir / "pipeline" / f"seed{s}", kind=kind, library_dir=lhit.path, nets=nets,
                      observed_norm=prep.norm_observed, controlled_norm=prep.norm_controlled, gate=gate)
        # Table 4.3: network metrics on the test split
        probs = [perception.run(prep.observed[i])[1] for i in test]
        recon = float("nan")
        if kind != "cl":
            xs = [prep.observed[i] for i in test] + [prep.controlled[i] for i in test]
            ys = [prep.targets[i] for i in test] * 2
            recon = float(evaluate_rwae(nets["rwae"], SequenceSet.from_sequences(xs, ys))["recon_mse"])
        net_m, cm, scores = evaluate_networks(probs, [prep.targets[i] for i in test], prep.class_names, recon)
        for metric, value in net_m.items():
            metric_rows.append(_row(spec, s, "4.3", "nn", metric, value))
        for k, name in enumerate(prep.class_names):
            per_class_rows.append({"cell": spec.cell, "seed": s, "class": name,
                                   "precision": scores["precision"][k], "recall": scores["recall"][k],
                                   "f1": scores["f1"][k], "support": scores["support"][k]})
            for j, pname in enumerate(prep.class_names):
                confusion_rows.append({"cell": spec.cell, "seed": s, "true": name, "pred": pname,
                                       "value": cm[k, j]})
        # Table 4.4: pipeline metrics, optimal and NN classification
        pip_m, generated = _evaluate_pipeline_cached(cache, spec, pipe, prep, test, lkey, stages, s)
        for mode, mets in pip_m.items():
            for metric, value in mets.items():
                metric_rows.append(_row(spec, s, "4.4", mode, metric, value))
        if s == 0:
            examples = _examples(ds, prep, test, generated["nn"])
    _write_record(spec, out, ds, prep, searches, stages, metric_rows, per_class_rows, confusion_rows,
                  examples, time.perf_counter() - t_start)
    write_csv(out / "bip_basis.csv", pd.DataFrame(basis, columns=["cell", "seed", "class", "basis", "n_demos"]))
    cs = cache.stats()
    cache.close()
    return {"stages_reused": sum(st["reused"] for st in stages[1:]), "stages": len(stages) - 1,
            "cache": cs}


def _evaluate_pipeline_cached(cache, spec, pipe, prep, test, lkey, stages, seed):
    """NN metrics are computed per cell; optimal-classification metrics are a stage keyed by the library."""
    from regen_bench.cache import load_json, stage_key
    from regen_bench.evaluation import evaluate_pipeline

    args = dict(observed=[prep.observed[i] for i in test], controlled=[prep.controlled[i] for i in test],
                controlled_m=[prep.raw_controlled[i] for i in test],
                observed_m=[prep.raw_observed[i] for i in test],
                targets=[prep.targets[i] for i in test], fps=prep.fps)
    okey = stage_key("optimal", STAGE_VERSIONS["optimal"], {"gate": spec.gate, "level": spec.level},
                     inputs={"library": lkey}, fingerprint=lkey, seed=spec.seed)
    cached = cache.lookup("optimal", okey)
    results, generated = evaluate_pipeline(pipe, **args, modes=("nn",) if cached else ("optimal", "nn"))

    def compute(directory: Path):
        from regen_bench.cache import save_json

        save_json(directory / "optimal.json", results["optimal"])
        return {}

    hit = cache.get_or_compute("optimal", okey, compute)
    results["optimal"] = load_json(Path(hit.path) / "optimal.json")
    stages.append({"stage": "optimal", "key": okey, "reused": bool(hit.reused), "seed": seed,
                   "seconds": float(hit.meta.get("seconds", 0.0)), "wall_seconds": float(hit.seconds)})
    return results, generated


def _row(spec: CellSpec, seed: int, table: str, mode: str, metric: str, value) -> dict:
    return {"cell": spec.cell, "data": spec.data["name"], "segmentation": spec.segmentation_name,
            "model": spec.model_name, "seed": seed, "table": table, "classification": mode,
            "metric": metric, "value": float(value) if value is not None else float("nan")}


def _examples(ds, prep, test, generated_nn):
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


def _environment() -> dict:
    import importlib.metadata as md

    versions = {}
    for pkg in ("regen_bench", "numpy", "scipy", "torch", "optuna", "hydra-core", "pandas"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = None
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        rev = None
    gpu = None
    try:
        import torch

        if torch.cuda.is_available():
            gpu = torch.cuda.get_device_name(0)
    except Exception:
        gpu = None
    return {"versions": versions, "git_revision": rev, "python": sys.version.split()[0],
            "platform": platform.platform(), "cpu": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "gpu": gpu, "host": socket.gethostname()}


def _base_record(spec: CellSpec, ds) -> dict:
    return {"format_version": FORMAT_VERSION, "cell": spec.cell, "sweep": spec.sweep_name,
            "axes": _axes(spec),
            "config": spec.extra.get("config", {}), "seed": spec.seed,
            "refit_seeds": [derive_seed(spec.seed, "refit", s) for s in range(spec.refit_seeds)],
            "search_space": spec.space, "environment": _environment(),
            "dataset": None if ds is None else {"fingerprint": ds.fingerprint(), "name": spec.data["name"],
                                                "recordings": len(ds.recordings), "fps": ds.fps}}


def _write_record(spec, out, ds, prep, searches, stages, metric_rows, per_class_rows, confusion_rows,
                  examples, seconds):
    from regen_bench.segmentation import zcv_signals

    rec = _base_record(spec, ds)
    best = {}
    trial_rows, hist_rows = [], []
    for role, (_, meta, _) in searches.items():
        name = {"mtl": "rwae", "rwae": "rwae", "classifier": "classifier"}[role]
        params = dict(meta["best"]["params"])
        if role == "classifier":
            params = {k: v for k, v in params.items() if k in ("lr", "dropout")}
        best[name] = params
        for t in meta["trials"]:
            row = {"cell": spec.cell, "role": role, "trial": t["trial"], "state": t["state"],
                   "value": t["value"], "reason": t["reason"]}
            row.update({f"param_{k}": v for k, v in sorted(t["params"].items())})
            row.update({f"fold_{i}": v for i, v in enumerate(t["folds"])})
            trial_rows.append(row)
        for h in meta["history"]:
            hist_rows.append({"cell": spec.cell, **h})
    rec.update({"best_params": best, "classes": list(prep.class_names), "class_names": list(prep.class_names),
                "class_cyclic": [bool(c) for c in prep.class_cyclic],
                "interaction_names": list(prep.interaction_names), "stages": stages,
                "timings": {"cell_seconds": seconds}, "fps": prep.fps,
                "split": {"train": len(prep.train_idx), "test": len(prep.test_idx)}})
    write_json(out / "record.json", rec)
    write_csv(out / "metrics.csv", pd.DataFrame(metric_rows, columns=METRIC_COLUMNS))
    write_csv(out / "per_class.csv", pd.DataFrame(per_class_rows))
    write_csv(out / "confusion.csv", pd.DataFrame(confusion_rows))
    write_csv(out / "trials.csv", pd.DataFrame(trial_rows))
    hist = pd.DataFrame(hist_rows)
    cols = ["cell", "seed", "role", "epoch", "split", "loss", "recon", "mmd", "cel"]
    write_csv(out / "history.csv", hist.reindex(columns=cols))
    dist = []
    for i in range(len(prep.targets)):
        dist.append(("interaction", prep.interaction_names[int(prep.interaction[i])], len(prep.targets[i])))
    dist_rows = pd.DataFrame(dist, columns=["level", "class", "timesteps"]).groupby(
        ["level", "class"], sort=True)["timesteps"].sum().reset_index()
    if spec.level == "segment":
        counts = np.bincount(np.concatenate(prep.targets), minlength=len(prep.class_names))
        dist_rows = pd.concat([dist_rows, pd.DataFrame({"level": "segment", "class": list(prep.class_names),
                                                        "timesteps": counts})], ignore_index=True)
    dist_rows.insert(0, "cell", spec.cell)
    write_csv(out / "class_distribution.csv", dist_rows)
    # Figure 3.2: the zero-velocity segmentation of one DOF of one training recording
    r = int(prep.train_idx[0])
    dof = int(np.argmax(np.var(prep.raw_observed[r], axis=0)))
    sig = zcv_signals(prep.observed[r][:, dof], _zcv_threshold(spec))
    write_csv(out / "zcv_example.csv", _zcv_frame(sig))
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


def _zcv_threshold(spec: CellSpec) -> float:
    if spec.zcv_threshold is not None:
        return float(spec.zcv_threshold)
    from regen_bench.segmentation import DEFAULT_ZCV_THRESHOLD

    return float(DEFAULT_ZCV_THRESHOLD)


def _zcv_frame(sig) -> pd.DataFrame:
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
