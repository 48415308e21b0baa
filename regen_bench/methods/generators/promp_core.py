"""Interaction ProMP numerics (Maeda et al., IJRR 2017): fit, closed-form conditioning, speed filter.

One ProMP per primitive over both agents: each demonstration ``(n, D)``
(observed DOFs first, ``D = D_o + D_c``) becomes DOF-major weights
``w (D B,)`` on a basis of ``B`` functions of the phase; the primitive is the
Gaussian ``N(mu_w, Sigma_w)`` of the demos' weights. A frame at phase ``x`` is
``y = H(x) w + noise`` with ``H(x)`` the block-diagonal basis rows.

The phase speed is inferred as in Maeda et al. Sec. 4: a grid of ``A``
time-scalings ``alpha`` (phase per step), each giving the phases
``x_t = min(alpha t, 1)`` of the observed frames so far; the likelihood of the
observed agent's frames under each is the Gaussian marginal, and the speed
of maximum likelihood is used. Conditioning on the observed DOFs only gives
the posterior over all weights, whose controlled rows at the current phase
are the command. :class:`SpeedFilter` does this recursively (one Kalman
update per observation and speed, exact for this linear Gaussian model);
:func:`condition_closed_form` is the batch formula it must equal.

Pure numpy; the movement_primitives package is not used (its ProMP conditions
all DOFs at one via-point and has no observation likelihood for the phase:
docs/methods/adding.md "Adding a method").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from regen_bench.bip.basis import BasisModel

__all__ = ["ProMPPrimitive", "fit_primitive", "speed_grid", "condition_closed_form", "SpeedFilter"]

_LOG2PI = float(np.log(2.0 * np.pi))


@dataclass(frozen=True)
class ProMPPrimitive:
    """One interaction ProMP.

    basis: ``B`` functions; mean ``(D B,)``, cov ``(D B, D B)`` DOF-major weight
    prior; noise ``(D_o,)`` observation variance of the observed DOFs;
    n_observed: ``D_o``; speeds ``(A,)`` the time-scaling grid (phase per step).
    """

    basis: BasisModel
    mean: np.ndarray
    cov: np.ndarray
    noise: np.ndarray
    n_observed: int
    speeds: np.ndarray

    @property
    def n_dofs(self) -> int:
        return int(self.mean.shape[0] // self.basis.n_basis)


def speed_grid(lengths: Sequence[int], n_speeds: int, margin: float) -> np.ndarray:
    """``(n_speeds,)`` geometric grid of phase speeds from ``1 / ((1 + margin)(max len - 1))`` to
    ``(1 + margin) / (min len - 1)``: the demos' own speeds, widened by ``margin`` each way."""
    lengths = np.asarray(lengths, dtype=np.float64)
    lo = 1.0 / ((1.0 + margin) * max(float(lengths.max()) - 1.0, 1.0))
    hi = (1.0 + margin) / max(float(lengths.min()) - 1.0, 1.0)
    return np.geomspace(lo, hi, int(n_speeds)) if n_speeds > 1 else np.array([np.sqrt(lo * hi)])


def _fit_weights(basis: BasisModel, demo: np.ndarray, span: tuple[float, float], ridge: float):
    """Ridge least squares of one demo ``(n, D)`` on ``basis`` -> (weights ``(D B,)``, residuals ``(n, D)``)."""
    phi = basis.values(np.linspace(span[0], span[1], demo.shape[0]))        # (n, B)
    gram = phi.T @ phi + ridge * np.eye(basis.n_basis)
    w = np.linalg.solve(gram, phi.T @ demo)                                 # (B, D)
    return w.T.reshape(-1), demo - phi @ w


def fit_primitive(basis: BasisModel, demos: Sequence[np.ndarray], spans: Sequence[tuple[float, float]],
                  n_observed: int, n_speeds: int, margin: float, prior_reg: float, noise_floor: float,
                  ridge: float = 1e-6) -> ProMPPrimitive:
    """A primitive from ``demos`` (each ``(n_j, D)``, observed DOFs first) on phase spans ``spans``.

    The weight covariance gets ``prior_reg I`` (fewer demos than weights); the observed DOFs'
    noise is the demos' mean squared fit residual, at least ``noise_floor``.
    """
    if len(demos) < 2:
        raise ValueError(f"a ProMP needs at least 2 demonstrations, got {len(demos)}")
    fits = [_fit_weights(basis, np.asarray(d, dtype=np.float64), s, ridge) for d, s in zip(demos, spans)]
    W = np.stack([w for w, _ in fits])                                      # (J, D B)
    resid = np.concatenate([r[:, :n_observed] for _, r in fits])
    noise = np.maximum(np.mean(resid ** 2, axis=0), noise_floor)
    cov = np.cov(W, rowvar=False) + prior_reg * np.eye(W.shape[1])
    return ProMPPrimitive(basis, W.mean(0), cov, noise, int(n_observed),
                          speed_grid([len(d) for d in demos], n_speeds, margin))


def _observed_rows(prim: ProMPPrimitive, phase: float) -> np.ndarray:
    """``H_o(phase)`` ``(D_o, D B)``: the observed DOFs' basis rows."""
    B = prim.basis.n_basis
    H = np.zeros((prim.n_observed, prim.mean.shape[0]))
    phi = prim.basis.values(phase)[0]
    for d in range(prim.n_observed):
        H[d, d * B:(d + 1) * B] = phi
    return H


def condition_closed_form(prim: ProMPPrimitive, observed: np.ndarray, speed: float):
    """Batch Gaussian conditioning on frames ``observed`` ``(n, D_o)`` at phases ``min(speed t, 1)``.

    Returns (posterior mean ``(D B,)``, posterior cov ``(D B, D B)``, log-likelihood of the frames).
    """
    n = observed.shape[0]
    H = np.vstack([_observed_rows(prim, min(speed * t, 1.0)) for t in range(n)])
    R = np.diag(np.tile(prim.noise, n))
    S = H @ prim.cov @ H.T + R
    e = observed.reshape(-1) - H @ prim.mean
    gain = prim.cov @ H.T @ np.linalg.inv(S)
    _, logdet = np.linalg.slogdet(S)
    ll = -0.5 * (e @ np.linalg.solve(S, e) + logdet + e.size * _LOG2PI)
    return prim.mean + gain @ e, prim.cov - gain @ H @ prim.cov, float(ll)


def _chol_solve(chol: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``S^-1 rhs`` for batched Cholesky factors ``chol`` ``(A, d, d)`` and ``rhs`` ``(A, d, m)``."""
    return np.linalg.solve(np.transpose(chol, (0, 2, 1)), np.linalg.solve(chol, rhs))


class SpeedFilter:
    """Recursive conditioning of one primitive under every speed of its grid at once.

    ``reset()`` starts an interaction; ``step(y)`` with ``y`` ``(D_o,)`` the next observed
    frame -> ``(phase, speed index, command (D_c,))``: the command at the current phase under
    the speed of maximum likelihood. State: means ``(A, D B)``, covs ``(A, D B, D B)``, ``(A,)``
    log-likelihoods and the step count; nothing grows with time.
    """

    def __init__(self, prim: ProMPPrimitive):
        self.prim = prim
        self.reset()

    def reset(self) -> None:
        A = self.prim.speeds.shape[0]
        self.means = np.repeat(self.prim.mean[None], A, axis=0)
        self.covs = np.repeat(self.prim.cov[None], A, axis=0)
        self.loglik = np.zeros(A)
        self.t = 0

    def _phases(self, t: int) -> np.ndarray:
        return np.minimum(self.prim.speeds * t, 1.0)

    def step(self, y: np.ndarray):
        p, B, D_o = self.prim, self.prim.basis.n_basis, self.prim.n_observed
        phases = self._phases(self.t)
        phi = p.basis.values(phases)                                         # (A, B)
        n_o = D_o * B
        mo = self.means[:, :n_o].reshape(-1, D_o, B)
        pred = np.einsum("adb,ab->ad", mo, phi)                              # (A, D_o)
        A, N = self.covs.shape[:2]
        sht = (self.covs[:, :, :n_o].reshape(A, N, D_o, B) @ phi[:, None, :, None])[..., 0]  # Sigma H^T (A, N, D_o)
        S = (sht[:, :n_o].reshape(A, D_o, B, D_o).transpose(0, 1, 3, 2) @ phi[:, None, :, None])[..., 0]
        S = 0.5 * (S + np.transpose(S, (0, 2, 1))) + np.diag(p.noise)[None]  # H Sigma H^T + R (A, D_o, D_o)
        e = np.asarray(y, dtype=np.float64)[None] - pred                     # (A, D_o)
        chol = np.linalg.cholesky(S)
        gain = np.transpose(_chol_solve(chol, np.transpose(sht, (0, 2, 1))), (0, 2, 1))  # (A, N, D_o)
        s_inv_e = _chol_solve(chol, e[..., None])[..., 0]
        logdet = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(1)
        self.loglik += -0.5 * (np.einsum("ad,ad->a", e, s_inv_e) + logdet + D_o * _LOG2PI)
        self.means += (gain @ e[..., None])[..., 0]
        self.covs -= gain @ np.transpose(sht, (0, 2, 1))
        self.covs = 0.5 * (self.covs + np.transpose(self.covs, (0, 2, 1)))
        best = int(np.argmax(self.loglik))
        phase = float(phases[best])
        self.t += 1
        w_c = self.means[best, n_o:].reshape(-1, B)
        return phase, best, w_c @ phi[best]
