"""Tidy, self-describing per-cell records under ``results/<sweep>/<cell>/``.

A cell directory holds small files only (the schema is ``FORMAT_VERSION``):

``status.json``
    ``{"format_version", "status": "done"|"failed", "reason", "cell", "sweep", "seconds", "axes",
    "started", "finished"}`` (epoch seconds of the compute, inside the machine-wide cell slot)
``record.json``
    resolved config, axes (data/segmentation/model), seeds, best parameters,
    search space, dataset description + fingerprint, class names, stages
    (computed/reused + cache key), environment (versions, git revision,
    CPU/GPU), timings.
``metrics.csv``
    one row per (seed, table, classification, metric): columns ``METRIC_COLUMNS``.
    Table ``"4.3"`` rows have classification ``"nn"``; table ``"4.4"`` rows
    have classification ``"optimal"`` or ``"nn"``.
``per_class.csv``   ``cell, seed, class, precision, recall, f1, support``
``trials.csv``      ``cell, role, trial, state, value, param_*, fold_*, best_epoch_*`` (validation-best epoch per fold)
``confusion.csv``   ``cell, seed, true, pred, value`` (rows normalised to 1)
``history.csv``     ``cell, seed, role, epoch, split, loss, recon, mmd, cel, stage, trial, fold``
    (per epoch and split ``train``/``val``; ``stage`` ``refit``: a refit seed's curve, ``search``: a
    trial x (inner CV) fold's, absent with ``records.learning_curves=refit``; files written before
    these three columns hold refits only; 7 significant digits, as ``phase_trace.csv``)
``class_distribution.csv``  ``cell, level, class, timesteps``
``zcv_example.csv`` ``t, position, velocity, threshold, event`` (Figure 3.2)
``examples.npz``    one test interaction per class (metres), see ``write_examples``
``per_recording.csv`` ``cell, seed, fold, classification, recording, metric, value`` (long format):
    a metric per test recording (``recording``: its index in the loaded, subsampled dataset;
    ``fold``: the outer fold, 0 with a single split; ``classification``: ``optimal`` / ``nn`` or a
    baseline's name, ``linear``, ``majority``, ``hold``, ``class_mean``; baselines have seed 0):
    NN ``accuracy`` / ``cel``, the pipeline's ``bip_mse``, ``phase_mae`` and ``locked`` per
    classification mode, the ``hold`` / ``class_mean`` baselines' ``bip_mse`` (absent in older records)
``phase_trace.csv``  ``cell, seed, fold, classification, recording, t, phase, truth``: estimated
    (NaN: no inference) and true phase per step of every test recording (absent in older records)

With ``evaluation.outer_folds`` K > 1 the record also holds, per outer fold:

``fold_metrics.csv`` ``METRIC_COLUMNS`` + ``fold``: each fold's metric rows as ``metrics.csv``
    holds them for one split; ``metrics.csv`` then holds the pooled rows over all test
    recordings (:func:`~regen_bench.tracking.cell_record.pool_fold_metrics`).
``record.json`` ``outer_folds``: ``{"k", "search", "folds": [{"fold", "train", "test",
    "test_frames", "test_recordings", "best_params"}]}``; its ``stages`` rows carry ``fold``;
    ``best_params`` / ``split`` are fold 0's.
``per_class.csv``, ``confusion.csv``, ``bip_basis.csv``, ``trials.csv`` gain a ``fold`` column,
    ``history.csv`` an ``outer_fold`` column (its ``fold`` is the search's inner CV fold; records
    written before it have the outer fold in a second ``fold`` column that overwrote the inner one).

Every file is written to a temporary name in the same directory and renamed
into place, so a reader never sees a torn file; ``status.json`` is written
last, so a cell directory without it is incomplete and ignored.
"""

from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

__all__ = [
    "FORMAT_VERSION",
    "METRIC_COLUMNS",
    "TABLE_43_METRICS",
    "TABLE_44_METRICS",
    "RecordError",
    "atomic_write_bytes",
    "atomic_write_text",
    "write_json",
    "write_csv",
    "write_status",
    "write_examples",
    "read_status",
    "read_json",
]

log = logging.getLogger(__name__)

FORMAT_VERSION = 1

METRIC_COLUMNS = ["cell", "data", "segmentation", "model", "seed", "table",
                  "classification", "metric", "value"]

#: Network metrics (thesis Table 4.3), classification "nn".
TABLE_43_METRICS = ("cel", "accuracy", "balanced_accuracy", "f1_macro", "mse")

#: Pipeline metrics (thesis Table 4.4), classification "optimal" and "nn"; a joint-angle controlled
#: agent also has ``bip_rmse_deg`` (its ``bip_rmse_cm`` is NaN).
TABLE_44_METRICS = ("bip_mse", "bip_rmse_cm", "coverage", "bip_time_mean_s",
                    "bip_time_p50_s", "bip_time_p99_s", "step_time_mean_s",
                    "step_time_p50_s", "step_time_p99_s", "realtime_margin",
                    "bip_dofs")


class RecordError(ValueError):
    """A record file is missing, malformed or of another format version."""


def _json_default(obj: Any):
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _clean_floats(obj: Any):
    """Replace NaN/inf by None so the JSON is standard."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean_floats(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_floats(v) for v in obj]
    return obj


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temp file + rename (never torn; mode 0644)."""
    from regen_bench.cache.io import atomic_write

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda fh: fh.write(data))


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Mapping[str, Any]) -> Path:
    """Deterministic JSON (sorted keys, 2-space indent, NaN -> null)."""
    text = json.dumps(_clean_floats(json.loads(json.dumps(obj, default=_json_default))),
                      indent=2, sort_keys=True, allow_nan=False)
    return atomic_write_text(path, text + "\n")


#: ``records.learning_curves``: what history.csv keeps (all: refits and every search trial x fold;
#: refit: the refits' curves only)
LEARNING_CURVES = ("all", "refit")
#: float format of the files whose numbers only draw figures (history.csv, phase_trace.csv): 7
#: significant digits (relative error < 1e-7); every other file keeps full precision
FIGURE_FLOAT_FORMAT = "%.7g"


def write_csv(path: str | os.PathLike, frame: pd.DataFrame, float_format: str = "%.17g") -> Path:
    """Deterministic CSV (no index; full float precision unless ``float_format`` says otherwise)."""
    return atomic_write_text(path, frame.to_csv(index=False, float_format=float_format, lineterminator="\n"))


def write_status(cell_dir: str | os.PathLike, *, status: str, reason: str, cell: str,
                 sweep: str, seconds: float, axes: Mapping[str, str] | None = None,
                 started: float | None = None, finished: float | None = None) -> Path:
    """Write ``status.json`` last: it marks the cell directory complete."""
    if status not in ("done", "failed"):
        raise ValueError(f"status must be 'done' or 'failed', got {status!r}")
    return write_json(Path(cell_dir) / "status.json", {
        "format_version": FORMAT_VERSION, "status": status, "reason": reason,
        "cell": cell, "sweep": sweep, "seconds": float(seconds), "axes": dict(axes or {}),
        "started": started, "finished": finished})


def write_examples(path: str | os.PathLike, examples: list[Mapping[str, Any]], *, fps: float,
                   dof_names_observed: list[str] | None = None,
                   dof_names_controlled: list[str] | None = None,
                   skeleton_edges: np.ndarray | None = None) -> Path:
    """Store one test interaction per class, in metres, pickle-free.

    Each example: ``{"name": str, "class": str, "observed": (T, D_o),
    "recorded": (T, D_c), "generated": (T, D_c), "labels": (T,) str true
    class per step}``. Keys in the npz: ``names``, ``classes``,
    ``observed_<i>``, ``recorded_<i>``, ``generated_<i>``, ``labels_<i>``,
    ``fps``, optional ``dof_names_observed``, ``dof_names_controlled``,
    ``skeleton_edges`` ``(E, 2)``.
    """
    arrays: dict[str, np.ndarray] = {
        "names": np.array([str(e["name"]) for e in examples], dtype=str),
        "classes": np.array([str(e["class"]) for e in examples], dtype=str),
        "fps": np.array(float(fps)),
    }
    for i, e in enumerate(examples):
        arrays[f"observed_{i}"] = np.asarray(e["observed"], dtype=np.float64)
        arrays[f"recorded_{i}"] = np.asarray(e["recorded"], dtype=np.float64)
        arrays[f"generated_{i}"] = np.asarray(e["generated"], dtype=np.float64)
        arrays[f"labels_{i}"] = np.asarray(e.get("labels", []), dtype=str)
    if dof_names_observed is not None:
        arrays["dof_names_observed"] = np.asarray(dof_names_observed, dtype=str)
    if dof_names_controlled is not None:
        arrays["dof_names_controlled"] = np.asarray(dof_names_controlled, dtype=str)
    if skeleton_edges is not None:
        arrays["skeleton_edges"] = np.asarray(skeleton_edges, dtype=np.int64).reshape(-1, 2)
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


def read_json(path: str | os.PathLike) -> dict:
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise RecordError(f"{path}: file is missing") from None
    except json.JSONDecodeError as exc:
        raise RecordError(f"{path}: not valid JSON ({exc})") from None


def read_status(cell_dir: str | os.PathLike) -> dict:
    """Read and validate ``status.json`` of a cell directory."""
    path = Path(cell_dir) / "status.json"
    status = read_json(path)
    version = status.get("format_version")
    if version != FORMAT_VERSION:
        raise RecordError(f"{path}: record format version {version!r}, this regen_bench "
                          f"reads version {FORMAT_VERSION}; rerun the sweep or use a matching version")
    for key in ("status", "reason", "cell", "seconds"):
        if key not in status:
            raise RecordError(f"{path}: missing key {key!r}")
    return status
