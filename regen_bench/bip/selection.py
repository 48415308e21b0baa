"""Basis-model selection by information criteria (thesis Sec. 4.2.2).

For each candidate basis and demonstration: fit on the demo's phases, then
``LL = sum_t log N(y_t; yhat_t, error_var * I_D)`` (the reference uses ``error_std = 0.05``
directly as the variance). With ``k = B * penalty`` parameters (per DOF, not ``D * B``):
``AIC = 2k - 2 LL`` and ``BIC = ln(T) k - 2 LL``, both averaged over demonstrations.
Candidates are built with centres ending at phase 1.0, like the reference's selection.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from .basis import BasisModel, make_basis
from .noise import demo_mse
from .primitive import demo_phases, fit_weights, validate_demos, validate_offsets

__all__ = ["BasisScore", "information_criteria", "estimated_information_criteria", "select_basis",
           "basis_candidates"]


@dataclass(frozen=True)
class BasisScore:
    """One row of the selection table.

    ``mse`` is ``(n_dofs,)``: the per-DOF regression MSE averaged over demos.
    """

    kind: str
    degree: int
    scale: float
    aic: float
    bic: float
    mse: np.ndarray

    def as_dict(self) -> dict:
        """Tidy record (``mse`` as a list)."""
        return {"kind": self.kind, "degree": self.degree, "scale": self.scale,
                "aic": self.aic, "bic": self.bic, "mse": self.mse.tolist()}


def basis_candidates(degrees: Iterable[int] = range(2, 25), scales: Iterable[float] = (0.01, 0.04, 0.07)
                     ) -> list[tuple[str, int, float | None]]:
    """Grid in the reference's order: polynomial per degree, then Gaussian and sigmoidal
    per (degree, scale). Returns ``[(kind, degree, scale), ...]``."""
    degrees, scales = list(degrees), list(scales)
    grid: list[tuple[str, int, float | None]] = [("polynomial", int(d), None) for d in degrees]
    for kind in ("gaussian", "sigmoidal"):
        grid += [(kind, int(d), float(s)) for d in degrees for s in scales]
    return grid


def information_criteria(demos, basis: BasisModel, phase_offsets=None, error_var: float | None = 0.05,
                         penalty: float = 1.0) -> tuple[float, float]:
    """Mean AIC and BIC over demos for one basis. ``demos``: list of ``(T_i, D)``.

    ``error_var=None``: :func:`estimated_information_criteria` (the residual variance estimated
    from the demos) instead of the reference's fixed variance."""
    if error_var is None:
        return estimated_information_criteria(demos, basis, phase_offsets)
    demos = validate_demos(demos)
    off = validate_offsets(phase_offsets, len(demos))
    k = basis.n_basis * penalty
    aic, bic = [], []
    for d, (a, b) in zip(demos, off):
        x = demo_phases(d.shape[0], a, b)
        resid = d - basis.project(x, fit_weights(d, basis, x))
        n_steps, n_dofs = d.shape
        # log N(r; 0, v I_D) summed over time
        ll = -0.5 * (n_steps * n_dofs * np.log(2.0 * np.pi * error_var) + np.sum(resid * resid) / error_var)
        aic.append(2.0 * k - 2.0 * ll)
        bic.append(np.log(n_steps) * k - 2.0 * ll)
    return float(np.mean(aic)), float(np.mean(bic))


def estimated_information_criteria(demos, basis: BasisModel, phase_offsets=None) -> tuple[float, float]:
    """Mean AIC and BIC over demos with the residual variance estimated from the demos
    (``bip.selection=bic``).

    Per DOF ``d`` the maximum-likelihood variance pooled over the demos,
    ``s2_d = sum_i RSS_id / sum_i T_i`` (floored at 1e-12); per demo ``i`` (``T_i D``
    observations, ``k = B D`` weights) ``LL_i = -1/2 sum_d (T_i ln(2 pi s2_d) + RSS_id / s2_d)``,
    ``AIC_i = 2k - 2 LL_i``, ``BIC_i = ln(T_i D) k - 2 LL_i``. A larger basis must now buy its
    weights with a real drop of the residual, whatever the data's scale (the fixed 0.05 of the
    reference makes any z-scored residual look negligible and picks the largest basis).
    """
    demos = validate_demos(demos)
    off = validate_offsets(phase_offsets, len(demos))
    rss = []
    for d, (a, b) in zip(demos, off):
        x = demo_phases(d.shape[0], a, b)
        r = d - basis.project(x, fit_weights(d, basis, x))
        rss.append(np.sum(r * r, axis=0))  # (D,)
    rss = np.stack(rss)  # (N, D)
    steps = np.array([d.shape[0] for d in demos], dtype=np.float64)
    s2 = np.maximum(rss.sum(axis=0) / steps.sum(), 1e-12)  # (D,)
    n_dofs = demos[0].shape[1]
    k = basis.n_basis * n_dofs
    ll = -0.5 * (steps[:, None] * np.log(2.0 * np.pi * s2)[None] + rss / s2[None]).sum(axis=1)  # (N,)
    aic = 2.0 * k - 2.0 * ll
    bic = np.log(steps * n_dofs) * k - 2.0 * ll
    return float(aic.mean()), float(bic.mean())


def select_basis(demos: Sequence[np.ndarray], candidates=None, criterion: str = "bic", phase_offsets=None,
                 error_var: float | None = 0.05, penalty: float = 1.0, end: float = 1.0
                 ) -> tuple[BasisModel, list[BasisScore]]:
    """Choose the basis minimising AIC or BIC.

    Parameters
    ----------
    demos : list of ``(n_steps_i, n_dofs)``
    candidates : list of ``(kind, degree, scale)`` or BasisModel; default :func:`basis_candidates`
    criterion : "aic" or "bic"
    phase_offsets : optional ``(N, 2)`` per-demo phase spans
    error_var : the reference's fixed residual variance; None: estimated from the demos
        (:func:`estimated_information_criteria`)
    end : last centre of candidates given as tuples (reference selection: 1.0)

    Returns ``(best_basis, table)``, table = list of :class:`BasisScore` in candidate order.
    """
    criterion = str(criterion).lower()
    if criterion not in ("aic", "bic"):
        raise ValueError(f"criterion: expected 'aic' or 'bic', found {criterion!r}")
    demos = validate_demos(demos)
    off = validate_offsets(phase_offsets, len(demos))
    models = []
    for c in (basis_candidates() if candidates is None else candidates):
        models.append(c if isinstance(c, BasisModel) else make_basis(c[0], c[1], c[2], end=end))
    if not models:
        raise ValueError("candidates: expected at least one candidate basis")
    table = []
    for m in models:
        aic, bic = information_criteria(demos, m, off, error_var, penalty)
        mse = np.mean([demo_mse(d, m, demo_phases(d.shape[0], a, b)) for d, (a, b) in zip(demos, off)], axis=0)
        table.append(BasisScore(m.kind, m.degree, float(getattr(m, "scale", np.nan)), aic, bic, mse))
    scores = [getattr(r, criterion) for r in table]
    return models[int(np.argmin(scores))], table
