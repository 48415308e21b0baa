"""``recognizer=linear``: the causal logistic regression of the baselines stage as a recogniser.

The same model as the Table 4.3 ``linear`` baseline
(:func:`regen_bench.evaluation.baselines.fit_linear_classifier` on
:func:`~regen_bench.evaluation.baselines.causal_features`), now with a
streaming ``step`` that keeps the running statistics the features need
(first frame, previous frame, running sum, step count), so the gating unit
and the streaming pipeline can use it. Its Table 4.3 rows equal the linear
baseline's of the same cell.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from regen_bench.evaluation.baselines import causal_features, fit_linear_classifier
from regen_bench.pipeline.regen import Perception

__all__ = ["LinearRecognizer", "LinearPerception", "step_features"]


def step_features(x: np.ndarray, first: np.ndarray, prev: np.ndarray, running_sum: np.ndarray,
                  n: int, fps: float) -> np.ndarray:
    """One row of :func:`causal_features` at step ``n - 1`` (``n`` frames seen, ``x`` the last).

    x, first, prev, running_sum: ``(D,)`` (``running_sum`` includes ``x``). Returns ``(4 D + 1,)``.
    """
    return np.concatenate([x, x - prev, running_sum / n, x - first, [(n - 1) / float(fps)]])


class LinearRecognizer:
    """Causal logistic regression per step (see module doc); ``fps`` sets the elapsed-time feature."""

    def __init__(self, n_classes: int, fps: float):
        self.n_classes, self.fps = int(n_classes), float(fps)
        self.model = None
        self.reset()

    def fit(self, prep, train: Sequence[int]) -> None:
        """Fit on ``prep.observed[i]`` / ``prep.targets[i]`` of ``train`` (SegW: class-weighted)."""
        weights = np.asarray(prep.class_weights, dtype=np.float64)
        self.model = fit_linear_classifier([prep.observed[i] for i in train], [prep.targets[i] for i in train],
                                           self.fps, None if np.all(weights == 1.0) else weights)

    def reset(self) -> None:
        self._first = self._prev = self._sum = None
        self._n = 0

    def _proba(self, features: np.ndarray) -> np.ndarray:
        """features ``(T, 4 D + 1)`` -> ``(T, K)`` (0 for classes absent from training)."""
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):
            p = self.model.predict_proba(features)
        out = np.zeros((p.shape[0], self.n_classes))
        out[:, self.model.classes_] = p
        return out

    def step(self, x: np.ndarray) -> np.ndarray:
        """``x`` ``(D_o,)`` -> ``(K,)``."""
        x = np.asarray(x, dtype=np.float64)
        if self._n == 0:
            self._first, self._prev, self._sum = x.copy(), x.copy(), np.zeros_like(x)
        self._sum = self._sum + x
        self._n += 1
        row = step_features(x, self._first, self._prev, self._sum, self._n, self.fps)
        self._prev = x.copy()
        return self._proba(row[None])[0]

    def run(self, x: np.ndarray) -> np.ndarray:
        """``(T, D_o)`` -> ``(T, K)``: the baseline's batch features, equal to ``step`` per row."""
        return self._proba(causal_features(x, self.fps))


class LinearPerception(Perception):
    """The pipeline's perception with the linear recogniser: BIPs on the normalised joints (as CL)."""

    def __init__(self, recognizer: LinearRecognizer):
        self.recognizer = recognizer
        self.reset()

    def reset(self):
        self.recognizer.reset()

    def step(self, x):
        return np.asarray(x, dtype=np.float64), self.recognizer.step(x)

    def run(self, x):
        return np.asarray(x, dtype=np.float64), self.recognizer.run(x)
