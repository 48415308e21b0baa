"""Stateful sampling BIP filters (thin wrappers over :mod:`regen_bench.bip.ensemble`).

* :class:`EnsembleFilter` -- the ensemble BIP (Campbell, Stepputtis & Ben Amor, RSS 2019):
  a stochastic ensemble Kalman filter over ``[phase, velocity, w]``.
* :class:`ParticleFilter` -- a bootstrap particle filter over the same state.

Both have the interface of :class:`~regen_bench.bip.filter.BipFilter` (``reset``, ``step``,
``step_all``, ``generate``, ``predict_current``...), so the pipeline runs any of them.

Ensemble (``init``): ``"demos"`` -- the training demonstrations' weight vectors, cycled when
``n_members`` exceeds their number (``n_members`` None: exactly the demonstrations, the
reference's default); ``"prior"`` -- ``n_members`` draws of the fitted prior ``N(mu, Sigma)``
(sampled in the span of the demonstrations). Phase and velocity of every member are drawn
from the phase prior. Randomness comes only from the filter's ``numpy`` Generator, built from
``seed``; :meth:`reseed` restarts that stream (the pipeline does so at every interaction, so
an interaction's numbers do not depend on what ran before it).

Modes:

* ``"reference"`` reproduces the reference library's conventions (statistically; see
  ``tests/test_bip_ensemble.py``). EnKF: perturbations with standard deviation ``R_dd``
  (the variance used as a std), the gain from all DOFs' rows (controlled DOFs with the
  inflated noise) with the controlled DOFs' gain columns zeroed. PF: the product of
  densities (which underflows to 0.0), all DOFs in the likelihood (the unobserved DOFs'
  measurements are 0, as in the reference protocol), the unweighted average as the estimate,
  no roughening.
* ``"robust"`` (default) is the textbook filter: perturbations ``N(0, R)``, observed DOFs
  only; PF weights in log space, the weighted estimate, and roughening after resampling
  (jitter ``N(0, h^2 Sigma)``, ``Sigma`` the weighted covariance of the particles before
  resampling, ``h = roughening``: the regularised particle filter).

Resampling (PF, both modes): systematic, when the effective sample size drops below
``resample_ratio * E`` (the reference: ``< floor(0.5 E)``).
"""
from __future__ import annotations

import logging
import math

import numpy as np

from . import ekf, ensemble
from .filter import MODES, MeanGeneration, StepResult
from .primitive import Primitive

__all__ = ["EnsembleFilter", "ParticleFilter", "ENSEMBLE_INITS"]

log = logging.getLogger(__name__)

ENSEMBLE_INITS = ("demos", "prior")


class _SampledFilter(MeanGeneration):
    """Shared set-up, state and step skeleton of the EnKF and the PF."""

    kind = ""

    def __init__(self, primitive: Primitive, observed_dofs=None, mode: str = "robust",
                 n_members: int | None = None, init: str = "demos", process_var: float = 1e-8,
                 noise_scale: float = 1.0, controlled_noise: float = 1e4, time_delta: float = 1.0,
                 phase_var: float = 1e-4, initial_phase: float = 0.0, cyclic: bool | None = None,
                 seed: int | np.random.SeedSequence | None = 0):
        if mode not in MODES:
            raise ValueError(f"mode: expected one of {MODES}, found {mode!r}")
        if init not in ENSEMBLE_INITS:
            raise ValueError(f"init: expected one of {ENSEMBLE_INITS}, found {init!r}")
        d, n_demos = primitive.n_dofs, primitive.n_demos
        obs = np.arange(d // 2) if observed_dofs is None else np.asarray(observed_dofs, dtype=np.int64).reshape(-1)
        if obs.size == 0 or np.any(obs < 0) or np.any(obs >= d) or np.unique(obs).size != obs.size:
            raise ValueError(f"observed_dofs: expected distinct indices in [0, {d}), found {obs.tolist()}")
        e = n_demos if n_members is None else int(n_members)
        check_members(self.kind, e, n_demos, init)
        for name, v in (("process_var", process_var), ("controlled_noise", controlled_noise),
                        ("phase_var", phase_var)):
            if not v >= 0:
                raise ValueError(f"{name}: expected a non-negative float, found {v!r}")
        if not noise_scale > 0:
            raise ValueError(f"noise_scale: expected a positive float, found {noise_scale!r}")
        self.primitive, self.mode, self.init, self.n_members = primitive, mode, init, e
        self.observed_dofs = obs
        self.observed_dofs.setflags(write=False)
        self.process_var, self.time_delta = float(process_var), float(time_delta)
        self.phase_var, self.initial_phase = float(phase_var), float(initial_phase)
        self.cyclic = primitive.cyclic if cyclic is None else bool(cyclic)
        self.seed = seed
        self._noise_all = self._set_observation(primitive, obs, d, noise_scale, controlled_noise)
        # the span of the demonstrations (as the factored EKF's): prior draws, roughening
        self._subspace, self._core = ekf.weight_subspace(np.asarray(primitive.weights))
        self.reseed()

    # ------------------------------------------------------------------ state
    def reseed(self) -> None:
        """Restart the random stream from ``seed`` and go back to the prior."""
        self._rng = np.random.default_rng(self.seed)
        self.reset()

    def reset(self) -> None:
        """Back to the prior: a fresh ensemble drawn from the filter's random stream."""
        p, e = self.primitive, self.n_members
        if self.init == "prior":
            w = ensemble.sample_prior_weights(np.asarray(p.mean), self._subspace, self._core, e, self._rng)
        else:
            w = ensemble.tile_members(p.weights, e)
        self._x2 = ensemble.sample_phases(e, self.initial_phase, p.phase_velocity_mean, self.phase_var,
                                          p.phase_velocity_var, self._rng)
        self._w = w
        self._weights = np.full(e, 1.0 / e)
        self._log_weights = np.full(e, -math.log(e))
        self._mean = ensemble.weighted_mean(self._x2, self._w, None)
        self.n_steps = 0
        self.n_resampled = 0

    @property
    def members(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the members: ``(x2 (E, 2), w (E, D * B))``."""
        return self._x2.copy(), self._w.copy()

    @property
    def importance_weights(self) -> np.ndarray:
        """``(E,)`` normalised member weights (uniform for the EnKF)."""
        return self._weights.copy()

    def weight_covariance(self) -> ekf.FactoredCovariance:
        """Spread of the members' weights ``(D * B, D * B)``, lazily as ``V C V^T`` with
        ``V`` the (weighted) member deviations ``(P, E)``: never formed unless asked."""
        wts = self._estimate_weights()
        if wts is None:
            wts = np.full(self.n_members, 1.0 / self.n_members)
            corr = self.n_members / (self.n_members - 1.0)
        else:
            corr = 1.0
        dev = (self._w - wts @ self._w) * np.sqrt(wts * corr)[:, None]
        return ekf.FactoredCovariance(np.ascontiguousarray(dev.T), np.eye(self.n_members))

    def trajectory_spread(self, n_samples: int = 1, phase_lookahead: float = 0.0, dofs=None) -> np.ndarray:
        """Std over members of their weights projected on :meth:`generation_domain`
        -> ``(n_samples, D)`` (or ``len(dofs)``): the spread around :meth:`generate`."""
        phi = self.primitive.basis.values(self.generation_domain(n_samples, phase_lookahead))
        w = self._w.reshape(self.n_members, self._n_dofs, self._b)
        if dofs is not None:
            w = w[:, np.asarray(dofs)]
        traj = np.einsum("nb,edb->end", phi, w)
        wts = self._estimate_weights()
        if wts is None:
            return traj.std(axis=0, ddof=1)
        mean = np.einsum("e,end->nd", wts, traj)
        return np.sqrt(np.einsum("e,end->nd", wts, (traj - mean) ** 2))

    # ------------------------------------------------------------------ filtering
    def step(self, observation) -> StepResult:
        """Condition on one observation ``(m,)`` (or a full ``(D,)`` vector, of which only the
        observed entries are used). Returns :class:`~regen_bench.bip.filter.StepResult`."""
        y_obs = self._observation(observation)
        if self.mode == "reference":
            y = np.zeros(self._n_dofs)
            y[self.observed_dofs] = y_obs
            return self._step(y, slice(None), self._noise_full, self._active)
        return self._step(y_obs, self._obs_index, self._noise_obs, None)

    def prepare_step_all(self) -> None:
        """Nothing to build (kept for the pipeline's interface)."""

    def step_all(self, observation) -> StepResult:
        """Condition on one observation of EVERY DOF ``(D,)`` (robust mode only), every DOF's
        noise estimated like the observed ones'."""
        y = np.asarray(observation, dtype=np.float64).reshape(-1)
        if y.shape[0] != self._n_dofs:
            raise ValueError(f"observation: expected shape ({self._n_dofs},), found {y.shape}")
        if self.mode == "reference":
            raise ValueError("step_all: only the robust mode supports observing every DOF")
        return self._step(y, slice(None), self._noise_all, None)

    def _step(self, y, rows, noise, active) -> StepResult:
        x2 = ensemble.predict_members(self._x2, self._rng, self.time_delta, self.process_var)
        hx = ensemble.member_predictions(self.primitive.basis, x2[:, 0], self._w, self._n_dofs, rows)
        x2, self._w = self._update(x2, self._w, hx, y, noise, active)
        wts = self._estimate_weights()
        if self.cyclic:
            est = float(np.mean(x2[:, 0])) if wts is None else float(wts @ x2[:, 0])
            x2 = ensemble.wrap_members(x2, est)
        np.clip(x2[:, 0], 0.0, 1.0, out=x2[:, 0])
        self._x2 = x2
        self._mean = ensemble.weighted_mean(x2, self._w, wts)
        if not (math.isfinite(self._mean[0]) and math.isfinite(self._mean[1])):
            raise FloatingPointError(f"{self.kind} BIP filter diverged: non-finite phase")
        self.n_steps += 1
        return StepResult(float(self._mean[0]), self._mean[2:].copy(), None)

    def _estimate_weights(self):
        """Member weights of the estimate, or None for the plain average."""
        return None

    def _update(self, x2, w, hx, y, noise, active):
        raise NotImplementedError


class EnsembleFilter(_SampledFilter):
    """Ensemble BIP: stochastic EnKF over ``[phase, velocity, w]`` (see the module doc).

    Parameters as :class:`~regen_bench.bip.filter.BipFilter` (``mode``, ``process_var``,
    ``noise_scale``, ``controlled_noise``, ``time_delta``, ``phase_var``, ``initial_phase``,
    ``cyclic``) plus ``n_members`` (E >= 2; None: the number of demonstrations), ``init``
    ("demos" | "prior") and ``seed`` (of the filter's numpy Generator).
    """

    kind = "enkf"

    def _update(self, x2, w, hx, y, noise, active):
        e = hx.shape[0]
        std = noise if self.mode == "reference" else np.sqrt(noise)   # reference: R_dd used as std
        innov = (y[None, :] + self._rng.standard_normal((e, y.shape[0])) * std) - hx
        if active is not None:
            innov[:, ~active] = 0.0                                 # controlled gain columns zeroed
        return ensemble.enkf_update(x2, w, hx, innov, noise)


class ParticleFilter(_SampledFilter):
    """Particle-filter BIP over ``[phase, velocity, w]`` (see the module doc).

    Parameters as :class:`EnsembleFilter` (``n_members`` = particles; with ``init="demos"`` at
    least the number of demonstrations) plus ``resample_ratio`` (resample when the effective
    sample size is below ``resample_ratio * E``) and ``roughening`` (robust mode: bandwidth of
    the jitter added after resampling, 0 disables it).
    """

    kind = "pf"

    def __init__(self, primitive: Primitive, *args, resample_ratio: float = 0.5, roughening: float = 0.2,
                 **kwargs):
        if not 0.0 < resample_ratio <= 1.0:
            raise ValueError(f"resample_ratio: expected a float in (0, 1], found {resample_ratio!r}")
        if not roughening >= 0.0:
            raise ValueError(f"roughening: expected a non-negative float, found {roughening!r}")
        self.resample_ratio, self.roughening = float(resample_ratio), float(roughening)
        super().__init__(primitive, *args, **kwargs)

    def _estimate_weights(self):
        return None if self.mode == "reference" else self._weights

    def _update(self, x2, w, hx, y, noise, active):
        e = hx.shape[0]
        if self.mode == "reference":
            wts = ensemble.reference_density_weights(self._weights, hx, y, noise)
        else:
            self._log_weights = ensemble.normalise_log_weights(
                self._log_weights + ensemble.log_likelihood(hx, y, noise))
            # weights below e^-700 are set to 0: subnormal floats would slow every product ~100x
            wts = np.exp(np.maximum(self._log_weights, -745.0)) * (self._log_weights > -700.0)
        threshold = math.floor(self.resample_ratio * e) if self.mode == "reference" else self.resample_ratio * e
        if ensemble.effective_sample_size(wts) < threshold:
            idx = ensemble.systematic_resample(wts, self._rng.random())
            if self.mode == "robust" and self.roughening > 0:
                x2, w = ensemble.roughen(x2, w, wts, idx, self.roughening, self._rng, self._subspace)
            else:
                x2, w = x2[idx], w[idx]
            wts = np.full(e, 1.0 / e)
            self._log_weights = np.full(e, -math.log(e))
            self.n_resampled += 1
        self._weights = wts
        return x2, w


def check_members(kind: str, n_members: int, n_demos: int, init: str) -> None:
    """Bad ensemble sizes as one-line ValueErrors naming the option."""
    option = "bip.n_particles" if kind == "pf" else "bip.ensemble_size"
    if n_members < 2:
        raise ValueError(f"{option}: expected at least 2 members, found {n_members}")
    if init == "demos" and n_members < n_demos:
        raise ValueError(f"{option}: initialising from the demonstrations needs at least their number "
                         f"({n_demos}), found {n_members} (use bip.ensemble_init=prior for fewer)")
