"""Stateful BIP filter for streaming (thin wrapper over :mod:`regen_bench.bip.ekf`).

One observation per :meth:`BipFilter.step`; the controlled agent's DOFs are inferred.
Implementations (``impl``):

* ``"factored"`` (default for ``mode="robust"`` without covariance regularisation): the
  covariance is kept as ``U C U^T`` in the ``(N + 1)``-dimensional subspace spanned by the phase
  block and the demonstration-weight deviations; exact and ``O(m B r + r^2 m)`` per step.
* ``"dense"``: the plain ``S x S`` equations (the second oracle; used by ``mode="reference"``
  and whenever ``cov_regularization > 0`` makes the prior full rank).
"""
from __future__ import annotations

import logging
import math
from typing import NamedTuple

import numpy as np

from . import ekf
from .primitive import Primitive

__all__ = ["BipFilter", "StepResult", "MeanGeneration", "MODES", "IMPLS"]

log = logging.getLogger(__name__)

MODES = ("robust", "reference")
IMPLS = ("auto", "factored", "dense")


class StepResult(NamedTuple):
    """Result of :meth:`BipFilter.step` (unpacks as ``phase, w_mean, w_cov``).

    phase : float in [0, 1]
    weight_mean : ``(D * B,)`` posterior weight mean (a copy)
    weight_cov : ``(D * B, D * B)`` posterior weight covariance: an ndarray copy (dense) or a
        lazy :class:`~regen_bench.bip.ekf.FactoredCovariance` (``np.asarray`` materialises it);
        None from the sampling filters (their ``weight_covariance()`` gives the member spread)
    """

    phase: float
    weight_mean: np.ndarray
    weight_cov: object


class MeanGeneration:
    """State accessors and trajectory generation from a filter's estimate ``self._mean``
    ``[phase, velocity, w]`` (shared by :class:`BipFilter` and the sampling filters of
    :mod:`regen_bench.bip.ensemble_filter`; needs ``primitive``, ``_mean``, ``_n_dofs`` and ``_b``)."""

    @property
    def phase(self) -> float:
        """Current phase estimate in [0, 1]."""
        return float(self._mean[0])

    @property
    def phase_velocity(self) -> float:
        """Current phase velocity (phase per time step)."""
        return float(self._mean[1])

    @property
    def state_mean(self) -> np.ndarray:
        """``(S,)`` copy of the estimate ``[phase, velocity, w]``."""
        return self._mean.copy()

    @property
    def weight_mean(self) -> np.ndarray:
        """``(D * B,)`` copy of the estimated (posterior mean) weights."""
        return self._mean[2:].copy()

    def _set_observation(self, primitive, obs: np.ndarray, d: int, noise_scale: float,
                         controlled_noise: float) -> np.ndarray:
        """Observation layout shared by every filter: the observed-DOF index (a slice for a contiguous
        run: a view, no gather), the active mask ``(D,)`` and the per-DOF noise ``(D,)`` (observed rows
        from the demos times ``noise_scale``, controlled rows ``controlled_noise``). Returns the scaled
        demo noise ``(D,)``."""
        self._n_dofs, self._b = d, primitive.n_basis
        m = obs.size
        contiguous = bool(np.all(obs == np.arange(obs[0], obs[0] + m)))
        self._obs_index = slice(int(obs[0]), int(obs[0]) + m) if contiguous else obs
        self._active = np.zeros(d, dtype=bool)
        self._active[obs] = True
        self._noise_scale = float(noise_scale)
        noise = np.asarray(primitive.noise, dtype=np.float64) * float(noise_scale)
        self._noise_obs = np.ascontiguousarray(noise[obs])
        self._noise_full = np.where(self._active, noise, float(controlled_noise))
        return noise

    def _observation(self, y) -> np.ndarray:
        """``(m,)`` observed values from ``y``: ``(m,)`` as given, or a full ``(D,)`` vector."""
        y = np.asarray(y, dtype=np.float64).reshape(-1)
        if y.shape[0] == self._n_dofs:
            return y[self._obs_index]
        if y.shape[0] != self.observed_dofs.shape[0]:
            raise ValueError(f"observation: expected shape ({self.observed_dofs.shape[0]},) or "
                             f"({self._n_dofs},), found {y.shape}")
        return y

    def generate(self, n_samples: int = 1, phase_lookahead: float = 0.0, dofs=None) -> np.ndarray:
        """Trajectory from the posterior mean weights on ``linspace(target, 1, n_samples)``,
        ``target = clip(phase + phase_lookahead, 0, 1)``.

        Returns ``(n_samples, D)`` (or ``(n_samples, len(dofs))``).
        """
        n = int(n_samples)
        if n < 1:
            raise ValueError(f"n_samples: expected a positive integer, found {n_samples!r}")
        target = min(max(self._mean[0] + float(phase_lookahead), 0.0), 1.0)
        w = self._mean[2:].reshape(self._n_dofs, self._b)
        if dofs is not None:
            w = w[np.asarray(dofs)]
        if n == 1:
            return (w @ self.primitive.basis.evaluate(target)[0])[None, :]
        return self.primitive.basis.values(np.linspace(target, 1.0, n)) @ w.T

    def generation_domain(self, n_samples: int = 1, phase_lookahead: float = 0.0) -> np.ndarray:
        """Phases of :meth:`generate` -> ``(n_samples,)``."""
        target = min(max(self._mean[0] + float(phase_lookahead), 0.0), 1.0)
        return np.linspace(target, 1.0, int(n_samples))

    def predict_current(self, dofs=None) -> np.ndarray:
        """Basis projection at the current phase -> ``(D,)`` (or ``(len(dofs),)``): what the
        controlled agent executes now."""
        w = self._mean[2:].reshape(self._n_dofs, self._b)
        if dofs is not None:
            w = w[np.asarray(dofs)]
        return w @ self.primitive.basis.evaluate(self._mean[0])[0]


class BipFilter(MeanGeneration):
    """Phase-augmented EKF over a :class:`~regen_bench.bip.primitive.Primitive`.

    Parameters
    ----------
    primitive : the fitted prior (D DOFs, B basis functions)
    observed_dofs : ``(m,)`` indices of observed DOFs (default: the first half)
    mode : "robust" (observed rows only, Joseph form, symmetric) or "reference" (the
        reference's literal conventions)
    process_var : q of the phase process noise
    noise_scale : multiplies ``primitive.noise`` for the observed DOFs
    controlled_noise : R of the unobserved DOFs (used by ``mode="reference"`` only)
    time_delta : dt of the phase model
    phase_var : initial phase variance (velocity variance = ``primitive.phase_velocity_var``)
    initial_phase : initial phase mean
    cov_regularization : added to the prior weight covariance's diagonal (forces ``impl="dense"``)
    impl : "auto", "factored" or "dense"
    cyclic : override ``primitive.cyclic``
    """

    def __init__(self, primitive: Primitive, observed_dofs=None, mode: str = "robust",
                 process_var: float = 1e-8, noise_scale: float = 1.0, controlled_noise: float = 1e4,
                 time_delta: float = 1.0, phase_var: float = 1e-4, initial_phase: float = 0.0,
                 cov_regularization: float = 0.0, impl: str = "auto", cyclic: bool | None = None):
        if mode not in MODES:
            raise ValueError(f"mode: expected one of {MODES}, found {mode!r}")
        if impl not in IMPLS:
            raise ValueError(f"impl: expected one of {IMPLS}, found {impl!r}")
        d = primitive.n_dofs
        obs = np.arange(d // 2) if observed_dofs is None else np.asarray(observed_dofs, dtype=np.int64).reshape(-1)
        if obs.size == 0 or np.any(obs < 0) or np.any(obs >= d) or np.unique(obs).size != obs.size:
            raise ValueError(f"observed_dofs: expected distinct indices in [0, {d}), found {obs.tolist()}")
        for name, v in (("process_var", process_var), ("controlled_noise", controlled_noise),
                        ("cov_regularization", cov_regularization), ("phase_var", phase_var)):
            if not v >= 0:
                raise ValueError(f"{name}: expected a non-negative float, found {v!r}")
        if not noise_scale > 0:
            raise ValueError(f"noise_scale: expected a positive float, found {noise_scale!r}")
        if impl == "auto":
            impl = "factored" if (mode == "robust" and cov_regularization == 0) else "dense"
        if impl == "factored" and (mode != "robust" or cov_regularization > 0):
            raise ValueError("impl='factored' needs mode='robust' and cov_regularization == 0")
        self.primitive = primitive
        self.mode, self.impl = mode, impl
        self.observed_dofs = obs
        self.observed_dofs.setflags(write=False)
        self.process_var, self.time_delta = float(process_var), float(time_delta)
        self.phase_var, self.initial_phase = float(phase_var), float(initial_phase)
        self.cov_regularization = float(cov_regularization)
        self.cyclic = primitive.cyclic if cyclic is None else bool(cyclic)
        self._set_observation(primitive, obs, d, noise_scale, controlled_noise)
        if impl == "factored":
            v, c_w = ekf.weight_subspace(np.asarray(primitive.weights))
            self._subspace = v
            self._subspace.setflags(write=False)
            k = v.shape[1]
            # V's rows of the observed DOFs as (m, k, B) so that (V_obs @ phi) is (m, k)
            self._subspace_obs = np.ascontiguousarray(v.reshape(d, self._b, k)[obs].transpose(0, 2, 1))
            self._core0 = np.zeros((k + 2, k + 2))
            self._core0[2:, 2:] = c_w
        self.reset()

    kind = "ekf"

    # ------------------------------------------------------------------ state
    def reseed(self) -> None:
        """Same as :meth:`reset` (the EKF draws no random numbers; the sampling filters restart
        their random stream here)."""
        self.reset()

    def reset(self) -> None:
        """Back to the prior: phase ``initial_phase``, velocity ``phase_velocity_mean``."""
        p = self.primitive
        mean = np.empty(2 + p.n_weights)
        mean[0], mean[1] = self.initial_phase, p.phase_velocity_mean
        mean[2:] = p.mean
        self._mean = mean
        if self.impl == "factored":
            cov = self._core0.copy()
        else:
            cov = np.zeros((mean.size, mean.size))
            cov[2:, 2:] = p.cov
            if self.cov_regularization > 0:
                cov[2:, 2:] += self.cov_regularization * np.eye(p.n_weights)
        cov[0, 0], cov[1, 1] = self.phase_var, p.phase_velocity_var
        self._cov = cov
        self._predicted = None
        self.n_steps = 0

    def state_covariance(self) -> np.ndarray:
        """``(S, S)`` dense posterior covariance (a new array)."""
        if self.impl == "dense":
            return self._cov.copy()
        r = self._cov.shape[0]
        s = 2 + self.primitive.n_weights
        u = np.zeros((s, r))
        u[0, 0] = u[1, 1] = 1.0
        u[2:, 2:] = self._subspace
        return u @ self._cov @ u.T

    def weight_covariance(self):
        """Posterior weight covariance ``(D * B, D * B)``: an ndarray (dense) or a lazy
        :class:`~regen_bench.bip.ekf.FactoredCovariance`."""
        if self.impl == "dense":
            return self._cov[2:, 2:].copy()
        return ekf.FactoredCovariance(self._subspace, self._cov[2:, 2:].copy())

    # ------------------------------------------------------------------ filtering
    def step(self, observation) -> StepResult:
        """Condition on one observation.

        ``observation``: ``(m,)`` values of the observed DOFs or a full ``(D,)`` vector (only
        the observed entries are used). Returns :class:`StepResult` ``(phase, weight_mean
        (D * B,), weight_cov (D * B, D * B))``.
        """
        y_obs = self._observation(observation)
        if self.impl == "factored":
            return self._step(y_obs, self._obs_index, self.observed_dofs, self._noise_obs, self._subspace_obs)
        return self._step(y_obs, self._obs_index, self.observed_dofs, self._noise_obs, None)

    def step_all(self, observation) -> StepResult:
        """Condition on one observation of EVERY DOF ``(D,)``, e.g. the controlled agent's known
        pose when a primitive starts (the robot knows where it is). Same predict/update as
        :meth:`step`, with all rows observed and the controlled rows' noise estimated like the
        observed ones'."""
        y = np.asarray(observation, dtype=np.float64).reshape(-1)
        if y.shape[0] != self._n_dofs:
            raise ValueError(f"observation: expected shape ({self._n_dofs},), found {y.shape}")
        self.prepare_step_all()
        if self.mode == "reference":
            raise ValueError("step_all: only the robust mode supports observing every DOF")
        return self._step(y, slice(0, self._n_dofs), np.arange(self._n_dofs), self._all_noise,
                          self._all_subspace_obs)

    def prepare_step_all(self) -> None:
        """Build what :meth:`step_all` needs now (once), so no step pays for it later."""
        if not hasattr(self, "_all_noise"):
            d = self._n_dofs
            self._all_noise = np.ascontiguousarray(np.asarray(self.primitive.noise, dtype=np.float64)
                                                   * self._noise_scale)
            if self.impl == "factored":
                k = self._subspace.shape[1]
                self._all_subspace_obs = np.ascontiguousarray(
                    self._subspace.reshape(d, self._b, k).transpose(0, 2, 1))
            else:
                self._all_subspace_obs = None

    def _step(self, y_obs, obs_index, observed_dofs, noise_obs, subspace_obs) -> StepResult:
        basis, d = self.primitive.basis, self._n_dofs
        mean, cov = ekf.predict(self._mean, self._cov, self.time_delta, self.process_var)
        mean[0] = min(max(mean[0], 0.0), 1.0)        # predicted phase clipped (fresh array)
        self._predicted = mean
        if self.impl == "factored":
            mean, cov = ekf.update_factored(mean, cov, basis, subspace_obs, self._subspace,
                                            obs_index, y_obs, noise_obs)
        else:
            h = ekf.measurement_jacobian(basis, mean[0], mean[2:], d)
            if self.mode == "reference":
                y = np.zeros(d)
                y[observed_dofs] = y_obs
                mean, cov = ekf.update_reference(mean, cov, h, y, self._noise_full, self._active)
            else:
                mean, cov = ekf.update_robust(mean, cov, h[observed_dofs], y_obs, noise_obs)
        if self.cyclic and mean[0] >= 1.0:          # roll over (update output is a fresh array)
            mean[0] -= 1.0
        mean[0] = min(max(mean[0], 0.0), 1.0)
        if not (math.isfinite(mean[0]) and math.isfinite(mean[1])):
            raise FloatingPointError("BIP filter diverged: non-finite phase")
        self._mean, self._cov = mean, cov
        self.n_steps += 1
        return StepResult(float(mean[0]), mean[2:].copy(), self.weight_covariance())

    def last_jacobian(self) -> np.ndarray | None:
        """Jacobian ``H`` ``(D, S)`` of the last step, at its predicted (clipped) phase and
        predicted weights; None before the first step. Computed on demand."""
        if self._predicted is None:
            return None
        p = self._predicted
        return ekf.measurement_jacobian(self.primitive.basis, p[0], p[2:], self._n_dofs)
