"""Classification and regression metrics as pure functions of arrays (thesis 4.3)."""

from __future__ import annotations

import numpy as np

__all__ = ["cross_entropy", "accuracy", "confusion_matrix", "normalise_rows", "per_class_scores",
           "balanced_accuracy", "macro_f1", "percentiles", "rmse_in_units", "CONTROLLED_UNITS"]

#: unit of the controlled agent's raw DOFs -> (RMSE metric suffix, factor from that unit)
CONTROLLED_UNITS = {"m": ("cm", 100.0), "rad": ("deg", 180.0 / np.pi)}


def rmse_in_units(squared: np.ndarray, unit: str, prefix: str) -> dict[str, float]:
    """RMSE of raw-unit squared errors ``(n,)`` as ``{prefix}_rmse_cm`` (positions in metres) or,
    for joint angles (``unit`` "rad"), ``{prefix}_rmse_deg`` with ``{prefix}_rmse_cm`` NaN (a
    centimetre figure would be meaningless there; the NaN keeps every record's column set)."""
    if unit not in CONTROLLED_UNITS:
        raise ValueError(f"controlled unit {unit!r}: expected one of {sorted(CONTROLLED_UNITS)}")
    suffix, factor = CONTROLLED_UNITS[unit]
    squared = np.asarray(squared, dtype=np.float64)
    value = float(np.sqrt(np.mean(squared)) * factor) if squared.size else float("nan")
    out = {f"{prefix}_rmse_cm": float("nan")}
    out[f"{prefix}_rmse_{suffix}"] = value
    return out


def cross_entropy(probs: np.ndarray, targets: np.ndarray, eps: float = 1e-12,
                  mask: np.ndarray | None = None) -> float:
    """Average non-weighted cross-entropy per timestep.

    probs: ``(n, K)`` probabilities, or ``(n_seq, n_steps, K)`` padded batches;
    targets: ``(n,)`` / ``(n_seq, n_steps)`` int classes (any value on padding);
    mask: same shape as targets, True on real steps (None: all real).
    """
    probs = np.asarray(probs, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.int64)
    probs, targets = probs.reshape(-1, probs.shape[-1]), targets.reshape(-1)
    if mask is not None:
        keep = np.asarray(mask, dtype=bool).reshape(-1)
        probs, targets = probs[keep], targets[keep]
    if targets.size == 0:
        return float("nan")
    p = np.clip(probs[np.arange(len(targets)), targets], eps, 1.0)
    return float(-np.mean(np.log(p)))


def accuracy(pred: np.ndarray, targets: np.ndarray) -> float:
    """Share of timesteps whose predicted class ``(n,)`` equals the target ``(n,)``."""
    return float(np.mean(np.asarray(pred) == np.asarray(targets)))


def confusion_matrix(pred: np.ndarray, targets: np.ndarray, n_classes: int) -> np.ndarray:
    """Counts ``(K, K)``: row = true class, column = predicted class."""
    cm = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(cm, (np.asarray(targets, dtype=np.int64), np.asarray(pred, dtype=np.int64)), 1)
    return cm


def normalise_rows(cm: np.ndarray) -> np.ndarray:
    """Row-normalised confusion matrix (Figure 4.7); rows of classes without support stay zero
    (the report shows them as "n/a")."""
    cm = np.asarray(cm, dtype=np.float64)
    sums = cm.sum(axis=1, keepdims=True)
    return np.divide(cm, sums, out=np.zeros_like(cm), where=sums > 0)


def per_class_scores(cm: np.ndarray) -> dict[str, np.ndarray]:
    """Precision, recall, F1 and support per class ``(K,)`` from counts ``(K, K)``."""
    cm = np.asarray(cm, dtype=np.float64)
    tp = np.diag(cm)
    support = cm.sum(axis=1)
    predicted = cm.sum(axis=0)
    precision = np.divide(tp, predicted, out=np.zeros_like(tp), where=predicted > 0)
    recall = np.divide(tp, support, out=np.zeros_like(tp), where=support > 0)
    denom = precision + recall
    f1 = np.divide(2 * precision * recall, denom, out=np.zeros_like(tp), where=denom > 0)
    return {"precision": precision, "recall": recall, "f1": f1, "support": support}


def macro_f1(cm: np.ndarray) -> float:
    """Mean F1 over the classes that occur as target OR prediction (sklearn's ``average="macro"``)."""
    cm = np.asarray(cm)
    scores = per_class_scores(cm)
    used = (cm.sum(axis=1) > 0) | (cm.sum(axis=0) > 0)
    return float(np.mean(scores["f1"][used])) if used.any() else float("nan")


def balanced_accuracy(cm: np.ndarray) -> float:
    """Mean recall over the classes that occur."""
    scores = per_class_scores(cm)
    present = scores["support"] > 0
    return float(np.mean(scores["recall"][present])) if present.any() else float("nan")


def percentiles(values: np.ndarray) -> dict[str, float]:
    """Mean, median and 99th percentile of a 1-D array (NaN when empty)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return {"mean": float("nan"), "p50": float("nan"), "p99": float("nan")}
    return {"mean": float(v.mean()), "p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99))}
