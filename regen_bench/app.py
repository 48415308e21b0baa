"""Hydra-facing wiring of one grid cell: DictConfig -> CellSpec -> run and record.

This is the only module besides ``__main__`` that sees a Hydra ``DictConfig``;
it converts it to a :class:`~regen_bench.stages.CellSpec` of plain values and
hands it to :func:`regen_bench.tracking.runner.execute_cell`, which runs
:func:`regen_bench.cell.compute_cell` under the cell's locks and publishes the
record. A cell that fails is recorded as failed (status + reason); finished
cells are skipped on rerun.
"""

from __future__ import annotations

import logging
from pathlib import Path

from regen_bench.cell import compute_cell, load_prepared
from regen_bench.stages import CellSpec

__all__ = ["spec_from_config", "run_cell", "compute_cell", "load_prepared"]

log = logging.getLogger("regen_bench")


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


def _job_dir(spec: CellSpec) -> Path:
    try:
        from hydra.core.hydra_config import HydraConfig

        return Path(HydraConfig.get().runtime.output_dir)
    except Exception:
        return Path(spec.sweeps) / spec.sweep_name / "runs" / spec.cell


def run_cell(cfg) -> float | None:
    """Hydra job body: run (or skip) one cell and write its record; returns the cell's seconds."""
    from regen_bench.nets import limit_threads
    from regen_bench.tracking.runner import execute_cell

    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] %(message)s")
    spec = spec_from_config(cfg)
    limit_threads(spec.extra["torch_threads"])
    return execute_cell(spec, _job_dir(spec), compute_cell)
