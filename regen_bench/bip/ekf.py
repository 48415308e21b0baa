"""Pure EKF-SLAM predict/update functions for BIPs (thesis Sec. 2.1.4, eq. 2.2).

The state is ``s = [phase, phase_velocity, w]`` with ``w`` the DOF-major weights
``(D * B,)``, so ``S = 2 + D * B``. Every function takes arrays and returns *new* arrays; no
input is modified and no internal buffer is returned.

Three update paths share the same measurement model:

* :func:`update_reference` -- the reference's literal conventions: gain from the full
  ``D x D`` innovation (controlled DOFs carry an inflated noise), then the controlled DOFs'
  gain columns zeroed, and ``Sigma = (I - K H) Sigma`` without symmetrising.
* :func:`update_robust` -- dense, observed rows only, Cholesky solve, Joseph form, symmetric.
  ``O(S^2 m)`` for ``m`` observed DOFs (never ``O(S^3)``, never an ``S x S`` inverse).
* :func:`update_factored` -- the same equations as :func:`update_robust` on a covariance kept
  as ``Sigma = U C U^T`` with ``U = blockdiag(I_2, V)``. ``V`` ``(D * B, k)`` spans the
  demonstration weight deviations (``k <= N - 1``); process noise only touches the phase
  block, so the covariance never leaves span(U) and the factored filter is exact.
  ``O(m B k + r^2 m + m^3)`` per step with ``r = k + 2``.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from .basis import BasisModel

__all__ = [
    "process_noise",
    "predict",
    "clip_phase",
    "wrap_phase",
    "measurement_jacobian",
    "predicted_measurement",
    "update_reference",
    "update_robust",
    "update_factored",
    "weight_subspace",
    "FactoredCovariance",
]


def process_noise(time_delta: float = 1.0, process_var: float = 1e-8) -> np.ndarray:
    """Piecewise white-noise acceleration ``Q`` of ``[phase, velocity]`` -> ``(2, 2)``."""
    dt = float(time_delta)
    return process_var * np.array([[dt ** 4 / 4.0, dt ** 3 / 2.0], [dt ** 3 / 2.0, dt ** 2]])


def predict(mean: np.ndarray, cov: np.ndarray, time_delta: float = 1.0, process_var: float = 1e-8
            ) -> tuple[np.ndarray, np.ndarray]:
    """Constant-velocity phase prediction.

    ``mean`` ``(S,)``, ``cov`` ``(r, r)`` whose first two coordinates are ``[phase, velocity]``
    (the dense ``S x S`` covariance, or the factored core ``C``) -> new ``(mean, cov)``.
    ``G = I`` with ``G[0, 1] = dt``; ``Sigma = G Sigma G^T + Q`` done as a row and a column
    operation (exact: G is the identity plus one entry), ``O(r)`` work besides the copy.
    """
    dt = float(time_delta)
    m = np.array(mean, dtype=np.float64)
    m[0] += dt * m[1]
    c = np.array(cov, dtype=np.float64)
    c[0, :] += dt * c[1, :]   # G Sigma
    c[:, 0] += dt * c[:, 1]   # (G Sigma) G^T
    q01 = process_var * dt ** 3 / 2.0
    c[0, 0] += process_var * dt ** 4 / 4.0
    c[0, 1] += q01
    c[1, 0] += q01
    c[1, 1] += process_var * dt * dt
    return m, c


def clip_phase(mean: np.ndarray) -> np.ndarray:
    """Copy of ``mean`` ``(S,)`` with the phase clipped to ``[0, 1]``."""
    m = np.array(mean, dtype=np.float64)
    m[0] = min(max(m[0], 0.0), 1.0)
    return m


def wrap_phase(mean: np.ndarray) -> np.ndarray:
    """Cyclic primitives: copy of ``mean`` with 1 subtracted from a phase ``>= 1`` (the
    reference's roll-over; velocity and covariance unchanged)."""
    m = np.array(mean, dtype=np.float64)
    if m[0] >= 1.0:
        m[0] -= 1.0
    return m


def measurement_jacobian(basis: BasisModel, phase: float, weights: np.ndarray, n_dofs: int) -> np.ndarray:
    """Dense Jacobian ``H`` ``(D, S)`` of ``y = Psi(phase)^T w`` at ``(phase, weights)``.

    ``H[d, 0] = dphi(phase) . w_d``, ``H[d, 1] = 0``, ``H[d, 2 + d B: 2 + (d + 1) B] = phi``.
    ``weights`` ``(D * B,)``.
    """
    b = basis.n_basis
    phi, dphi = basis.evaluate(phase)
    w = np.asarray(weights, dtype=np.float64).reshape(n_dofs, b)
    h = np.zeros((n_dofs, 2 + n_dofs * b))
    h[:, 0] = w @ dphi
    idx = np.arange(n_dofs)
    h[:, 2:].reshape(n_dofs, n_dofs, b)[idx, idx, :] = phi
    return h


def predicted_measurement(basis: BasisModel, phase: float, weights: np.ndarray, n_dofs: int) -> np.ndarray:
    """``h(mu) = Psi(phase)^T w`` -> ``(D,)``. ``weights`` ``(D * B,)``."""
    w = np.asarray(weights, dtype=np.float64).reshape(n_dofs, basis.n_basis)
    return w @ basis.values(phase)[0]


def update_reference(mean: np.ndarray, cov: np.ndarray, h: np.ndarray, y: np.ndarray, noise: np.ndarray,
                     active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference's EKF update, literally (eq. 2.2).

    ``mean`` ``(S,)`` (phase already clipped), ``cov`` ``(S, S)`` (may be asymmetric),
    ``h`` ``(D, S)`` Jacobian, ``y`` ``(D,)`` (inactive entries are ignored), ``noise`` ``(D,)``
    diagonal of R (inactive DOFs inflated), ``active`` ``(D,)`` bool. Returns new ``(mean, cov)``.
    K = Sigma H^T (H Sigma H^T + R)^-1 (by a solve), inactive columns of K zeroed,
    mu += K (y - h(mu)), Sigma = (I - K H) Sigma; no symmetrisation.
    """
    pht = cov @ h.T                                   # Sigma H^T, literally (Sigma is asymmetric)
    innov = h @ pht + np.diag(noise)
    gain = scipy.linalg.solve(innov.T, pht.T, check_finite=False).T
    gain[:, ~np.asarray(active, dtype=bool)] = 0.0
    resid = np.where(active, y - h[:, 2:] @ mean[2:], 0.0)
    new_mean = mean + gain @ resid
    new_cov = cov - gain @ (h @ cov)                  # (I - K H) Sigma
    return new_mean, new_cov


def _chol_solve(innov: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``innov^-1 rhs`` for SPD ``innov`` ``(m, m)`` (only its lower triangle is read),
    ``rhs`` ``(m, r)`` -> ``(m, r)``."""
    c, info = lapack.dpotrf(innov, lower=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"innovation covariance is not positive definite (potrf info={info})")
    x, info = lapack.dpotrs(c, rhs, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed (info={info})")
    return x


def _gain_and_joseph(cov: np.ndarray, h: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kalman gain (transposed) and Joseph-form posterior for symmetric ``cov`` ``(r, r)``,
    ``h`` ``(m, r)``, ``R = diag(noise)`` ``(m,)``.

    Returns ``(x, cov_new)`` with ``x = S^-1 H P`` ``(m, r)`` (so ``K = x^T``) and
    ``cov_new = (I - K H) P (I - K H)^T + K R K^T`` symmetrised; ``O(r^2 m + m^3)``.
    """
    hp = h @ cov                                      # H P; P symmetric, so P H^T = hp^T
    innov = hp @ h.T                                  # S = H P H^T + R
    innov.reshape(-1)[:: innov.shape[0] + 1] += noise
    x = _chol_solve(innov, hp)                        # S^-1 H P = K^T
    a = cov - x.T @ hp                                # (I - K H) P
    out = a - (a @ h.T - x.T * noise) @ x             # ... (I - K H)^T + K R K^T
    out += out.T
    out *= 0.5
    return x, out


def update_robust(mean: np.ndarray, cov: np.ndarray, h_obs: np.ndarray, y_obs: np.ndarray,
                  noise_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dense robust update on the observed rows only.

    ``mean`` ``(S,)``, ``cov`` ``(S, S)`` symmetric, ``h_obs`` ``(m, S)`` the observed rows of
    H, ``y_obs`` ``(m,)``, ``noise_obs`` ``(m,)``. Cholesky solve, Joseph form. Returns new
    ``(mean, cov)``.
    """
    x, new_cov = _gain_and_joseph(cov, h_obs, noise_obs)
    new_mean = mean + x.T @ (y_obs - h_obs[:, 2:] @ mean[2:])
    return new_mean, new_cov


def update_factored(mean: np.ndarray, core: np.ndarray, basis: BasisModel, subspace_obs: np.ndarray,
                    subspace: np.ndarray, observed, y_obs: np.ndarray, noise_obs: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Robust update with ``Sigma = U C U^T``, ``U = blockdiag(I_2, V)``.

    Parameters
    ----------
    mean : ``(S,)`` predicted state mean (phase clipped)
    core : ``(r, r)`` symmetric C, ``r = 2 + k``
    subspace_obs : ``(m, k, B)`` V's rows of the observed DOFs, ``V[d B + j, :]`` at ``[i, :, j]``
    subspace : ``(D * B, k)`` V
    observed : ``(m,)`` int indices of the observed DOFs, or an equivalent ``slice``
    y_obs, noise_obs : ``(m,)``

    Returns new ``(mean, core)``. Same numbers as :func:`update_robust` on ``U C U^T``: the
    full gain is ``U K~`` and ``(I - U K~ H) U = U (I - K~ H U)``, so the Joseph form maps to C.
    """
    b = basis.n_basis
    m = subspace_obs.shape[0]
    phi, dphi = basis.evaluate(mean[0])
    w_obs = mean[2:].reshape(-1, b)[observed]          # (m, B)
    ht = np.empty((m, core.shape[0]))                  # H U, (m, r)
    ht[:, 0] = w_obs @ dphi
    ht[:, 1] = 0.0
    ht[:, 2:] = subspace_obs @ phi
    x, new_core = _gain_and_joseph(core, ht, noise_obs)
    dx = (y_obs - w_obs @ phi) @ x                     # K~ (y - h(mu)), (r,)
    new_mean = np.array(mean, dtype=np.float64)
    new_mean[:2] += dx[:2]
    new_mean[2:] += subspace @ dx[2:]
    return new_mean, new_core


def weight_subspace(weights: np.ndarray, rtol: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal basis of the demo-weight deviations and the covariance in it.

    ``weights`` ``(N, P)`` -> ``(V, c)``, ``V`` ``(P, k)`` and ``c`` ``(k, k)`` diagonal with
    ``V c V^T = np.cov(weights, rowvar=False)`` (up to rounding), ``k <= N - 1``.
    """
    n = weights.shape[0]
    if n < 2:
        return np.zeros((weights.shape[1], 0)), np.zeros((0, 0))
    dev = weights - weights.mean(axis=0)
    _, s, vt = np.linalg.svd(dev, full_matrices=False)
    tol = (s[0] if s.size else 0.0) * (max(dev.shape) * np.finfo(float).eps if rtol is None else rtol)
    k = int(np.sum(s > tol))
    return np.ascontiguousarray(vt[:k].T), np.diag(s[:k] ** 2 / (n - 1))


class FactoredCovariance:
    """Lazy covariance ``V C V^T`` (``(P, P)``) kept as factors ``V`` ``(P, k)``, ``C`` ``(k, k)``.

    ``np.asarray(obj)`` or :meth:`dense` materialises it; :meth:`diagonal` is ``O(P k^2)``.
    The factors are private copies (never shared with a filter).
    """

    def __init__(self, subspace: np.ndarray, core: np.ndarray):
        self.subspace = subspace
        self.core = core

    @property
    def shape(self) -> tuple[int, int]:
        """``(P, P)``."""
        p = self.subspace.shape[0]
        return (p, p)

    @property
    def rank(self) -> int:
        """Upper bound on the rank, ``k``."""
        return self.core.shape[0]

    def dense(self) -> np.ndarray:
        """``(P, P)`` array."""
        return self.subspace @ self.core @ self.subspace.T

    def diagonal(self) -> np.ndarray:
        """``(P,)`` diagonal."""
        return np.einsum("ik,kl,il->i", self.subspace, self.core, self.subspace, optimize=True)

    def __array__(self, dtype=None, copy=None):
        a = self.dense()
        return a if dtype is None else a.astype(dtype)

    def __repr__(self) -> str:
        return f"FactoredCovariance(shape={self.shape}, rank<={self.rank})"
