"""The cell's baseline stage and its record rows (Table 4.3 / 4.4 baselines, chosen BIP bases).

Kept apart from :mod:`regen_bench.stages` (the network and library stages) so each stays small.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from regen_bench.cache import StageCache, load_json, save_json, stage_key
from regen_bench.stages import STAGE_VERSIONS, CellSpec

__all__ = ["run_baselines_stage", "baseline_metric_rows", "baseline_recording_rows", "basis_rows"]


def run_baselines_stage(cache: StageCache, spec: CellSpec, prep) -> tuple[dict, Any, str]:
    """The baselines of one dataset x segmentation setting (``evaluation/baselines.py``), cached.

    Returns (values ``{"majority": {...}, "linear": {...}, "regression": {...}}``, CacheHit, key).
    """
    from regen_bench.evaluation.baselines import compute_baselines

    key = stage_key("baselines", STAGE_VERSIONS["baselines"], {"setting": spec.setting},
                    fingerprint=prep.fingerprint, seed=spec.seed)

    def compute(directory: Path):
        save_json(directory / "baselines.json", compute_baselines(prep))
        return {}

    hit = cache.get_or_compute("baselines", key, compute)
    return load_json(Path(hit.path) / "baselines.json"), hit, key


def baseline_metric_rows(spec: CellSpec, values: dict) -> list[dict]:
    """metrics.csv rows (seed 0: baselines do not depend on the refit seed) of the baselines:
    Table 4.3 with ``classification`` majority / linear, Table 4.4 hold / class-mean
    errors beside each classification mode."""
    base = {"cell": spec.cell, "data": spec.data["name"], "segmentation": spec.segmentation_name,
            "model": spec.model_name, "seed": 0}
    rows = [{**base, "table": "4.3", "classification": name, "metric": metric, "value": _float(value)}
            for name in ("majority", "linear") for metric, value in values[name].items()]
    rows += [{**base, "table": "4.4", "classification": mode, "metric": metric, "value": _float(value)}
             for mode in ("optimal", "nn") for metric, value in values["regression"].items()]
    return rows


def baseline_recording_rows(spec: CellSpec, values: dict, prep) -> list[dict]:
    """per_recording.csv rows of the classification baselines (majority, linear; seed 0)."""
    from regen_bench.evaluation.recording_metrics import recording_rows

    test = [int(i) for i in prep.test_idx]
    return [r for name, vals in values.get("per_recording", {}).items()
            for r in recording_rows(spec.cell, 0, name, test, vals)]


def basis_rows(spec: CellSpec, seed: int, library) -> list[dict]:
    """bip_basis.csv rows: the basis BIC chose for each class's primitive (None: no primitive)."""
    return [{"cell": spec.cell, "seed": seed, "class": name, "basis": basis or "none", "n_demos": int(n)}
            for name, basis, n in zip(library.class_names, library.basis_choice, library.n_demos)]


def _float(value) -> float:
    return float("nan") if value is None else float(value)
