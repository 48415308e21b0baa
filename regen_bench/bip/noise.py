"""Observation noise of a BIP estimated from its demonstrations.

As in the reference README: fit each demonstration's own weights, project back on its own
phases, take the per-DOF mean squared residual over time, then average over demonstrations.
"""
from __future__ import annotations

import numpy as np

from .basis import BasisModel
from .demos import demo_phases, fit_weights, validate_demos, validate_offsets

__all__ = ["estimate_observation_noise", "demo_mse"]


def demo_mse(demo: np.ndarray, basis: BasisModel, phases: np.ndarray) -> np.ndarray:
    """Per-DOF regression MSE of one demo ``(T, D)`` on ``phases`` ``(T,)`` -> ``(D,)``."""
    w = fit_weights(demo, basis, phases)
    resid = demo - basis.project(phases, w)
    return np.mean(resid * resid, axis=0)


def estimate_observation_noise(demos, basis: BasisModel, phase_offsets=None,
                               scale: float = 1.0) -> np.ndarray:
    """Observation noise variance per DOF.

    ``demos``: list of ``(n_steps_i, n_dofs)``; ``phase_offsets``: optional ``(N, 2)``;
    ``scale``: multiplies the result (config knob). Returns ``(n_dofs,)``.
    """
    demos = validate_demos(demos)
    off = validate_offsets(phase_offsets, len(demos))
    if not scale > 0:
        raise ValueError(f"scale: expected a positive float, found {scale!r}")
    mse = np.stack([demo_mse(d, basis, demo_phases(d.shape[0], a, b)) for d, (a, b) in zip(demos, off)])
    return float(scale) * mse.mean(axis=0)
