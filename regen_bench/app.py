"""Hydra-facing wiring of one grid cell: DictConfig -> CellSpec -> run and record.

This is the only module besides ``__main__`` that sees a Hydra ``DictConfig``.
:func:`spec_from_config` resolves it (a ``???`` value is an error naming its
key), checks every value a cell reads (:mod:`regen_bench.validation`) and
converts it to a :class:`~regen_bench.stages.CellSpec` of plain values;
:func:`run_cell` hands that to :func:`regen_bench.tracking.runner.execute_cell`,
which runs :func:`regen_bench.cell.compute_cell` under the cell's locks and
publishes the record. A cell that fails is recorded as failed (status +
reason) and the run exits non-zero (a sweep after all its cells); finished
cells are skipped on rerun unless ``+force=true``.
"""

from __future__ import annotations

import logging
from pathlib import Path

from regen_bench.cell import compute_cell, load_prepared
from regen_bench.stages import CellSpec
from regen_bench.validation import resolve_config, validate_config

__all__ = ["spec_from_config", "run_cell", "compute_cell", "load_prepared", "CellFailedError"]

log = logging.getLogger("regen_bench")


def spec_from_config(cfg) -> CellSpec:
    """DictConfig -> CellSpec; every value a cell reads is checked first (:mod:`regen_bench.validation`)."""
    c = validate_config(resolve_config(cfg))
    prof, seg, model = c["profile"], c["segmentation"], c["model"]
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
               "profile_name": prof["name"], "force": bool(c.get("force", False))},
        recon=str(model.get("recon", "sum")), imq_scale=str(model.get("imq_scale", "raw")),
        generator=dict(c.get("generator") or {"name": "bip"}))


class CellFailedError(RuntimeError):
    """A single-cell run whose cell failed (its record says why); the process exits non-zero."""


def _job_dir(spec: CellSpec) -> Path:
    """Hydra's output folder of this job; outside a Hydra run, ``sweeps/<sweep>/runs/<cell>``."""
    from hydra.core.hydra_config import HydraConfig

    try:
        return Path(HydraConfig.get().runtime.output_dir)
    except ValueError:  # HydraConfig was not set: called from Python, not through @hydra.main
        return Path(spec.sweeps) / spec.sweep_name / "runs" / spec.cell


def _in_multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        return HydraConfig.get().mode == RunMode.MULTIRUN
    except ValueError:
        return False


def run_cell(cfg) -> float | None:
    """Hydra job body: run (or skip) one cell and write its record; returns the cell's seconds.

    A failed cell raises :class:`CellFailedError` in a single run (non-zero exit); in a sweep
    it returns, so every cell runs, and the sweep summary exits non-zero afterwards
    (:class:`~regen_bench.tracking.summary.SweepSummary`).
    """
    from regen_bench.nets import limit_threads
    from regen_bench.tracking.runner import execute_cell
    from regen_bench.tracking.summary import preview_notice

    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] %(message)s")
    spec = spec_from_config(cfg)
    notice = preview_notice(spec.extra["config"]["profile"])
    if notice:
        log.warning(notice)
    limit_threads(spec.extra["torch_threads"])
    status = execute_cell(spec, _job_dir(spec), compute_cell)
    if status["status"] != "done" and not _in_multirun():
        raise CellFailedError(f"cell {spec.cell} failed: {status['reason']} "
                              f"(record: {Path(spec.results) / spec.sweep_name / spec.cell})")
    return float(status["seconds"])
