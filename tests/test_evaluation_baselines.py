"""Baselines: causal features, majority prior, hold-still, the class-mean timing oracle."""

import numpy as np
import pytest

from regen_bench.data import load_dataset, prepare_dataset
from regen_bench.data.types import Segment
from regen_bench.evaluation.baselines import (causal_features, class_mean_trajectories, compute_baselines,
                                              hold_predictions, majority_probs, oracle_mean_predictions)


def test_features_are_causal():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(12, 3))
    y = x.copy()
    y[7:] = rng.normal(size=(5, 3))  # a different future
    np.testing.assert_array_equal(causal_features(x, 5.0)[:7], causal_features(y, 5.0)[:7])
    f = causal_features(x, 5.0)
    assert f.shape == (12, 13)
    np.testing.assert_allclose(f[3, 6:9], x[:4].mean(0))          # running mean
    np.testing.assert_allclose(f[3, 9:12], x[3] - x[0])            # displacement
    assert f[5, 12] == pytest.approx(1.0)                           # 5 steps at 5 Hz


def test_majority_and_hold_by_hand():
    np.testing.assert_allclose(majority_probs([np.array([0, 1, 1]), np.array([1])], 3), [0.25, 0.75, 0.0])
    c = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    np.testing.assert_array_equal(hold_predictions(c), [[1.0, 2.0]] * 3)


def test_class_mean_oracle_by_hand():
    # class 0: two ramps of different lengths; their mean at the elapsed fraction is the average ramp
    controlled = [np.linspace(0, 1, 5)[:, None], np.linspace(0, 3, 9)[:, None], np.zeros((4, 1))]
    segments = [(Segment(0, 5, 0),), (Segment(0, 9, 0),), (Segment(0, 4, 1),)]
    means = class_mean_trajectories(segments, controlled, [0, 1, 2], 2, grid=11)
    np.testing.assert_allclose(means[0, :, 0], np.linspace(0, 2, 11))
    np.testing.assert_allclose(means[1, :, 0], 0.0)
    pred = oracle_mean_predictions((Segment(0, 3, 0), Segment(3, 6, 1)), means, 6)
    np.testing.assert_allclose(pred[:, 0], [0, 1, 2, 0, 0, 0])


@pytest.mark.parametrize("setting", ["seg", "noseg"])
def test_baselines_on_synthetic(setting):
    prep = prepare_dataset(load_dataset("synthetic", seed=0, n_recordings=48), setting=setting, seed=0,
                           n_folds=2)
    b = compute_baselines(prep)
    test = np.concatenate([prep.targets[i] for i in prep.test_idx])
    train = np.concatenate([prep.targets[i] for i in prep.train_idx])
    assert b["majority"]["accuracy"] == pytest.approx(np.mean(test == np.bincount(train).argmax()))
    assert b["linear"]["accuracy"] > b["majority"]["accuracy"]
    hold = np.mean(np.concatenate([((prep.controlled[i] - prep.controlled[i][0]) ** 2).ravel()
                                   for i in prep.test_idx]))
    assert b["regression"]["hold_mse"] == pytest.approx(hold)
    assert 0 < b["regression"]["mean_rmse_cm"] and 0 < b["regression"]["hold_rmse_cm"]
    np.testing.assert_equal(compute_baselines(prep), b)  # deterministic (NaN == NaN here)


def test_the_linear_baseline_is_its_exact_optimum_whatever_the_rounding():
    """The fitted logistic regression is the optimum of its objective (sklearn's: C * mean-free sum
    of the log losses + ||W||^2 / 2): the gradient there is ~0, so another CPU's float rounding
    cannot move it (lbfgs at its default tol=1e-4 stopped where its path led: the smoke CEL moved
    by 5e-6 between two x86-64 CPUs)."""
    from regen_bench.evaluation.baselines import causal_features, fit_linear_classifier

    from _data_helpers import synthetic

    prep = prepare_dataset(synthetic(n=24), setting="seg", n_folds=0)
    obs = [prep.observed[i] for i in prep.train_idx]
    tgt = [prep.targets[i] for i in prep.train_idx]
    model = fit_linear_classifier(obs, tgt, prep.fps)
    scaler, lr = model[0], model[-1]
    x = scaler.transform(np.vstack([causal_features(o, prep.fps) for o in obs]))
    y = np.concatenate(tgt)
    p = lr.predict_proba(x)
    onehot = (y[:, None] == lr.classes_[None, :]).astype(float)
    grad_w = lr.C * (p - onehot).T @ x + lr.coef_
    grad_b = lr.C * (p - onehot).sum(axis=0)
    scale = lr.C * np.abs(x).sum()
    assert np.abs(grad_w).max() / scale < 1e-9 and np.abs(grad_b).max() / (lr.C * len(y)) < 1e-9, \
        (np.abs(grad_w).max() / scale, np.abs(grad_b).max())
