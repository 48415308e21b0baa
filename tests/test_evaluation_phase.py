"""Phase diagnostics: the true phase, phase MAE against a hand-computed case, the lock rule."""

import numpy as np

from regen_bench.data.types import MISSING_FIRST, Segment
from regen_bench.evaluation.phase import (LOCK_PHASE, locked_segments, phase_mae, recording_locked,
                                          true_phases)


def test_true_phase_no_seg_and_seg():
    np.testing.assert_allclose(true_phases([Segment(0, 5, 0)], 5), [0, 0.25, 0.5, 0.75, 1.0])
    # Seg: fraction of the true segment elapsed; a half cycle missing its first half maps onto (0.5, 1)
    segs = [Segment(0, 3, 0), Segment(3, 6, 1, complete=False, missing=MISSING_FIRST)]
    np.testing.assert_allclose(true_phases(segs, 7), [0, 0.5, 1, 0.5, 0.75, 1, np.nan])


def test_phase_mae_against_a_hand_computed_case():
    truth = true_phases([Segment(0, 5, 0)], 5)            # 0, .25, .5, .75, 1
    est = np.array([np.nan, 0.1, 0.5, 0.6, 0.7])           # no inference at step 0
    # |0.1-.25| + 0 + |0.6-.75| + |0.7-1| = 0.15 + 0 + 0.15 + 0.3 = 0.6 over 4 estimated steps
    assert np.isclose(phase_mae(est, truth), 0.15)
    # cyclic steps use the circular distance: 0.95 vs 0.05 is 0.1 apart, not 0.9
    assert np.isclose(phase_mae(np.array([0.95, 0.5]), np.array([0.05, 0.5]), np.array([True, True])), 0.05)
    assert np.isclose(phase_mae(np.array([0.95, 0.5]), np.array([0.05, 0.5])), 0.45)
    assert np.isnan(phase_mae(np.full(3, np.nan), np.zeros(3)))


def test_lock_rule_on_a_constructed_locked_run():
    seg = [Segment(0, 10, 0)]
    locked = np.linspace(0.0, 0.3, 10)                    # the filter stalls: final 0.3 < 0.5, truth reaches 1
    assert locked[-1] < LOCK_PHASE and recording_locked(locked, seg)
    advancing = np.linspace(0.0, 0.9, 10)
    assert not recording_locked(advancing, seg)
    wrapped = np.r_[np.linspace(0.2, 0.98, 8), 0.05, 0.1]  # a cyclic filter that ran past 1: not locked
    assert not recording_locked(wrapped, seg)
    # Seg: one locked segment locks the recording; a half cycle ending at 0.5 is never judged
    half = Segment(10, 16, 1, complete=False, missing="last")
    est = np.r_[advancing, np.full(6, 0.1)]
    assert locked_segments(est, seg + [half]) == [False] and not recording_locked(est, seg + [half])
    est = np.r_[advancing, np.linspace(0, 0.2, 6)]
    assert locked_segments(est, seg + [Segment(10, 16, 1)]) == [False, True]
    # no estimate at the segment's last step: not judged
    assert locked_segments(np.r_[locked[:-1], np.nan], seg) == []
