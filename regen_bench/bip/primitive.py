"""Fitting a BIP prior from demonstrations (thesis Sec. 2.1.4 and 4.2.2).

Each demonstration ``(n_steps_i, n_dofs)`` is placed on the phase grid
``linspace(start_i, end_i, n_steps_i)`` (default ``(0, 1)``; incomplete cyclic segments use a
start or end phase of 0.5). Complete demonstrations are projected onto the basis by ordinary least
squares; partial ones get the posterior mean under the complete ones' prior
(:func:`~regen_bench.bip.demos.fit_partial_weights`). The prior is the mean and the unbiased
(``N - 1``) covariance of the per-demonstration weight vectors.
Weight vectors are DOF-major: ``w[d * B + j]`` is basis function ``j`` of DOF ``d``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .basis import BasisModel
from .demos import demo_phases, fit_partial_weights, fit_weights, is_complete, validate_demos, validate_offsets
from .noise import estimate_observation_noise

__all__ = [
    "Primitive",
    "fit_primitive",
    "fit_demo_weights",
    "fit_weights",
    "demo_phases",
    "validate_demos",
    "validate_offsets",
]


@dataclass(frozen=True)
class Primitive:
    """A fitted interaction primitive (the prior of the BIP filter).

    Attributes
    ----------
    basis : BasisModel with ``B`` functions
    n_dofs : int, D
    weights : ``(N, D * B)`` per-demonstration weights (DOF-major)
    mean : ``(D * B,)`` prior weight mean
    cov : ``(D * B, D * B)`` unbiased prior weight covariance (rank <= N - 1)
    phase_velocity_mean, phase_velocity_var : float, mean and population variance of
        ``(end_i - start_i) / n_steps_i`` (the reference's ``1 / T_i`` for full demos)
    cyclic : bool, the phase wraps from 1 to 0 during filtering
    noise : ``(D,)`` observation noise variances (:func:`estimate_observation_noise`)
    phase_offsets : ``(N, 2)`` start/end phases used for fitting
    """

    basis: BasisModel
    n_dofs: int
    weights: np.ndarray = field(repr=False)
    mean: np.ndarray = field(repr=False)
    cov: np.ndarray = field(repr=False)
    phase_velocity_mean: float
    phase_velocity_var: float
    cyclic: bool = False
    noise: np.ndarray = field(default=None, repr=False)
    phase_offsets: np.ndarray = field(default=None, repr=False)

    @property
    def n_basis(self) -> int:
        """B."""
        return self.basis.n_basis

    @property
    def n_demos(self) -> int:
        """N."""
        return self.weights.shape[0]

    @property
    def n_weights(self) -> int:
        """D * B."""
        return self.n_dofs * self.basis.n_basis

    def trajectory(self, weights, n_steps: int = 100) -> np.ndarray:
        """Project ``weights`` ``(D * B,)`` on ``linspace(0, 1, n_steps)`` -> ``(n_steps, D)``."""
        return self.basis.project(np.linspace(0.0, 1.0, n_steps), weights)

    def mean_trajectory(self, n_steps: int = 100) -> np.ndarray:
        """Mean weights projected on ``linspace(0, 1, n_steps)`` -> ``(n_steps, D)``."""
        return self.trajectory(self.mean, n_steps)

    def approximate_trajectory(self, demo, n_steps: int = 100) -> np.ndarray:
        """Fit ``demo`` ``(T, D)`` on ``linspace(0, 1, T)`` and project -> ``(n_steps, D)``."""
        return self.trajectory(fit_weights(demo, self.basis), n_steps)

    def probability_distribution(self, n_steps: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-phase mean and mean -/+ one (unbiased) std of the demos' projections.

        Returns ``(mean, lower, upper)``, each ``(n_steps, D)``.
        """
        phi = self.basis.values(np.linspace(0.0, 1.0, n_steps))  # (n, B)
        w = self.weights.reshape(self.n_demos, self.n_dofs, self.n_basis)
        traj = np.einsum("tb,ndb->ntd", phi, w)  # (N, n, D)
        mean = traj.mean(axis=0)
        std = traj.std(axis=0, ddof=1)
        return mean, mean - std, mean + std


def fit_primitive(demos: Sequence[np.ndarray], basis: BasisModel, phase_offsets=None,
                  cyclic: bool = False, noise: np.ndarray | None = None) -> Primitive:
    """Fit a :class:`Primitive` from demonstrations.

    Parameters
    ----------
    demos : list of ``(n_steps_i, n_dofs)`` arrays (lengths may differ)
    basis : BasisModel
    phase_offsets : optional ``(N, 2)`` ``(start_phase, end_phase)`` per demo; default ``(0, 1)``
    cyclic : mark the primitive cyclic (phase wraps during filtering)
    noise : optional ``(n_dofs,)`` observation noise; default
        :func:`~regen_bench.bip.noise.estimate_observation_noise` on the same demos and phases
        (also the observation noise of the partial demos' posterior fill-in)
    """
    demos = validate_demos(demos)
    off = validate_offsets(phase_offsets, len(demos))
    n_dofs = demos[0].shape[1]
    if noise is None:
        noise = estimate_observation_noise(demos, basis, phase_offsets=off)
    noise = np.asarray(noise, dtype=np.float64)
    if noise.shape != (n_dofs,):
        raise ValueError(f"noise: expected shape ({n_dofs},), found {noise.shape}")
    weights = fit_demo_weights(demos, basis, off, noise)
    mean = weights.mean(axis=0)
    cov = np.cov(weights, rowvar=False) if len(demos) > 1 else np.zeros((weights.shape[1],) * 2)
    # Initial phase velocity: phase span per sample, (end - start) / T_i (the reference's 1/T_i).
    vel = (off[:, 1] - off[:, 0]) / np.array([d.shape[0] for d in demos], dtype=np.float64)
    for a in (weights, mean, cov, noise, off):
        a.setflags(write=False)
    return Primitive(basis=basis, n_dofs=n_dofs, weights=weights, mean=mean, cov=np.atleast_2d(cov),
                     phase_velocity_mean=float(vel.mean()), phase_velocity_var=float(vel.var()),
                     cyclic=bool(cyclic), noise=noise, phase_offsets=off)


def fit_demo_weights(demos: Sequence[np.ndarray], basis: BasisModel, offsets: np.ndarray,
                     noise: np.ndarray) -> np.ndarray:
    """Per-demo weights ``(N, D * B)`` of ``demos`` ``(n_i, D)`` on their phase spans ``(N, 2)``:
    least squares for complete demos, :func:`~regen_bench.bip.demos.fit_partial_weights` (from the
    complete ones, observation noise ``noise`` ``(D,)``) for partial ones."""
    complete = is_complete(offsets)
    weights = np.empty((len(demos), demos[0].shape[1] * basis.n_basis))
    for i in np.flatnonzero(complete):
        weights[i] = fit_weights(demos[i], basis, demo_phases(demos[i].shape[0], *offsets[i]))
    for i in np.flatnonzero(~complete):
        weights[i] = fit_partial_weights(demos[i], basis, demo_phases(demos[i].shape[0], *offsets[i]),
                                         weights[complete], noise)
    return weights
