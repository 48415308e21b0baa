"""Half-cycle (partial) demos: their weights outside the covered phase come from the complete demos."""

import numpy as np
import pytest

from regen_bench.bip import fit_primitive, fit_weights, make_basis
from regen_bench.bip.demos import (MIN_COMPLETE, demo_phases, fit_partial_weights, is_complete,
                                   posterior_weights, ridge_weights)

#: a fitted demo's max |weight| may exceed the complete demos' largest by at most this factor
WEIGHT_FACTOR = 2.0
#: RMSE on the missing halves against the truth (signal amplitude ~1; measured 0.012-0.023, least
#: squares 4e3-6e3, the prior mean alone against each demo's own cycle 0.085-0.15)
MISSING_HALF_TOL = 0.05


def _cycle(x, a, b, c):
    """A true cycle ``(n,)`` phases -> ``(n, 3)``: one harmonic per DOF plus an offset."""
    return np.stack([a * np.sin(2 * np.pi * x), b * np.cos(2 * np.pi * x), c + 0.5 * np.sin(4 * np.pi * x)], axis=1)


def _cyclic_set(seed=0, n_complete=10, n_half=6):
    """Seeded complete cycles (20-26 steps) and half cycles (10-13 steps, either half) of one
    primitive with known per-demo amplitudes; returns (demos, offsets, truths (a, b, c))."""
    rng = np.random.default_rng(seed)
    demos, offsets, truths = [], [], []
    for i in range(n_complete + n_half):
        a, b, c = 1 + 0.15 * rng.standard_normal(3)
        if i < n_complete:
            span, n = (0.0, 1.0), int(rng.integers(20, 27))
        else:
            span, n = ((0.0, 0.5), (0.5, 1.0))[i % 2], int(rng.integers(10, 14))
        x = demo_phases(n, *span)
        demos.append(_cycle(x, a, b, c) + 0.02 * rng.standard_normal((n, 3)))
        offsets.append(span)
        truths.append((a, b, c))
    return demos, offsets, truths


BASIS = make_basis("gaussian", 8, 0.015)


def test_half_cycle_weights_stay_within_the_complete_demos_range():
    demos, offsets, _ = _cyclic_set()
    prim = fit_primitive(demos, BASIS, phase_offsets=offsets, cyclic=True)
    complete = is_complete(offsets)
    bound = WEIGHT_FACTOR * np.abs(prim.weights[complete]).max()
    assert np.abs(prim.weights[~complete]).max() <= bound, np.abs(prim.weights).max(axis=1)
    # the defect this replaces: least squares on a half cycle leaves the far weights free
    ols = np.stack([fit_weights(d, BASIS, demo_phases(len(d), *o)) for d, o in zip(demos, offsets)])
    assert np.abs(ols[~complete]).max() > 50 * bound


def test_prior_from_complete_and_half_demos_predicts_the_missing_half():
    demos, offsets, truths = _cyclic_set(seed=1)
    prim = fit_primitive(demos, BASIS, phase_offsets=offsets, cyclic=True)
    mean_truth = np.mean(truths, axis=0)
    for half, span in (("first", (0.0, 0.5)), ("second", (0.5, 1.0))):
        x = np.linspace(*span, 25)
        err = BASIS.project(x, prim.mean) - _cycle(x, *mean_truth)
        assert np.sqrt(np.mean(err ** 2)) < MISSING_HALF_TOL, half
    # each half demo's own weights predict ITS missing half (its amplitudes, not only the mean)
    for i in np.flatnonzero(~is_complete(offsets)):
        a, b = offsets[i]
        x = np.linspace(0.5, 1.0, 25) if a == 0.0 else np.linspace(0.0, 0.5, 25)
        err = BASIS.project(x, prim.weights[i]) - _cycle(x, *truths[i])
        assert np.sqrt(np.mean(err ** 2)) < MISSING_HALF_TOL, (i, offsets[i])


def test_posterior_fill_in_equals_a_hand_computed_case_and_falls_back_to_ridge():
    basis = make_basis("gaussian", 2, 0.1)
    x = np.array([0.0, 0.25])
    demo = np.array([[1.0], [0.5]])
    mean, cov, noise = np.array([0.2, -0.1]), np.array([[1.0, 0.3], [0.3, 0.5]]), np.array([0.1])
    h = basis.values(x)
    expect = mean + cov @ h.T @ np.linalg.solve(h @ cov @ h.T + 0.1 * np.eye(2), demo[:, 0] - h @ mean)
    np.testing.assert_allclose(posterior_weights(demo, basis, x, mean, cov, noise), expect)
    # fewer complete demos than MIN_COMPLETE: ridge towards their mean (or 0)
    one = np.array([[0.3, 0.4]])
    assert MIN_COMPLETE >= 2
    np.testing.assert_allclose(fit_partial_weights(demo, basis, x, one, noise), ridge_weights(demo, basis, x, one[0]))
    np.testing.assert_allclose(fit_partial_weights(demo, basis, x, np.zeros((0, 2)), noise),
                               ridge_weights(demo, basis, x, np.zeros(2)))
    lam = 1e-3
    expect = np.linalg.solve(h.T @ h + lam * np.eye(2), h.T @ demo[:, 0] + lam * one[0])
    np.testing.assert_allclose(ridge_weights(demo, basis, x, one[0], lam), expect)


def test_complete_demos_keep_their_least_squares_weights():
    demos, offsets, _ = _cyclic_set(seed=2)
    prim = fit_primitive(demos, BASIS, phase_offsets=offsets)
    for i in np.flatnonzero(is_complete(offsets)):
        np.testing.assert_allclose(prim.weights[i], fit_weights(demos[i], BASIS))


def test_fittable_candidates_count_steps_per_covered_phase():
    from regen_bench.pipeline.library import fittable_candidates

    grid = [("gaussian", 3, 0.08), ("gaussian", 4, 0.05), ("gaussian", 8, 0.015)]
    halves = [np.zeros((n, 2)) for n in (8, 8, 9)]  # half cycles: 16-18 steps per unit of phase
    assert fittable_candidates(grid, halves) == grid[:2]  # counted per demo: at most 4 functions
    assert fittable_candidates(grid, halves, [(0.0, 0.5), (0.5, 1.0), (0.0, 0.5)]) == grid


def test_nuisi_cl_seg_with_optimal_classification_beats_holding_still():
    """The issue's case: NuiSI CL Seg, seed-0 split, thesis BIP settings (conf/bip/default.yaml).
    Measured 1.008 against 1.964 for holding still (490 before the fill-in)."""
    import torch
    import yaml

    from _data_helpers import shared_file
    from regen_bench.data import load_dataset, prepare_dataset
    from regen_bench.evaluation import evaluate_pipeline
    from regen_bench.nets import Classifier
    from regen_bench.pipeline import BipConfig, GateConfig, RawPerception, ReGenPipeline, build_library, collect_demos

    ds = load_dataset("nuisi", path=str(shared_file("data", "nuisi", "traj_data.npz")), allow_pickle=True)
    prep = prepare_dataset(ds, setting="seg", seed=0)
    from pathlib import Path

    b = yaml.safe_load((Path(__file__).resolve().parents[1] / "conf" / "bip" / "default.yaml").read_text())
    cfg = BipConfig(candidates=tuple(tuple(c) for c in b["candidates"]), criterion=b["criterion"])
    demos, offsets = collect_demos(prep.segments, list(prep.observed), list(prep.controlled), prep.train_idx,
                                   len(prep.class_names))
    lib = build_library(demos, offsets, prep.class_names, prep.class_cyclic, prep.observed[0].shape[1], cfg)
    for prim in lib.primitives:  # no free weights: every demo within the complete demos' range
        complete = is_complete(prim.phase_offsets)
        assert np.abs(prim.weights).max() <= WEIGHT_FACTOR * np.abs(prim.weights[complete]).max()
    torch.manual_seed(0)  # optimal classification: the classifier is never read
    clf = Classifier(prep.observed[0].shape[1], len(prep.class_names), hidden=8, dropout=0.0).eval()
    pipe = ReGenPipeline(RawPerception(clf), lib, GateConfig(), prep.norm_observed, prep.norm_controlled)
    test = list(prep.test_idx)
    res, _ = evaluate_pipeline(pipe, [prep.observed[i] for i in test], [prep.controlled[i] for i in test],
                               [prep.raw_controlled[i] for i in test], [prep.raw_observed[i] for i in test],
                               [prep.targets[i] for i in test], fps=prep.fps, stream=False, modes=("optimal",))
    hold = float(np.mean(np.concatenate([((prep.controlled[i][0] - prep.controlled[i]) ** 2).ravel()
                                         for i in test])))
    assert res["optimal"]["bip_mse"] < 0.6 * hold, (res["optimal"]["bip_mse"], hold)
