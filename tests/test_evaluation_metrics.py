"""evaluation/metrics.py on small hand-computed cases (sklearn as a test-only reference)."""

import math

import numpy as np
import pytest
from sklearn import metrics as skm

from regen_bench.evaluation.evaluate import evaluate_networks
from regen_bench.evaluation.metrics import (accuracy, balanced_accuracy, confusion_matrix, cross_entropy,
                                            macro_f1, normalise_rows, per_class_scores, rmse_in_units)

# 6 steps, 3 classes: true 0 0 1 1 1 2, predicted 0 1 1 1 0 1
Y = np.array([0, 0, 1, 1, 1, 2])
P = np.array([0, 1, 1, 1, 0, 1])


def test_cross_entropy_by_hand_and_with_a_padding_mask():
    probs = np.array([[0.5, 0.5], [0.25, 0.75], [0.9, 0.1]])
    assert cross_entropy(probs, np.array([0, 1, 0])) == pytest.approx(-(math.log(.5) + math.log(.75)
                                                                        + math.log(.9)) / 3)
    # two sequences padded to 3 steps; the padded step (target -1, NaN probabilities) is ignored
    batch = np.array([[[0.5, 0.5], [0.25, 0.75], [0.9, 0.1]],
                      [[0.2, 0.8], [np.nan, np.nan], [np.nan, np.nan]]])
    targets = np.array([[0, 1, 0], [1, -1, -1]])
    mask = np.array([[1, 1, 1], [1, 0, 0]], dtype=bool)
    expected = -(math.log(.5) + math.log(.75) + math.log(.9) + math.log(.8)) / 4
    assert cross_entropy(batch, targets, mask=mask) == pytest.approx(expected)
    assert cross_entropy(batch, targets, mask=mask) == pytest.approx(
        skm.log_loss(targets[mask], batch[mask], labels=[0, 1]))
    assert math.isnan(cross_entropy(batch, targets, mask=np.zeros_like(mask)))


def test_accuracy_and_balanced_accuracy_by_hand():
    assert accuracy(P, Y) == pytest.approx(3 / 6)
    cm = confusion_matrix(P, Y, 3)
    # recalls: class 0: 1/2, class 1: 2/3, class 2: 0/1
    assert balanced_accuracy(cm) == pytest.approx((1 / 2 + 2 / 3 + 0) / 3)
    assert balanced_accuracy(cm) == pytest.approx(skm.balanced_accuracy_score(Y, P))


def test_macro_f1_is_over_the_union_of_target_and_predicted_classes():
    cm = confusion_matrix(P, Y, 3)
    # F1: class 0: p=1/2 r=1/2 -> 1/2; class 1: p=2/4 r=2/3 -> 4/7; class 2: 0
    assert macro_f1(cm) == pytest.approx((1 / 2 + 4 / 7 + 0) / 3)
    assert macro_f1(cm) == pytest.approx(skm.f1_score(Y, P, average="macro"))
    # a class predicted but never true counts (its F1 is 0); one in neither does not
    y, p = np.array([0, 0, 1]), np.array([0, 2, 1])
    cm4 = confusion_matrix(p, y, 4)
    assert macro_f1(cm4) == pytest.approx(skm.f1_score(y, p, average="macro"))
    assert macro_f1(cm4) == pytest.approx((2 / 3 + 1 + 0) / 3)


def test_confusion_counts_and_row_normalisation():
    cm = confusion_matrix(P, Y, 4)  # class 3 has no support
    np.testing.assert_array_equal(cm[:3, :3], skm.confusion_matrix(Y, P))
    rows = normalise_rows(cm)
    np.testing.assert_allclose(rows[:3, :3], skm.confusion_matrix(Y, P, normalize="true"))
    np.testing.assert_array_equal(rows[3], np.zeros(4))
    scores = per_class_scores(cm)
    np.testing.assert_array_equal(scores["support"], [2, 3, 1, 0])
    np.testing.assert_allclose(scores["precision"][:3], skm.precision_score(Y, P, average=None, zero_division=0))


def test_evaluate_networks_uses_these_definitions():
    probs = np.eye(3)[P] * 0.8 + 0.2 / 3
    metrics, cm, _ = evaluate_networks([probs[:4], probs[4:]], [Y[:4], Y[4:]], ["a", "b", "c"], 0.5)
    assert metrics["accuracy"] == pytest.approx(0.5)
    assert metrics["f1_macro"] == pytest.approx(skm.f1_score(Y, P, average="macro"))
    assert metrics["cel"] == pytest.approx(skm.log_loss(Y, probs))
    assert metrics["mse"] == 0.5 and cm.shape == (3, 3)


def test_rmse_is_in_cm_for_positions_and_in_degrees_for_joint_angles():
    sq = np.array([0.01, 0.03])  # RMSE 0.1414 (m or rad)
    metres = rmse_in_units(sq, "m", "bip")
    assert metres == {"bip_rmse_cm": pytest.approx(100 * math.sqrt(0.02))}
    radians = rmse_in_units(sq, "rad", "hold")
    assert set(radians) == {"hold_rmse_cm", "hold_rmse_deg"} and math.isnan(radians["hold_rmse_cm"])
    assert radians["hold_rmse_deg"] == pytest.approx(math.degrees(math.sqrt(0.02)))
    assert math.isnan(rmse_in_units(np.zeros(0), "m", "bip")["bip_rmse_cm"])
    with pytest.raises(ValueError, match="controlled unit 'mm'"):
        rmse_in_units(sq, "mm", "bip")
