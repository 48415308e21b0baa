"""Demonstration checks, phase grids and least-squares basis weights (shared by the BIP modules).

Shapes: a demonstration is ``(n_steps, n_dofs)``; weights are DOF-major ``(n_dofs * B,)``.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from .basis import BasisModel

__all__ = ["validate_demos", "validate_offsets", "demo_phases", "fit_weights"]


def validate_demos(demos, name: str = "demos") -> list[np.ndarray]:
    """Check a list of ``(n_steps_i, n_dofs)`` arrays; returns float64 copies-as-needed."""
    if isinstance(demos, np.ndarray) and demos.ndim == 2:
        demos = [demos]
    out = [np.asarray(d, dtype=np.float64) for d in demos]
    if not out:
        raise ValueError(f"{name}: expected at least one demonstration, found none")
    n_dofs = out[0].shape[-1] if out[0].ndim == 2 else None
    for i, d in enumerate(out):
        if d.ndim != 2 or d.shape[1] != n_dofs or d.shape[0] < 2:
            raise ValueError(f"{name}[{i}]: expected shape (n_steps >= 2, {n_dofs}), found {d.shape}")
        if not np.all(np.isfinite(d)):
            raise ValueError(f"{name}[{i}]: contains NaN or inf")
    return out


def validate_offsets(phase_offsets, n: int) -> np.ndarray:
    """``phase_offsets``: None or ``n`` pairs ``(start, end)`` -> ``(n, 2)`` array."""
    if phase_offsets is None:
        return np.tile([0.0, 1.0], (n, 1))
    off = np.asarray(phase_offsets, dtype=np.float64)
    if off.shape != (n, 2):
        raise ValueError(f"phase_offsets: expected shape ({n}, 2), found {off.shape}")
    if np.any(off < 0.0) or np.any(off > 1.0) or np.any(off[:, 1] <= off[:, 0]):
        raise ValueError("phase_offsets: expected 0 <= start < end <= 1 for every demonstration")
    return off


def demo_phases(n_steps: int, start: float = 0.0, end: float = 1.0) -> np.ndarray:
    """Phase grid of a demonstration: ``linspace(start, end, n_steps)`` -> ``(n_steps,)``."""
    return np.linspace(start, end, int(n_steps))


def fit_weights(demo: np.ndarray, basis: BasisModel, phases: np.ndarray | None = None) -> np.ndarray:
    """Least-squares basis weights of one demonstration.

    ``demo`` ``(n_steps, n_dofs)``, ``phases`` ``(n_steps,)`` (default ``linspace(0, 1)``)
    -> DOF-major weights ``(n_dofs * B,)``. Unregularised OLS solved by SVD (gelsd), as the
    reference does.
    """
    demo = np.asarray(demo, dtype=np.float64)
    if phases is None:
        phases = demo_phases(demo.shape[0])
    phi = basis.values(phases)
    coef = scipy.linalg.lstsq(phi, demo, lapack_driver="gelsd")[0]  # (B, n_dofs)
    return np.ascontiguousarray(coef.T).reshape(-1)
