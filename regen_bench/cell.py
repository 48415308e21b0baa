"""One grid cell's computation: load -> prepare -> search + refit -> BIP library -> evaluate -> record.

No Hydra here: everything is read from a :class:`~regen_bench.stages.CellSpec`.
The stages themselves (and their cache keys) live in :mod:`regen_bench.stages`,
the metric rows in :mod:`regen_bench.evaluation.cell_metrics` and the record
files in :mod:`regen_bench.tracking.cell_record`.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from regen_bench.baseline_stage import (baseline_metric_rows, baseline_recording_rows, basis_rows,
                                       run_baselines_stage)
from regen_bench.nets.agents import CONTROLLED, OBSERVED
from regen_bench.library_stage import run_library_stage
from regen_bench.stages import (CellSpec, derive_seed, load_search, model_agent_dofs, model_input,
                                run_search_stage, search_key)

__all__ = ["DATA_META_KEYS", "outer_plan", "classification_recording_rows", "load_prepared", "subsample_recordings", "open_cell_storage",
           "compute_cell"]

log = logging.getLogger("regen_bench")

#: keys of the ``data`` group that describe the dataset instead of being loader options
DATA_META_KEYS = {"name", "loader", "target_fps", "observed_dofs", "controlled_dofs"}

_ROLES = {"mtl_rwae": ["mtl"], "rwae_cl": ["rwae", "classifier"], "cl": ["classifier"], "linear": []}


def outer_plan(spec: CellSpec) -> tuple[int, str]:
    """``(evaluation.outer_folds, evaluation.outer_search)`` of the cell (absent: ``(1, "each")``)."""
    ev = (spec.extra.get("config") or {}).get("evaluation") or {}
    return int(ev.get("outer_folds", 1)), str(ev.get("outer_search", "each"))


def load_prepared(spec: CellSpec, fold: int = 0):
    """Load the dataset, subsample it per the profile, prepare it for the setting (outer fold
    ``fold`` of ``evaluation.outer_folds`` when that is > 1).

    Returns ``(dataset, prepared, data_key)``.
    """
    from regen_bench.cache import stage_key
    from regen_bench.data import load_dataset, prepare_dataset

    options = {k: v for k, v in spec.data.items() if k not in DATA_META_KEYS}
    ds = load_dataset(spec.data["loader"], **options)
    if spec.max_recordings and len(ds.recordings) > spec.max_recordings:
        ds = subsample_recordings(ds, int(spec.max_recordings), spec.seed)
    kwargs = dict(setting=spec.setting, target_fps=float(spec.data.get("target_fps", 5.0)),
                  test_fraction=spec.test_fraction, n_folds=spec.n_folds, seed=spec.seed,
                  segment_source=spec.segment_source)
    if spec.zcv_threshold is not None:
        kwargs["zcv_threshold"] = float(spec.zcv_threshold)
    seg_cfg = spec.extra.get("config", {}).get("segmentation", {})
    for key in ("zcv_method", "label_file"):  # segmentation.zcv_method / segmentation.label_file
        if seg_cfg.get(key) is not None:
            kwargs[key] = seg_cfg[key]
    for key in ("observed_dofs", "controlled_dofs"):  # DOF names or indices to keep (null: all)
        if spec.data.get(key) is not None:
            kwargs[key] = list(spec.data[key])
    n_outer = outer_plan(spec)[0]
    if n_outer > 1:  # the fold enters the keys only here: single-split keys stay as they were
        kwargs.update(outer_folds=n_outer, outer_fold=int(fold))
    prep = prepare_dataset(ds, **kwargs)
    key_cfg = {"target_fps": kwargs["target_fps"], "test_fraction": spec.test_fraction,
               "n_folds": spec.n_folds, "max_recordings": spec.max_recordings}
    key_cfg.update({k: kwargs[k] for k in ("observed_dofs", "controlled_dofs", "outer_folds", "outer_fold")
                    if k in kwargs})
    data_key = stage_key("data", "1", key_cfg, fingerprint=ds.fingerprint(), seed=spec.seed)
    return ds, prep, data_key


def subsample_recordings(ds, n: int, seed: int):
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


def open_cell_storage(spec: CellSpec):
    """The Optuna storage of the cell's studies (``tuning.storage`` or a journal under sweeps/)."""
    from filelock import FileLock

    from regen_bench.tuning import open_storage

    root = Path(spec.sweeps) / "optuna"
    root.mkdir(parents=True, exist_ok=True)
    # an RDB schema created by two jobs at once races: create it under a machine-wide lock
    with FileLock(root / "storage.lock", fallback_to_soft=False):
        return open_storage(spec.storage, root / "journal.log")


def _check_agent_layers(spec: CellSpec, prep) -> None:
    """``model.agent_layers`` on this data (ValueError: ``never`` with unequal DOFs); logs the choice."""
    try:
        agent_dofs = model_agent_dofs(spec, prep)
    except ValueError as exc:
        raise ValueError(f"model {spec.model_name}, data {spec.data['name']}: {exc}") from None
    if agent_dofs is not None:
        log.info("%s: agent-specific RWAE input/output layers (observed %d DOFs, controlled %d)",
                 spec.cell, *agent_dofs)


def _stage_row(stage: str, key: str, hit, **extra) -> dict:
    imported = (hit.meta.get("result") or {}).get("imported_from")  # networks=reference
    return {"stage": stage, "key": key, "reused": bool(hit.reused), **extra,
            **({"imported": imported} if imported else {}),
            "seconds": float(hit.meta.get("seconds", 0.0)), "wall_seconds": float(hit.seconds)}


def _perception_for_seed(spec: CellSpec, searches: dict, s: int, data_key: str, prep):
    """(perception, nets by role, representation key) of refit seed ``s``."""
    from regen_bench.pipeline import MtlPerception, RawPerception, SeparatePerception

    kind, mode = spec.model_kind, model_input(spec)
    if kind == "linear":  # recognizer=linear: the baselines' causal logistic regression (no search)
        from regen_bench.methods.cell_hooks import linear_perception
        return linear_perception(prep), {}, "raw"
    agents = model_agent_dofs(spec, prep)
    if kind == "mtl_rwae":
        net = searches["mtl"][0][s]
        return (MtlPerception(net, mode), {"rwae": net},
                f"{search_key(spec, 'mtl', data_key, prep.fingerprint, agents)}/s{s}")
    if kind == "rwae_cl":
        rwae, clf = searches["rwae"][0][s], searches["classifier"][0][s]
        return (SeparatePerception(rwae, clf, mode), {"rwae": rwae, "classifier": clf},
                f"{search_key(spec, 'rwae', data_key, prep.fingerprint, agents)}/s{s}")
    clf = searches["classifier"][0][s]
    return RawPerception(clf, mode), {"classifier": clf}, "raw"


def _representations(perception, nets: dict, prep):
    """Per-recording (observed, controlled) trajectories the BIPs see: latent, or raw for CL only."""
    if "rwae" not in nets:
        return list(prep.observed), list(prep.controlled)
    enc, net_input = nets["rwae"], perception.network_input  # model.input, each agent from its own x_0
    return ([enc.encode(net_input(x), agent=OBSERVED).astype(np.float64) for x in prep.observed],
            [enc.encode(net_input(x), agent=CONTROLLED).astype(np.float64) for x in prep.controlled])


def classification_recording_rows(spec, s, perception, prep, test) -> list[dict]:
    """per_recording.csv rows of Table 4.3's NN accuracy and CEL, one per test recording."""
    from regen_bench.evaluation.recording_metrics import classification_values, recording_rows

    probs = [perception.run(prep.observed[i])[1] for i in test]
    values = classification_values(probs, [prep.targets[i] for i in test])
    return recording_rows(spec.cell, s, "nn", [int(i) for i in test], values)


def _evaluate_seed(spec, cache, s, searches, prep, data_key, job_dir, stages, rows):
    """Library stage, saved pipeline and both tables' metrics of refit seed ``s``; returns NN generations."""
    from regen_bench.evaluation.cell_metrics import (evaluate_pipeline_cached, network_rows, phase_trace_rows,
                                                     pipeline_rows)
    from regen_bench.pipeline import GateConfig, ReGenPipeline
    from regen_bench.pipeline.artifacts import load_library, save_pipeline

    perception, nets, rep_key = _perception_for_seed(spec, searches, s, data_key, prep)
    if spec.generator_name != "bip":  # generator=promp | regressor | a factory's (regen_bench.methods)
        from regen_bench.methods.cell_hooks import evaluate_generator_seed
        return evaluate_generator_seed(spec, s, perception, nets, prep, searches, rows)
    obs_rep, ctl_rep = _representations(perception, nets, prep)
    lhit, lkey = run_library_stage(cache, spec, prep, rep_key, data_key, obs_rep, ctl_rep, perception)
    stages.append(_stage_row("library", lkey, lhit, seed=s))
    gate = GateConfig(**{k: float(v) for k, v in spec.gate.items()})
    library = load_library(lhit.path)
    rows["basis"].extend(basis_rows(spec, s, library))
    pipe = ReGenPipeline(perception, library, gate, prep.norm_observed, prep.norm_controlled)
    if nets:  # a network pipeline (load_pipeline rebuilds it); recognizer=linear has no checkpoint to save
        save_pipeline(job_dir / "pipeline" / f"seed{s}", kind=spec.model_kind, library_dir=lhit.path, nets=nets,
                      observed_norm=prep.norm_observed, controlled_norm=prep.norm_controlled, gate=gate,
                      input_mode=perception.input_mode)
    test = list(prep.test_idx)
    for name, part in network_rows(spec, s, perception, nets, prep, test).items():  # Table 4.3
        rows[name].extend(part)
    rows["per_recording"].extend(classification_recording_rows(spec, s, perception, prep, test))
    # Table 4.4: pipeline metrics, optimal and NN classification
    pip_m, generated = evaluate_pipeline_cached(cache, spec, pipe, prep, test, lkey, stages, s)
    metric_rows, recording_rows = pipeline_rows(spec, s, pip_m, test)
    rows["metrics"].extend(metric_rows)
    rows["per_recording"].extend(recording_rows)  # per_recording.csv (BIP MSE, phase MAE, locked)
    rows["phase_trace"].extend(phase_trace_rows(spec, s, pip_m, prep, test))
    return generated["nn"]


def _compute_fold(spec: CellSpec, fold: int, cache, storage, job_dir: Path, fixed: dict | None = None) -> dict:
    """Every stage of one outer fold (the whole cell when there is one split): its dataset,
    prepared data, searches, stage rows, record rows and examples. fixed: ``{role: (params, best epochs)}`` to
    refit without a search (``evaluation.outer_search=first``)."""
    from regen_bench.tracking.cell_record import select_examples

    ds, prep, data_key = load_prepared(spec, fold)
    _check_agent_layers(spec, prep)
    stages = [{"stage": "prep", "key": prep.fingerprint, "reused": False, "seconds": 0.0}]
    searches = {}
    for role in _ROLES[spec.model_kind]:
        hit, key = run_search_stage(cache, spec, role, prep, data_key, storage,
                                    fixed_params=None if fixed is None else fixed[role][0],
                                    fixed_epochs=None if fixed is None else fixed[role][1])
        models, meta = load_search(hit)
        searches[role] = (models, meta, hit)
        stages.append(_stage_row(role, key, hit))
    from regen_bench.methods.cell_hooks import run_generator_stages
    searches.update(run_generator_stages(cache, spec, prep, data_key, storage, stages))  # generator=regressor
    # baselines of this dataset x setting (shared by the three models), beside the configuration's rows
    baselines, bhit, bkey = run_baselines_stage(cache, spec, prep)
    stages.append(_stage_row("baselines", bkey, bhit))
    from regen_bench.evaluation.cell_metrics import baseline_median_rows
    from regen_bench.evaluation.cell_metrics import trajectory_baseline_rows

    per_rec = trajectory_baseline_rows(spec, prep, list(prep.test_idx))  # hold / class_mean per recording
    rows = {"metrics": baseline_metric_rows(spec, baselines) + baseline_median_rows(spec, per_rec),
            "per_class": [], "confusion": [], "basis": [], "phase_trace": [],
            "per_recording": baseline_recording_rows(spec, baselines, prep) + per_rec}  # + linear / majority
    examples = []
    for s in range(spec.refit_seeds):
        generated_nn = _evaluate_seed(spec, cache, s, searches, prep, data_key, job_dir, stages, rows)
        if s == 0:
            examples = select_examples(prep, list(prep.test_idx), generated_nn)
    for row in rows["per_recording"] + rows["phase_trace"]:
        row["fold"] = int(fold)
    return {"ds": ds, "prep": prep, "searches": searches, "stages": stages, "rows": rows, "examples": examples}


def compute_cell(spec: CellSpec, out: Path, job_dir: Path) -> dict:
    """All stages of one cell (of each outer fold); writes the record files into ``out``; returns
    a short summary."""
    from regen_bench.cache import StageCache
    from regen_bench.tracking.cell_record import write_kfold_record, write_per_recording, write_record

    t_start = time.perf_counter()
    cache = StageCache(Path(spec.sweeps) / "cache", enabled=spec.cache)
    storage = open_cell_storage(spec)
    n_outer, search_mode = outer_plan(spec)
    if n_outer == 1:
        f = _compute_fold(spec, 0, cache, storage, job_dir)
        write_record(spec, out, f["ds"], f["prep"], f["searches"], f["stages"], f["rows"], f["examples"],
                     time.perf_counter() - t_start)
        _write_basis(out, f["rows"]["basis"])
        folds, stages = [f], f["stages"]
    else:
        folds, fixed = [], None
        for k in range(n_outer):  # each fold a cell of its own in the cache: a rerun resumes per fold
            folds.append(_compute_fold(spec, k, cache, storage, job_dir / f"fold{k}", fixed))
            if search_mode == "first" and k == 0:
                fixed = {role: (dict(meta["best"]["params"]), meta["best"].get("best_epochs", []))
                         for role, (_, meta, _) in folds[0]["searches"].items()}
        write_kfold_record(spec, out, folds, search_mode, time.perf_counter() - t_start)
        _write_basis(out, [{**r, "fold": k} for k, f in enumerate(folds) for r in f["rows"]["basis"]])
        stages = [st for f in folds for st in f["stages"]]
    write_per_recording(out, [r for f in folds for r in f["rows"]["per_recording"]])
    _write_rows(out / "phase_trace.csv", [r for f in folds for r in f["rows"]["phase_trace"]],
                ["cell", "seed", "fold", "classification", "recording", "t", "phase", "truth"], figure_only=True)
    cs = cache.stats()
    cache.close()
    return {"stages_reused": sum(st["reused"] for st in stages if st["stage"] != "prep"),
            "stages": sum(st["stage"] != "prep" for st in stages), "cache": cs}


def _write_rows(path: Path, rows: list[dict], columns: list[str], figure_only: bool = False) -> None:
    """``rows`` as a CSV; ``figure_only``: numbers only a figure draws, 7 significant digits."""
    import pandas as pd

    from regen_bench.tracking.records import FIGURE_FLOAT_FORMAT, write_csv

    write_csv(path, pd.DataFrame(rows, columns=columns), float_format=FIGURE_FLOAT_FORMAT if figure_only else "%.17g")


def _write_basis(out: Path, basis: list[dict]) -> None:
    """bip_basis.csv: the basis BIC chose per class primitive and refit seed."""
    columns = ["cell", "seed", "class", "basis", "n_demos"] + (["fold"] if basis and "fold" in basis[0] else [])
    _write_rows(out / "bip_basis.csv", basis, columns)
