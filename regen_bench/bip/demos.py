"""Demonstration checks, phase grids and basis weights (shared by the BIP modules).

Shapes: a demonstration is ``(n_steps, n_dofs)``; weights are DOF-major ``(n_dofs * B,)``.

A complete demonstration (phase span ``(0, 1)``) is fitted by least squares, as the reference
does. A partial one (a half cycle, span ``(0, 0.5)`` or ``(0.5, 1)``, thesis 4.2.3) leaves the
weights of the basis functions whose support lies in the missing half unconstrained by data:
least squares makes them explode (measured on NuiSI: 1e5-1e6 against <= 4.3 for complete demos).
:func:`fit_partial_weights` takes them from the complete demos instead: the posterior mean under
the complete demos' Gaussian prior, the covered steps being the observation
(:data:`MIN_COMPLETE` or more complete demos), else a ridge towards their mean (or towards 0
without any complete demo).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from .basis import BasisModel

__all__ = ["validate_demos", "validate_offsets", "demo_phases", "fit_weights", "is_complete",
           "posterior_weights", "ridge_weights", "fit_partial_weights", "MIN_COMPLETE", "PARTIAL_RIDGE",
           "PARTIAL_NOISE_FLOOR"]

#: complete demos a primitive needs for the posterior fill-in of its partial demos (a covariance)
MIN_COMPLETE = 2
#: ridge of the fallback fill-in, per basis weight (weights in the demos' units; the issue measured
#: 1e-6 and 1e-3 alike on NuiSI CL Seg)
PARTIAL_RIDGE = 1e-3
#: floor on the per-DOF observation noise of the posterior fill-in (``bip.noise_floor``'s default)
PARTIAL_NOISE_FLOOR = 1e-3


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


def is_complete(offsets: np.ndarray) -> np.ndarray:
    """``(N, 2)`` phase spans -> ``(N,)`` bool, True where a demo covers the whole phase ``(0, 1)``."""
    off = np.asarray(offsets, dtype=np.float64).reshape(-1, 2)
    return (off[:, 0] == 0.0) & (off[:, 1] == 1.0)


def posterior_weights(demo: np.ndarray, basis: BasisModel, phases: np.ndarray, prior_mean: np.ndarray,
                      prior_cov: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Posterior mean of a demo's weights under a Gaussian prior, its steps the observation.

    ``demo`` ``(n, D)`` on ``phases`` ``(n,)``; ``prior_mean`` ``(D * B,)``, ``prior_cov``
    ``(D * B, D * B)`` (DOF-major, may be singular); ``noise`` ``(D,)`` per-DOF observation
    variance (> 0). With ``H`` the ``(D n, D B)`` block-diagonal basis matrix and ``y`` the
    DOF-major stacked demo: ``mean + cov H^T (H cov H^T + R)^-1 (y - H mean)`` -> ``(D * B,)``.
    """
    demo = np.asarray(demo, dtype=np.float64)
    n, n_dofs = demo.shape
    phi = basis.values(phases)  # (n, B)
    h = scipy.linalg.block_diag(*([phi] * n_dofs))  # (D n, D B)
    y = demo.T.reshape(-1)  # DOF-major (D n,)
    ch = prior_cov @ h.T  # (D B, D n)
    s = h @ ch
    s[np.diag_indices_from(s)] += np.repeat(np.asarray(noise, dtype=np.float64), n)
    gain = scipy.linalg.cho_solve(scipy.linalg.cho_factor(s), y - h @ prior_mean)
    return prior_mean + ch @ gain


def ridge_weights(demo: np.ndarray, basis: BasisModel, phases: np.ndarray, target: np.ndarray,
                  ridge: float = PARTIAL_RIDGE) -> np.ndarray:
    """Weights minimising ``||Phi w_d - y_d||^2 + ridge ||w_d - target_d||^2`` per DOF.

    ``demo`` ``(n, D)``, ``phases`` ``(n,)``, ``target`` ``(D * B,)`` DOF-major -> ``(D * B,)``.
    """
    demo = np.asarray(demo, dtype=np.float64)
    phi = basis.values(phases)  # (n, B)
    b = phi.shape[1]
    t = np.asarray(target, dtype=np.float64).reshape(demo.shape[1], b)  # (D, B)
    lhs = phi.T @ phi + float(ridge) * np.eye(b)
    rhs = phi.T @ demo + float(ridge) * t.T  # (B, D)
    return np.ascontiguousarray(scipy.linalg.solve(lhs, rhs, assume_a="pos").T).reshape(-1)


def fit_partial_weights(demo: np.ndarray, basis: BasisModel, phases: np.ndarray, complete_weights: np.ndarray,
                        noise: np.ndarray) -> np.ndarray:
    """Weights of a partial demo ``(n, D)`` on ``phases`` ``(n,)`` -> ``(D * B,)``.

    ``complete_weights`` ``(N_c, D * B)``: the least-squares weights of the primitive's complete
    demos. With ``N_c >= MIN_COMPLETE``: :func:`posterior_weights` under their mean and unbiased
    covariance with the observation noise ``max(noise, PARTIAL_NOISE_FLOOR)`` ``(D,)``; with fewer
    a covariance is not available: :func:`ridge_weights` towards their mean (``N_c = 1``) or
    towards 0 (none; the z-scored data's training mean).
    """
    cw = np.asarray(complete_weights, dtype=np.float64).reshape(-1, demo.shape[1] * basis.n_basis)
    if cw.shape[0] >= MIN_COMPLETE:
        noise = np.maximum(np.asarray(noise, dtype=np.float64), PARTIAL_NOISE_FLOOR)
        return posterior_weights(demo, basis, phases, cw.mean(axis=0), np.cov(cw, rowvar=False), noise)
    target = cw.mean(axis=0) if cw.shape[0] else np.zeros(cw.shape[1])
    return ridge_weights(demo, basis, phases, target)
