"""Baselines beside every configuration (Tables 4.3 and 4.4; the thesis has none).

Per dataset and segmentation setting, on the same test split, steps and units
as the configurations:

- Table 4.3, ``majority``: the training split's most frequent class at every
  step (its probabilities: the training class frequencies, so the CEL is the
  entropy of the prior against the test labels).
- Table 4.3, ``linear``: a causal, non-neural per-step classifier: logistic
  regression (sklearn) on the current frame of the observed agent plus running
  statistics of what it has done so far (:func:`causal_features`).
- Table 4.4, ``hold_mse``: the robot holds its start pose (its first frame)
  for the whole interaction.
- Table 4.4, ``mean_mse``: an oracle for class AND timing: with the true class
  of each step, the class-mean trajectory of the training demonstrations at
  the elapsed fraction of the true segment (NoSeg: of the interaction), known
  from the recording's length. A BIP that does not beat it gains nothing from
  conditioning beyond knowing class and duration.

Pure functions of arrays; :func:`compute_baselines` returns the metric rows'
values as plain dicts.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from regen_bench.evaluation.evaluate import evaluate_networks
from regen_bench.evaluation.metrics import rmse_in_units
from regen_bench.evaluation.recording_metrics import classification_values

__all__ = ["majority_probs", "causal_features", "fit_linear_classifier", "predict_linear",
           "hold_predictions", "class_mean_trajectories", "oracle_mean_predictions", "squared_errors",
           "compute_baselines", "CLASSIFICATION_BASELINES", "MEAN_GRID"]

#: ``classification`` values of the Table 4.3 baseline rows.
CLASSIFICATION_BASELINES = ("majority", "linear")
#: Phase grid of the class-mean trajectories.
MEAN_GRID = 101


def majority_probs(train_targets: Sequence[np.ndarray], n_classes: int) -> np.ndarray:
    """Training class frequencies ``(K,)`` over all steps (argmax: the majority class)."""
    counts = np.bincount(np.concatenate([np.asarray(t, dtype=np.int64) for t in train_targets]),
                         minlength=n_classes).astype(np.float64)
    if counts.sum() == 0:
        raise ValueError("majority baseline: the training split has no labelled steps")
    return counts / counts.sum()


def causal_features(x: np.ndarray, fps: float) -> np.ndarray:
    """Per-step features that use steps ``<= t`` only.

    x: ``(T, D)`` normalised observed agent. Returns ``(T, 4 D + 1)``: the
    frame, its velocity (per step, 0 at t = 0), the running mean, the
    displacement from the first frame, and the elapsed time in seconds.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"causal_features: expected (n_steps, n_dofs) with n_steps >= 1, got {x.shape}")
    n = x.shape[0]
    vel = np.vstack([np.zeros((1, x.shape[1])), np.diff(x, axis=0)])
    running = np.cumsum(x, axis=0) / np.arange(1, n + 1)[:, None]
    elapsed = (np.arange(n, dtype=np.float64) / float(fps))[:, None]
    return np.hstack([x, vel, running, x - x[0], elapsed])


def fit_linear_classifier(observed: Sequence[np.ndarray], targets: Sequence[np.ndarray], fps: float,
                          class_weights: np.ndarray | None = None):
    """Logistic regression on :func:`causal_features` of the training recordings.

    observed: per recording ``(T_i, D_o)``; targets ``(T_i,)``; class_weights
    ``(K,)`` per-step sample weights by class (SegW), or None. Returns a fitted
    sklearn pipeline (standardisation + multinomial logistic regression, L2 penalty C = 1,
    solved by Newton-Cholesky to the exact optimum: reproducible on any CPU).
    """
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    X = np.vstack([causal_features(x, fps) for x in observed])
    y = np.concatenate([np.asarray(t, dtype=np.int64) for t in targets])
    if np.unique(y).size < 2:
        raise ValueError("linear baseline: the training split has fewer than 2 classes")
    w = None if class_weights is None else np.asarray(class_weights, dtype=np.float64)[y]
    from threadpoolctl import threadpool_limits

    # Newton-Cholesky to a gradient tolerance of 1e-10: the exact optimum to ~1e-13 relative, so the
    # metrics do not depend on the CPU's float rounding (lbfgs at its default tol=1e-4 stopped
    # where the rounding led it: relative 7.6e-3 of the CEL under a 1e-13 perturbation of X)
    model = make_pipeline(StandardScaler(), LogisticRegression(solver="newton-cholesky", tol=1e-10,
                                                               max_iter=100))
    with threadpool_limits(1):  # one BLAS thread: parallel cells share the cores; same bits every run
        model.fit(X, y, logisticregression__sample_weight=w)
    return model


def predict_linear(model, x: np.ndarray, fps: float, n_classes: int) -> np.ndarray:
    """Class probabilities ``(T, K)`` of one recording ``(T, D_o)`` (0 for classes unseen in training)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        p = model.predict_proba(causal_features(x, fps))
    out = np.zeros((p.shape[0], n_classes))
    out[:, model.classes_] = p
    return out


def hold_predictions(controlled: np.ndarray) -> np.ndarray:
    """The robot holds its start pose: ``(T, D_c)`` copies of ``controlled[0]``."""
    c = np.asarray(controlled, dtype=np.float64)
    return np.repeat(c[:1], c.shape[0], axis=0)


def _phases(n_steps: int, span: tuple[float, float]) -> np.ndarray:
    """Elapsed fraction of a segment's steps, mapped onto its phase span (incomplete cyclic halves)."""
    return np.linspace(float(span[0]), float(span[1]), n_steps) if n_steps > 1 else np.array([float(span[0])])


def class_mean_trajectories(segments: Sequence[Sequence], controlled: Sequence[np.ndarray],
                            recordings: Sequence[int], n_classes: int, grid: int = MEAN_GRID) -> np.ndarray:
    """Per class, the mean training trajectory on a phase grid: ``(K, grid, D_c)``.

    segments: per recording its ``Segment``s (class, start, stop, phase span);
    controlled: per recording ``(T_i, D_c)``. Each demo is interpolated onto
    the grid points its phase span covers; a grid point's mean is over the
    demos covering it. Classes without demos get the mean over all demos.
    """
    phase = np.linspace(0.0, 1.0, grid)
    d_c = np.asarray(controlled[recordings[0]]).shape[1]
    total = np.zeros((n_classes, grid, d_c))
    count = np.zeros((n_classes, grid, 1))
    for r in recordings:
        c = np.asarray(controlled[r], dtype=np.float64)
        for seg in segments[r]:
            part = c[seg.start:seg.stop]
            x = _phases(part.shape[0], seg.phase_span())
            inside = (phase >= x[0]) & (phase <= x[-1])
            if part.shape[0] == 1:
                inside = np.abs(phase - x[0]) == np.min(np.abs(phase - x[0]))
            total[seg.label, inside] += np.stack([np.interp(phase[inside], x, part[:, j])
                                                  for j in range(d_c)], axis=1)
            count[seg.label, inside] += 1.0
    pooled = total.sum(0) / np.maximum(count.sum(0), 1.0)
    return np.where(count > 0, total / np.maximum(count, 1.0), pooled[None])


def oracle_mean_predictions(segments: Sequence, means: np.ndarray, n_steps: int) -> np.ndarray:
    """``(n_steps, D_c)``: per true segment, its class mean at the segment's elapsed fraction.

    means: ``(K, grid, D_c)`` from :func:`class_mean_trajectories`. Steps no
    segment covers get 0 (the training mean in normalised units).
    """
    grid = np.linspace(0.0, 1.0, means.shape[1])
    out = np.zeros((n_steps, means.shape[2]))
    for seg in segments:
        x = _phases(seg.stop - seg.start, seg.phase_span())
        out[seg.start:seg.stop] = np.stack([np.interp(x, grid, means[seg.label, :, j])
                                            for j in range(means.shape[2])], axis=1)
    return out


def squared_errors(predictions: Sequence[np.ndarray], targets: Sequence[np.ndarray]) -> np.ndarray:
    """All squared errors of per-recording ``(T_i, D)`` predictions, flattened."""
    return np.concatenate([((np.asarray(p) - np.asarray(t)) ** 2).ravel() for p, t in zip(predictions, targets)])


def compute_baselines(prep) -> dict[str, dict[str, float]]:
    """Every baseline of one prepared dataset (a :class:`~regen_bench.data.PreparedData`).

    Returns ``{"majority": {metric: v}, "linear": {...}, "regression": {hold_mse,
    hold_rmse_cm, mean_mse, mean_rmse_cm}, "per_recording": {"majority" | "linear": {"accuracy",
    "cel": [per test recording]}}}`` (joint-angle controlled DOFs: ``*_rmse_deg`` too, the
    ``*_rmse_cm`` NaN); Table 4.3 metrics as
    :func:`evaluate_networks` computes them for the networks (``mse``: NaN),
    Table 4.4 ones over every test step, normalised units and cm.
    """
    train, test = list(prep.train_idx), list(prep.test_idx)
    K = len(prep.class_names)
    targets = [prep.targets[i] for i in test]
    prior = majority_probs([prep.targets[i] for i in train], K)
    out = {"majority": evaluate_networks([np.tile(prior, (len(t), 1)) for t in targets], targets,
                                         prep.class_names, float("nan"))[0]}
    weights = np.asarray(prep.class_weights, dtype=np.float64)
    model = fit_linear_classifier([prep.observed[i] for i in train], [prep.targets[i] for i in train],
                                  prep.fps, None if np.all(weights == 1.0) else weights)
    probs = [predict_linear(model, prep.observed[i], prep.fps, K) for i in test]
    out["linear"] = evaluate_networks(probs, targets, prep.class_names, float("nan"))[0]
    # per test recording (order of prep.test_idx): the unit of the paired comparisons
    out["per_recording"] = {"majority": classification_values([np.tile(prior, (len(t), 1)) for t in targets],
                                                              targets),
                            "linear": classification_values(probs, targets)}
    truth = [prep.controlled[i] for i in test]
    truth_m = [prep.raw_controlled[i] for i in test]
    hold = [hold_predictions(c) for c in truth]
    means = class_mean_trajectories(prep.segments, prep.controlled, train, K)
    mean = [oracle_mean_predictions(prep.segments[i], means, len(prep.targets[i])) for i in test]
    inv = prep.norm_controlled.inverse_transform
    out["regression"] = {
        "hold_mse": float(np.mean(squared_errors(hold, truth))),
        **rmse_in_units(squared_errors([inv(h) for h in hold], truth_m), prep.controlled_unit, "hold"),
        "mean_mse": float(np.mean(squared_errors(mean, truth))),
        **rmse_in_units(squared_errors([inv(m) for m in mean], truth_m), prep.controlled_unit, "mean"),
    }
    return out
