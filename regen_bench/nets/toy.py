"""Seeded toy sequences for tests and benchmarks (not the thesis data).

K classes of noisy sinusoid families: class k has its own frequency and a
per-DOF amplitude/phase pattern, so a frame carries class information and
its dynamics carry more.
"""

from __future__ import annotations

import numpy as np

from .data import SequenceSet

__all__ = ["make_toy_set"]


def make_toy_set(rng: np.random.Generator, n_seq: int = 120, n_steps: int = 40,
                 n_dofs: int = 45, n_classes: int = 4, noise: float = 0.1,
                 min_steps: int | None = None, pattern_seed: int = 1234) -> SequenceSet:
    """``n_seq`` padded sequences ``(n_seq, n_steps, n_dofs)`` with per-frame class targets.

    Lengths are uniform in ``[min_steps, n_steps]`` (all ``n_steps`` when
    ``min_steps`` is None). The class patterns come from ``pattern_seed``
    (fixed, so train and test sets drawn with different ``rng`` share them);
    ``rng`` draws labels, phases, amplitudes jitter and noise.
    """
    prng = np.random.default_rng(pattern_seed)
    freq = 0.15 + 0.12 * np.arange(n_classes)                     # rad per step
    amp = prng.uniform(0.3, 1.5, (n_classes, n_dofs))
    phase = prng.uniform(0, 2 * np.pi, (n_classes, n_dofs))
    offset = prng.normal(0, 0.5, (n_classes, n_dofs))
    labels = rng.integers(0, n_classes, n_seq)
    lo = n_steps if min_steps is None else min_steps
    lengths = rng.integers(lo, n_steps + 1, n_seq)
    t = np.arange(n_steps)[None, :, None]
    k = labels
    start = rng.uniform(0, 2 * np.pi, (n_seq, 1, 1))
    x = (offset[k][:, None] + amp[k][:, None] * (1 + 0.1 * rng.standard_normal((n_seq, 1, 1)))
         * np.sin(freq[k][:, None, None] * t + phase[k][:, None] + start))
    x = x + noise * rng.standard_normal(x.shape)
    mask = np.arange(n_steps)[None] < lengths[:, None]
    targets = np.repeat(labels[:, None], n_steps, axis=1)
    return SequenceSet(x.astype(np.float32), mask, targets)
