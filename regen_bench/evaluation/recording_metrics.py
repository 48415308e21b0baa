"""Per test recording values of the classification metrics (``per_recording.csv`` rows).

The frame-pooled metrics of Table 4.3 (``evaluate.evaluate_networks``) are means over every
test frame; these are the same metrics per test recording, the unit the paired comparisons of
:mod:`regen_bench.reporting.statistics` resample. Pure functions of arrays.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from regen_bench.evaluation.metrics import accuracy, cross_entropy

__all__ = ["PER_RECORDING_COLUMNS", "classification_values", "recording_rows"]

#: columns of per_recording.csv (long format; ``fold``: outer fold, 0 with a single split)
PER_RECORDING_COLUMNS = ["cell", "seed", "fold", "classification", "recording", "metric", "value"]


def classification_values(probs: Sequence[np.ndarray], targets: Sequence[np.ndarray]) -> dict[str, list[float]]:
    """``{"accuracy": [...], "cel": [...]}``, one value per recording, from per-recording
    ``(T_i, K)`` probabilities and ``(T_i,)`` targets (argmax prediction, as Table 4.3)."""
    out = {"accuracy": [], "cel": []}
    for p, y in zip(probs, targets):
        p, y = np.asarray(p, dtype=np.float64), np.asarray(y, dtype=np.int64)
        out["accuracy"].append(accuracy(p.argmax(axis=1), y))
        out["cel"].append(cross_entropy(p, y))
    return out


def recording_rows(cell: str, seed: int, classification: str, recordings: Sequence[int],
                   values: dict[str, Sequence[float]], fold: int = 0) -> list[dict]:
    """per_recording.csv rows: one per (metric, recording) of ``values`` ``{metric: (n,)}``."""
    rows = []
    for metric, vals in values.items():
        if len(vals) != len(recordings):
            raise ValueError(f"per-recording {metric}: {len(vals)} values for {len(recordings)} recordings")
        rows += [{"cell": cell, "seed": int(seed), "fold": int(fold), "classification": classification,
                  "recording": int(r), "metric": metric, "value": float(v)} for r, v in zip(recordings, vals)]
    return rows
