"""Pure numeric cores of the sampling BIP filters: ensemble Kalman filter and particle filter.

Members are rows. A member is ``[phase, phase_velocity, w]``; the ensemble is kept as two
blocks, ``x2`` ``(E, 2)`` (phase, velocity) and ``w`` ``(E, P)`` (DOF-major weights,
``P = D * B``). No ``S x S`` (state-size) matrix is ever formed: the covariance of an
ensemble lives in the span of its ``E`` members, as the factored EKF's lives in the span of
the demonstrations (:func:`~regen_bench.bip.ekf.weight_subspace`; prior draws are sampled in
that same span by :func:`sample_prior_weights`).

Cost of one EnKF update with ``r`` measured rows: ``O(E r B)`` for the member predictions,
``O(E r min(E, r))`` for the gain and ``O(E min(E, 2r) P)`` for moving the members
(:func:`enkf_update` picks the cheaper of the transform and the gain form). The particle
filter's update is ``O(E r B)``; resampling and roughening add ``O(E k P)`` (``k <= N - 1``) on the steps where the effective sample size drops below the threshold.

Every function takes arrays and returns new arrays (inputs are never modified).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

from .basis import BasisModel

__all__ = [
    "sample_prior_weights",
    "tile_members",
    "sample_phases",
    "predict_members",
    "member_predictions",
    "enkf_update",
    "wrap_members",
    "log_likelihood",
    "reference_density_weights",
    "normalise_log_weights",
    "effective_sample_size",
    "systematic_resample",
    "roughen",
    "weighted_mean",
]


def sample_prior_weights(mean: np.ndarray, subspace: np.ndarray, core: np.ndarray, n: int,
                         rng: np.random.Generator) -> np.ndarray:
    """``n`` draws of ``N(mean, V c V^T)`` in the span of the demonstrations -> ``(n, P)``.

    ``mean`` ``(P,)``; ``subspace`` ``V`` ``(P, k)`` and diagonal ``core`` ``c`` ``(k, k)`` from
    :func:`~regen_bench.bip.ekf.weight_subspace` (``V c V^T`` is the unbiased demo covariance,
    rank ``k <= N - 1``). ``O(n k P)``; never factorises a ``P x P`` matrix.
    """
    k = subspace.shape[1]
    z = rng.standard_normal((int(n), k)) * np.sqrt(np.maximum(np.diag(core), 0.0))
    return mean[None, :] + z @ subspace.T


def tile_members(weights: np.ndarray, n: int) -> np.ndarray:
    """Members from demonstrations: ``weights`` ``(N, P)`` cycled to ``n >= N`` rows ``(n, P)``
    (member ``j`` carries demo ``j mod N``; ``n = N`` is the demonstrations themselves)."""
    weights = np.asarray(weights, dtype=np.float64)
    if n < weights.shape[0]:
        raise ValueError(f"members: expected at least the {weights.shape[0]} demonstrations, found {n}")
    return np.ascontiguousarray(weights[np.arange(int(n)) % weights.shape[0]])


def sample_phases(n: int, phase_mean: float, velocity_mean: float, phase_var: float, velocity_var: float,
                  rng: np.random.Generator) -> np.ndarray:
    """Initial ``[phase, velocity]`` of ``n`` members from the phase prior
    ``N([phase_mean, velocity_mean], diag(phase_var, velocity_var))`` -> ``(n, 2)``."""
    z = rng.standard_normal((int(n), 2))
    z[:, 0] = phase_mean + math.sqrt(phase_var) * z[:, 0]
    z[:, 1] = velocity_mean + math.sqrt(velocity_var) * z[:, 1]
    return z


def predict_members(x2: np.ndarray, rng: np.random.Generator, time_delta: float = 1.0,
                    process_var: float = 1e-8) -> np.ndarray:
    """Constant-velocity prediction of every member -> new ``(E, 2)``.

    ``phase += dt * velocity``, the phase clipped to ``[0, 1]``, then process noise
    ``eps * sqrt(q) * (dt^2 / 2, dt)`` (the rank-one piecewise white noise of the EKF's ``Q``)
    added after the clip, as the reference does (phases may leave [0, 1] during the update).
    """
    dt = float(time_delta)
    out = np.empty_like(x2)
    np.clip(x2[:, 0] + dt * x2[:, 1], 0.0, 1.0, out=out[:, 0])
    eps = rng.standard_normal(x2.shape[0]) * math.sqrt(process_var)
    out[:, 0] += (0.5 * dt * dt) * eps
    out[:, 1] = x2[:, 1] + dt * eps
    return out


def member_predictions(basis: BasisModel, phases: np.ndarray, weights: np.ndarray, n_dofs: int,
                       rows) -> np.ndarray:
    """Each member's measurement at its own phase -> ``(E, r)``.

    ``phases`` ``(E,)``; ``weights`` ``(E, D * B)``; ``rows``: a slice or ``(r,)`` indices of
    the DOFs to predict. ``h[j, d] = phi(phase_j) . w_j[d]``; ``O(E r B)``.
    """
    phi = basis.values(phases)                                    # (E, B)
    w3 = weights.reshape(weights.shape[0], n_dofs, basis.n_basis)[:, rows, :]
    return np.matmul(w3, phi[:, :, None])[:, :, 0]


def _chol(a: np.ndarray) -> np.ndarray:
    c, info = lapack.dpotrf(a, lower=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"ensemble innovation matrix is not positive definite (potrf info={info})")
    return c


def _solve(c: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    x, info = lapack.dpotrs(c, rhs, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed (info={info})")
    return x


def enkf_update(x2: np.ndarray, w: np.ndarray, hx: np.ndarray, innovation: np.ndarray,
                noise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stochastic EnKF analysis of the members -> new ``(x2, w)``.

    ``x2`` ``(E, 2)``, ``w`` ``(E, P)``: the predicted members; ``hx`` ``(E, r)`` their
    predicted measurements; ``innovation`` ``(E, r)`` the perturbed observations minus ``hx``
    (rows whose gain is to be zeroed carry 0 here); ``noise`` ``(r,)`` the diagonal of R.

    With ``A`` the member deviations and ``S = (hx - mean) / sqrt(E - 1)``, the gain is
    ``K = A^T S C^-1 / sqrt(E - 1)``, ``C = S^T S + R`` (``r x r``), and every member block
    moves by ``G^T A / sqrt(E - 1)`` with the ``E x E`` transform ``G^T = innovation C^-1 S^T``.
    ``S`` is centred (``S^T 1 = 0``), so ``G^T A = G^T X`` and ``S^T A = S^T X``: the members
    are moved without forming their deviations. ``C^-1 S^T`` comes from an ``r x r`` Cholesky
    factor when ``r <= E`` and from the push-through identity ``R^-1 S^T (I + S R^-1 S^T)^-1``
    (an ``E x E`` factor) otherwise. When ``2 r < E`` the increment is applied in gain form
    ``(innovation C^-1)(S^T X)``, ``O(E r P)`` rather than ``O(E^2 P)``.
    """
    e = hx.shape[0]
    scale = 1.0 / math.sqrt(e - 1)
    s = (hx - hx.mean(axis=0)) * scale                            # (E, r), columns sum to 0
    r = s.shape[1]
    if 2 * r < e:                                                 # gain form
        cmat = s.T @ s
        cmat.reshape(-1)[:: r + 1] += noise
        y = _solve(_chol(cmat), innovation.T).T * scale            # innovation C^-1, (E, r)
        return x2 + y @ (s.T @ x2), w + y @ (s.T @ w)
    if r <= e:
        cmat = s.T @ s
        cmat.reshape(-1)[:: r + 1] += noise
        t = (innovation @ _solve(_chol(cmat), s.T)) * scale       # G^T, (E, E)
    else:
        sr = s / noise                                            # S R^-1, (E, r)
        inner = sr @ s.T
        inner.reshape(-1)[:: e + 1] += 1.0
        t = _solve(_chol(inner), sr @ innovation.T).T * scale     # innovation R^-1 S^T (I + ...)^-1
    t.reshape(-1)[:: e + 1] += 1.0                                # I + G^T: one product per block
    return t @ x2, t @ w


def wrap_members(x2: np.ndarray, estimate_phase: float) -> np.ndarray:
    """Cyclic roll-over: every member's phase minus 1 when the ensemble estimate is ``>= 1``
    (velocity unchanged) -> new ``(E, 2)`` (the input itself when nothing wraps)."""
    if estimate_phase < 1.0:
        return x2
    out = x2.copy()
    out[:, 0] -= 1.0
    return out


def log_likelihood(hx: np.ndarray, y: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """``log N(y; h_j, diag(noise))`` per member -> ``(E,)``. ``hx`` ``(E, r)``, ``y`` and
    ``noise`` ``(r,)``."""
    d = (y[None, :] - hx) / np.sqrt(noise)
    return -0.5 * np.einsum("er,er->e", d, d) - 0.5 * float(np.sum(np.log(2.0 * np.pi * noise)))


def reference_density_weights(weights: np.ndarray, hx: np.ndarray, y: np.ndarray,
                              noise: np.ndarray) -> np.ndarray:
    """The reference particle filter's importance update -> ``(E,)`` normalised.

    ``weights * N(y; h_j, R)`` with the density itself (``exp`` of the log density, so it
    underflows to 0.0 exactly where the reference's does), plus ``1e-300``, normalised to sum 1.
    """
    w = weights * np.exp(log_likelihood(hx, y, noise)) + 1e-300
    return w / w.sum()


def normalise_log_weights(log_weights: np.ndarray) -> np.ndarray:
    """``log_weights`` ``(E,)`` shifted so that ``sum(exp) = 1`` (log-sum-exp) -> ``(E,)``."""
    m = float(np.max(log_weights))
    if not math.isfinite(m):
        raise FloatingPointError("particle filter: every particle has zero likelihood")
    return log_weights - (m + math.log(float(np.sum(np.exp(log_weights - m)))))


def effective_sample_size(weights: np.ndarray) -> float:
    """``1 / sum(w^2)`` of normalised ``weights`` ``(E,)``."""
    return 1.0 / float(np.dot(weights, weights))


def systematic_resample(weights: np.ndarray, u: float) -> np.ndarray:
    """Systematic resampling -> ``(E,)`` indices: slot ``i`` takes the first particle whose
    cumulative weight exceeds ``(i + u) / E``, ``u`` in ``[0, 1)`` drawn once."""
    e = weights.shape[0]
    cum = np.cumsum(weights)
    idx = np.searchsorted(cum, (np.arange(e) + float(u)) / e, side="right")
    return np.minimum(idx, e - 1)


def roughen(x2: np.ndarray, w: np.ndarray, weights: np.ndarray, index: np.ndarray, bandwidth: float,
            rng: np.random.Generator, subspace: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Resampled members ``x[index]`` plus roughening noise (the regularised particle filter of
    Musso, Oudjane & Le Gland, 2001) -> new ``(x2, w)``.

    Each new member gets ``N(0, bandwidth^2 Sigma_w)``, ``Sigma_w`` the weighted covariance of
    the members *before* resampling, drawn as ``bandwidth * Z A~`` with
    ``A~ = sqrt(weights) (x - mean_w)`` and ``Z ~ N(0, I)``, over the members of non-negligible
    weight (``> 1e-16`` of the largest; the rest add < 1e-8 of the std). The jitter stays in the
    span of the members and shrinks with the posterior, so unobserved weights do not random-walk
    over repeated resamplings. With ``subspace`` ``V`` ``(P, k)`` (orthonormal, the members'
    weight deviations in its span, e.g. :func:`~regen_bench.bip.ekf.weight_subspace`) the
    weight block is drawn in ``k`` coordinates: ``O(E k P)`` instead of ``O(E E' P)``.
    """
    keep = np.flatnonzero(weights > 1e-16 * weights.max())
    sw = np.sqrt(weights[keep])[:, None]
    z = rng.standard_normal((index.shape[0], keep.size)) * float(bandwidth)
    a2 = sw * (x2[keep] - weights @ x2)
    aw = sw * (w[keep] - weights @ w)
    if subspace is None or subspace.shape[1] >= keep.size:
        return x2[index] + z @ a2, w[index] + z @ aw
    return x2[index] + z @ a2, w[index] + (z @ (aw @ subspace)) @ subspace.T


def weighted_mean(x2: np.ndarray, w: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """State estimate ``[phase, velocity, w]`` ``(2 + P,)``: the plain member average
    (``weights`` None) or the ``weights``-weighted one."""
    out = np.empty(2 + w.shape[1])
    if weights is None:
        weights = np.full(w.shape[0], 1.0 / w.shape[0])
    out[:2] = weights @ x2
    out[2:] = weights @ w
    return out
