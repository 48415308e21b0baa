"""``bip.selection=cv``: basis size and noise scale chosen by cross-validated controlled-agent MSE.

The grid (:data:`CV_BASIS_SIZES` x :data:`CV_NOISE_SCALES`, 5 x 4 points): a cap ``B`` restricts
``bip.candidates`` to the bases of at most ``B`` functions (the primitives' own criterion then
chooses among those, capped further by :func:`~regen_bench.pipeline.library.fittable_candidates`),
and ``bip.noise_scale`` is replaced by the grid's scale. Each point is scored on the training
split's CV folds (``prep.folds``, grouped by subject pair where the data name them; the test split
is never read): fit the library on a fold's fitting recordings, run the conditioner on its
validation recordings with their true classes (optimal classification) and the cell's gate, and
take the controlled agent's MSE in normalised joints (latent BIPs decoded by the cell's RWAE).
The point with the lowest mean over folds wins (ties: the smaller basis, then the smaller scale);
the library is then refitted on the whole training split with it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Sequence

import numpy as np

from regen_bench.bip import make_basis

__all__ = ["CV_BASIS_SIZES", "CV_NOISE_SCALES", "capped_candidates", "cv_mse", "select_by_cv"]

log = logging.getLogger(__name__)

#: caps on the basis size (functions per DOF) of the CV grid
CV_BASIS_SIZES = (3, 4, 6, 8, 12)
#: measurement-noise multipliers of the CV grid
CV_NOISE_SCALES = (1.0, 10.0, 100.0, 1000.0)


def capped_candidates(candidates, cap: int) -> tuple:
    """The candidates of at most ``cap`` basis functions (at least the smallest one)."""
    cands = tuple(tuple(c) for c in candidates)
    sizes = [make_basis(t, degree=d, scale=s).n_basis for t, d, s in cands]
    keep = tuple(c for c, n in zip(cands, sizes) if n <= cap)
    return keep or (cands[int(np.argmin(sizes))],)


def cv_mse(library, gate, perception, observed_rep: Sequence[np.ndarray], controlled: Sequence[np.ndarray],
           targets: Sequence[np.ndarray]) -> float:
    """Controlled-agent MSE of ``library`` with optimal classification over recordings given as
    ``observed_rep`` ``(T_i, D_rep)``, normalised ``controlled`` ``(T_i, D_c)`` and classes
    ``targets`` ``(T_i,)`` (inf when a filter diverges)."""
    from regen_bench.pipeline.regen import Conditioner

    cond = Conditioner(library, gate, perception)
    eye = np.eye(len(library.class_names))
    sq = []
    try:
        for rep, c, y in zip(observed_rep, controlled, targets):
            cond.reset(c[0])
            probs = eye[np.zeros(len(y), dtype=np.int64) if library.single else np.asarray(y, dtype=np.int64)]
            cmds = np.stack([cond.step(rep[t], probs[t])[2] for t in range(len(y))])
            sq.append(((cmds - c) ** 2).ravel())
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        log.info("cv: a filter failed (%s); scored inf", exc)
        return math.inf
    mse = float(np.mean(np.concatenate(sq)))
    return mse if math.isfinite(mse) else math.inf


def select_by_cv(fit, config, folds, gate, perception, observed_rep, controlled, targets):
    """Choose ``(candidates, noise_scale)`` on the grid; returns ``(config, rows)``.

    fit: ``(recording indices, config) -> PrimitiveLibrary`` on those recordings' demos;
    folds: ``(fit_idx, val_idx)`` pairs of training recordings; observed_rep, controlled, targets:
    per recording (all recordings, indexed by the folds). ``config``: the cell's
    :class:`~regen_bench.pipeline.library.BipConfig`; the returned one has the chosen candidates
    and noise scale. ``rows``: ``{"basis_cap", "noise_scale", "fold", "mse"}`` per grid point and fold.
    """
    if not folds:
        raise ValueError("bip.selection=cv needs CV folds of the training split (profile.n_folds >= 2)")
    rows, scores = [], {}
    for cap in CV_BASIS_SIZES:
        cands = capped_candidates(config.candidates, cap)
        # the noise scale only enters the filters (PrimitiveLibrary.make_filter), not the fit: one
        # fit per cap and fold serves every scale (a quarter of the fits, the same libraries)
        fitted = [fit([int(i) for i in fit_idx], dataclasses.replace(config, candidates=cands))
                  for fit_idx, _ in folds]
        for scale in CV_NOISE_SCALES:
            per_fold = []
            for f, ((_, val_idx), base) in enumerate(zip(folds, fitted)):
                lib = dataclasses.replace(base, config=dataclasses.replace(base.config, noise_scale=float(scale)))
                val = [int(i) for i in val_idx]
                mse = cv_mse(lib, gate, perception, [observed_rep[i] for i in val], [controlled[i] for i in val],
                             [targets[i] for i in val])
                per_fold.append(mse)
                rows.append({"basis_cap": cap, "noise_scale": float(scale), "fold": f, "mse": mse})
            scores[(cap, float(scale))] = float(np.mean(per_fold))
    cap, scale = min(scores, key=lambda k: (scores[k], k[0], k[1]))
    log.info("bip.selection=cv: basis cap %d, noise scale %g (CV MSE %.4f)", cap, scale, scores[(cap, scale)])
    return dataclasses.replace(config, candidates=capped_candidates(config.candidates, cap),
                               noise_scale=scale), rows
