"""bip.selection variants: BIC with an estimated residual variance, and the CV choice of basis and noise."""

import numpy as np
import pytest

from regen_bench.bip import make_basis, select_basis
from regen_bench.bip.selection import estimated_information_criteria, information_criteria

GRID = [("gaussian", n, s) for n, s in ((3, 0.08), (4, 0.05), (6, 0.025), (8, 0.015), (12, 0.007), (16, 0.004))]


def _smooth_demos(seed=0, n=8, steps=40, noise=0.15, dofs=12):
    """z-scored-like demos: two harmonics per DOF (a 4-6-function signal) plus white noise
    (residual variance 0.02, like the z-scored recordings' basis fits)."""
    rng = np.random.default_rng(seed)
    x = np.linspace(0, 1, steps)
    return [np.stack([np.sin(2 * np.pi * x + p) + 0.3 * np.cos(4 * np.pi * x + p) for p in rng.uniform(0, 1, dofs)], 1)
            + noise * rng.standard_normal((steps, dofs)) for _ in range(n)]


def test_estimated_variance_bic_stops_where_the_residual_stops_falling():
    demos = _smooth_demos()
    fixed, _ = select_basis(demos, candidates=GRID, criterion="bic")
    estimated, table = select_basis(demos, candidates=GRID, criterion="bic", error_var=None)
    assert fixed.n_basis == 16  # intprim's fixed 0.05: every residual looks negligible, the largest wins
    assert 4 <= estimated.n_basis <= 8, [(r.degree, round(r.bic, 1)) for r in table]
    # hand check of one value: pooled per-DOF variance, k = B D per demo
    basis = make_basis("gaussian", 4, 0.05)
    rss = np.stack([((d - basis.project(np.linspace(0, 1, 40), _ols(d, basis))) ** 2).sum(0) for d in demos])
    s2 = rss.sum(0) / (40 * len(demos))
    ll = -0.5 * (40 * np.log(2 * np.pi * s2)[None] + rss / s2).sum(1)
    assert np.isclose(estimated_information_criteria(demos, basis)[1], np.mean(np.log(40 * 12) * 4 * 12 - 2 * ll))
    assert information_criteria(demos, basis, error_var=None) == estimated_information_criteria(demos, basis)


def _ols(d, basis):
    from regen_bench.bip import fit_weights

    return fit_weights(d, basis)


@pytest.fixture(scope="module")
def prep():
    from regen_bench.data import load_dataset, prepare_dataset

    return prepare_dataset(load_dataset("synthetic", seed=0, n_recordings=30), setting="noseg", seed=0)


def _cv_parts(prep, obs, ctl, calls=None):
    """``(fit, perception, config)`` of a CV on ``obs``/``ctl`` (per recording): ``fit`` builds a
    library on the given recordings' demos (appending each call's noise scale to ``calls``),
    the perception an untrained seeded raw-joint classifier."""
    import torch

    from regen_bench.nets import Classifier
    from regen_bench.pipeline import BipConfig, RawPerception, build_library, collect_demos

    def fit(idx, cfg):
        if calls is not None:
            calls.append(cfg.noise_scale)
        demos, offsets = collect_demos(prep.segments, obs, ctl, idx, len(prep.class_names))
        return build_library(demos, offsets, prep.class_names, prep.class_cyclic, obs[0].shape[1], cfg)

    torch.manual_seed(0)
    perception = RawPerception(Classifier(obs[0].shape[1], len(prep.class_names), hidden=8).eval())
    return fit, perception, BipConfig(candidates=tuple(GRID), criterion="bic", selection="cv")


def test_cv_reads_training_recordings_only_and_picks_a_grid_point(prep):
    from regen_bench.pipeline import GateConfig
    from regen_bench.pipeline.library_cv import CV_BASIS_SIZES, CV_NOISE_SCALES, capped_candidates, select_by_cv

    obs = [x.copy() for x in prep.observed]
    ctl = [x.copy() for x in prep.controlled]
    for i in prep.test_idx:  # any use of a test recording would make the CV scores NaN or fail
        obs[i][:] = np.nan
        ctl[i][:] = np.nan
    fit, perception, cfg = _cv_parts(prep, obs, ctl)
    chosen, rows = select_by_cv(fit, cfg, prep.folds, GateConfig(), perception, obs, ctl, prep.targets)
    assert len(rows) == len(CV_BASIS_SIZES) * len(CV_NOISE_SCALES) * len(prep.folds)
    assert all(np.isfinite(r["mse"]) for r in rows)
    assert chosen.noise_scale in CV_NOISE_SCALES
    assert chosen.candidates in {capped_candidates(GRID, b) for b in CV_BASIS_SIZES}
    mean = {}
    for r in rows:
        mean.setdefault((r["basis_cap"], r["noise_scale"]), []).append(r["mse"])
    best = min(mean, key=lambda k: np.mean(mean[k]))
    assert (capped_candidates(GRID, best[0]), best[1]) == (chosen.candidates, chosen.noise_scale)
    with pytest.raises(ValueError, match="folds"):
        select_by_cv(fit, cfg, (), GateConfig(), perception, obs, ctl, prep.targets)


def test_cv_fits_once_per_cap_and_fold_and_scores_as_a_fit_per_grid_point(prep):
    """The noise scale does not enter the fit: select_by_cv fits 5 caps x folds libraries (not 20 x
    folds), and its scores equal those of a library fitted at each grid point's own scale."""
    import dataclasses

    from regen_bench.pipeline import GateConfig
    from regen_bench.pipeline.library_cv import CV_BASIS_SIZES, capped_candidates, cv_mse, select_by_cv

    obs, ctl = list(prep.observed), list(prep.controlled)
    calls = []
    fit, perception, cfg = _cv_parts(prep, obs, ctl, calls)
    _, rows = select_by_cv(fit, cfg, prep.folds, GateConfig(), perception, obs, ctl, prep.targets)
    assert len(calls) == len(CV_BASIS_SIZES) * len(prep.folds)
    for row in rows[:: len(prep.folds) * 3]:  # every third grid point, fold 0: refit at its own scale
        trial = dataclasses.replace(cfg, candidates=capped_candidates(GRID, row["basis_cap"]),
                                    noise_scale=row["noise_scale"])
        fit_idx, val_idx = prep.folds[row["fold"]]
        lib = fit([int(i) for i in fit_idx], trial)
        val = [int(i) for i in val_idx]
        assert cv_mse(lib, GateConfig(), perception, [obs[i] for i in val], [ctl[i] for i in val],
                      [prep.targets[i] for i in val]) == row["mse"]
