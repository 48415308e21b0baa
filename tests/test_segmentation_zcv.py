import numpy as np
import pytest

from regen_bench.data import prepare_dataset
from regen_bench.segmentation import (DEFAULT_ZCV_THRESHOLD, find_zcv_boundaries, match_boundaries,
                                      split_at_boundaries, zcv_signals)

from _data_helpers import synthetic


def _steps():
    # move, rest, move, rest (long), move
    v = np.concatenate([np.full(5, 1.0), np.zeros(3), np.full(4, -1.0), np.zeros(10), np.full(3, 1.0)])
    return np.concatenate([[0.0], np.cumsum(v)])


def test_zcv_signals_figure_3_2():
    x = _steps()
    sig = zcv_signals(x, 0.5)
    assert sig.position.shape == (26,) and sig.velocity.shape == (25,)
    np.testing.assert_allclose(sig.velocity, np.diff(x))
    assert sig.entries.tolist() == [5, 12] and sig.exits.tolist() == [8, 22]
    assert sig.boundaries.tolist() == sig.exits.tolist() == [8, 22]  # where |v| leaves the band
    with pytest.raises(ValueError, match="threshold"):
        zcv_signals(x, 0.0)
    with pytest.raises(ValueError, match="n_steps"):
        zcv_signals(np.zeros((3, 2)), 0.1)


def test_no_over_segmentation_in_stillness_and_at_the_ends():
    x = np.concatenate([np.zeros(10), _steps(), np.full(10, _steps()[-1])])
    b = find_zcv_boundaries(x[:, None], 0.5)
    assert b.tolist() == [18, 32]  # where |v| leaves the band; leading/trailing stillness gives no boundary
    assert find_zcv_boundaries(x, 0.5, position="middle").tolist() == [17, 27]
    assert find_zcv_boundaries(x, 0.5, position="entry").tolist() == [15, 22]
    assert find_zcv_boundaries(x, 0.5, position="exit").tolist() == [18, 32]
    # all DOFs must be still: a second DOF moving during the first pause removes that boundary
    y = np.stack([x, np.where(np.arange(x.size) < 19, np.arange(x.size) * 1.0, 19.0)], axis=1)
    assert find_zcv_boundaries(y, 0.5).tolist() == [32]
    assert split_at_boundaries(10, [3, 7]) == [(0, 3), (3, 7), (7, 10)]


def test_match_boundaries():
    m = match_boundaries([4, 10, 30], [5, 20, 29], tolerance=1)
    assert m["n_matched"] == 2 and m["recall"] == pytest.approx(2 / 3) and m["precision"] == pytest.approx(2 / 3)
    assert m["mean_abs_error"] == 1.0


def _boundary_agreement(prep_truth, prep_zcv, tolerance):
    totals = np.zeros(3)
    for truth, det in zip(prep_truth.segments, prep_zcv.segments):
        m = match_boundaries([s.start for s in det[1:]], [s.start for s in truth[1:]], tolerance=tolerance)
        totals += [m["n_true"], m["n_detected"], m["n_matched"]]
    return totals[2] / totals[0], totals[2] / totals[1]


def _signed_errors(prep_truth, prep_zcv, tolerance):
    """detected - true frame of each true boundary's nearest detected boundary within ``tolerance``."""
    out = []
    for truth, det in zip(prep_truth.segments, prep_zcv.segments):
        found = np.array([s.start for s in det[1:]])
        for b in (s.start for s in truth[1:]):
            if found.size and np.abs(found - b).min() <= tolerance:
                out.append(int(found[np.argmin(np.abs(found - b))] - b))
    return np.array(out)


def test_zcv_finds_the_true_boundaries_of_the_synthetic_set():
    """The default ZCV method on the 5 Hz synthetic set vs the ground truth, tolerance 3 frames (0.6 s).

    The ground truth is the middle of each pause (or a cycle's turning point); ZCV places a
    boundary where the velocity leaves the band, i.e. where the pause ends (thesis 3.2.1), so
    its errors are one-sided, mostly +1 to +3 frames (asserted below, with recall at 2 frames). Measured (seed 0, 192 recordings): recall 0.991,
    precision 0.995 (tolerance 2: 0.974 / 0.978); on the continuous-cycle generator revision
    0.981 / 0.999 (tolerance 2: 0.960 / 0.978); with wrist tremor, shorter handshakes and the
rocket's dip (issue 24) 0.977 / 1.000 (tolerance 2: 0.970 / 0.993).
    """
    ds = synthetic()
    truth = prepare_dataset(ds, setting="seg", n_folds=0)  # ground-truth segments at 5 Hz
    zcv = prepare_dataset(ds, setting="seg", n_folds=0, segment_source="zcv")
    recall, precision = _boundary_agreement(truth, zcv, tolerance=3)
    assert recall >= 0.97 and precision >= 0.97, (recall, precision)
    recall2, precision2 = _boundary_agreement(truth, zcv, tolerance=2)
    assert recall2 >= 0.95 and precision2 >= 0.95, (recall2, precision2)
    # signed error (detected - true) of each true boundary's nearest detection within 3 frames:
    # measured 0: 141, +1: 715, +2: 205, +3: 22, -3: 2 (two cycles' turning points)
    errors = _signed_errors(truth, zcv, tolerance=3)
    assert np.mean((errors >= 0) & (errors <= 3)) >= 0.99, np.unique(errors, return_counts=True)
    assert np.mean(errors >= 1) >= 0.8 and 0.8 <= errors.mean() <= 1.5, np.unique(errors, return_counts=True)
    assert zcv.segmentation["method"] == "motion" and zcv.segmentation["valid_share"] >= 0.97, zcv.segmentation


def test_zcv_plus_structure_rule_recovers_the_frame_labels():
    ds = synthetic()
    gt = prepare_dataset(ds, setting="seg", n_folds=0)
    zcv = prepare_dataset(ds, setting="seg", n_folds=0, segment_source="zcv")
    assert zcv.segment_source == "zcv"
    agree = np.mean(np.concatenate([a == b for a, b in zip(gt.targets, zcv.targets)]))
    # measured 0.904 (0.946 on the continuous-cycle generator revision): the ground truth cuts in the
    # middle of each pause, ZCV where the movement resumes (thesis 3.2.1), so the frames of the
    # pause's second half disagree by construction
    assert agree >= 0.88
