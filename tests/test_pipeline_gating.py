"""Algorithm 1 (thesis 3.2.3): every branch of the gating unit."""

import numpy as np
import pytest

from regen_bench.pipeline import GATE_KEEP, GATE_NONE, GATE_TOP, GateConfig, decide_gate

CFG = GateConfig(y_threshold=0.6, delta_threshold=0.95)
CYCLIC = (False, True, False)


def test_confident_top_class_is_chosen():
    d = decide_gate(np.array([0.1, 0.7, 0.2]), previous=None, previous_phase=None, cyclic=CYCLIC, config=CFG)
    assert (d.primitive, d.branch) == (1, GATE_TOP)


def test_threshold_is_inclusive():
    d = decide_gate(np.array([0.6, 0.3, 0.1]), None, None, CYCLIC, CFG)
    assert (d.primitive, d.branch) == (0, GATE_TOP)


def test_confident_class_overrides_previous_primitive():
    d = decide_gate(np.array([0.05, 0.05, 0.9]), previous=0, previous_phase=0.3, cyclic=CYCLIC, config=CFG)
    assert (d.primitive, d.branch) == (2, GATE_TOP)


def test_unsure_keeps_non_cyclic_previous_before_phase_threshold():
    d = decide_gate(np.array([0.4, 0.3, 0.3]), previous=2, previous_phase=0.5, cyclic=CYCLIC, config=CFG)
    assert (d.primitive, d.branch) == (2, GATE_KEEP)


def test_unsure_stops_non_cyclic_previous_past_phase_threshold():
    d = decide_gate(np.array([0.4, 0.3, 0.3]), previous=2, previous_phase=0.96, cyclic=CYCLIC, config=CFG)
    assert (d.primitive, d.branch) == (None, GATE_NONE)


def test_unsure_keeps_cyclic_previous_whatever_its_phase():
    d = decide_gate(np.array([0.4, 0.3, 0.3]), previous=1, previous_phase=0.99, cyclic=CYCLIC, config=CFG)
    assert (d.primitive, d.branch) == (1, GATE_KEEP)


def test_unsure_without_previous_inference_does_nothing():
    d = decide_gate(np.array([0.4, 0.3, 0.3]), previous=None, previous_phase=None, cyclic=CYCLIC, config=CFG)
    assert (d.primitive, d.branch) == (None, GATE_NONE)


@pytest.mark.parametrize("kw", [{"y_threshold": 1.5}, {"delta_threshold": -0.1}])
def test_bad_thresholds_are_rejected(kw):
    with pytest.raises(ValueError, match="gating"):
        GateConfig(**kw)
