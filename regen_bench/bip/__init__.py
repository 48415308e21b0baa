"""Bayesian Interaction Primitives (thesis Sec. 2.1.4, 3.2.4, 4.2.2): our own numpy engine.

Shapes: demonstrations and trajectories are ``(n_steps, n_dofs)``; weights are DOF-major
``(n_dofs * B,)``; the filter state is ``[phase, phase_velocity, weights]`` of size
``S = 2 + n_dofs * B``.

>>> basis = make_basis("gaussian", degree=8, scale=0.02)
>>> prim = fit_primitive(demos, basis)                       # demos: list of (T_i, D)
>>> filt = BipFilter(prim, observed_dofs=np.arange(D // 2))
>>> phase, w_mean, w_cov = filt.step(y_obs)                  # y_obs: (D // 2,)
>>> robot_now = filt.predict_current(dofs=np.arange(D // 2, D))

The ensemble BIP (:class:`EnsembleFilter`) and :class:`ParticleFilter` have the same interface;
:func:`~regen_bench.bip.options.make_filter` builds any of the three by name.
"""
from .basis import BASIS_KINDS, BasisModel, GaussianBasis, PolynomialBasis, SigmoidalBasis, make_basis
from . import ensemble
from .ekf import FactoredCovariance
from .ensemble_filter import ENSEMBLE_INITS, EnsembleFilter, ParticleFilter
from .filter import BipFilter, StepResult
from .noise import estimate_observation_noise
from .primitive import Primitive, fit_primitive, fit_weights
from .selection import BasisScore, basis_candidates, information_criteria, select_basis

__all__ = [
    "BASIS_KINDS",
    "BasisModel",
    "GaussianBasis",
    "SigmoidalBasis",
    "PolynomialBasis",
    "make_basis",
    "Primitive",
    "fit_primitive",
    "fit_weights",
    "estimate_observation_noise",
    "BipFilter",
    "EnsembleFilter",
    "ParticleFilter",
    "ENSEMBLE_INITS",
    "ensemble",
    "StepResult",
    "FactoredCovariance",
    "BasisScore",
    "basis_candidates",
    "information_criteria",
    "select_basis",
]
