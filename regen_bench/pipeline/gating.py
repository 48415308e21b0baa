"""The gating unit (thesis Section 3.2.3, Algorithm 1).

At each step the gate looks at the class probabilities ``(K,)``:

1. if the top class reaches ``y_threshold``, infer from its primitive;
2. else, if an inference happened at ``t-1`` and that primitive is cyclic or
   its phase is still below ``delta_threshold``, keep inferring from it;
3. else do nothing this step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["GateConfig", "GateDecision", "decide_gate", "GATE_TOP", "GATE_KEEP", "GATE_NONE"]

GATE_TOP = "top"      # branch 1: a confident classification
GATE_KEEP = "keep"    # branch 2: continue the previous primitive
GATE_NONE = "none"    # branch 3: no inference this step


@dataclass(frozen=True)
class GateConfig:
    """Thresholds of Algorithm 1 (thesis 4.2: 0.6 and 0.95)."""

    y_threshold: float = 0.6
    delta_threshold: float = 0.95

    def __post_init__(self):
        if not 0.0 <= self.y_threshold <= 1.0:
            raise ValueError(f"gating.y_threshold must be in [0, 1], got {self.y_threshold}")
        if not 0.0 <= self.delta_threshold <= 1.0:
            raise ValueError(f"gating.delta_threshold must be in [0, 1], got {self.delta_threshold}")


@dataclass(frozen=True)
class GateDecision:
    """Which primitive to condition this step (``None``: none) and why."""

    primitive: int | None
    branch: str


def decide_gate(probs: np.ndarray, previous: int | None, previous_phase: float | None,
                cyclic: tuple[bool, ...] | np.ndarray, config: GateConfig) -> GateDecision:
    """Apply Algorithm 1 to one step.

    probs: ``(K,)`` class probabilities at step t.
    previous: the primitive inferred from at ``t-1`` (``None`` if no inference then).
    previous_phase: its estimated phase after step ``t-1``.
    cyclic: ``(K,)`` cyclic flag per primitive.
    """
    m = int(np.argmax(probs))
    if probs[m] >= config.y_threshold:
        return GateDecision(m, GATE_TOP)
    if previous is not None and (bool(cyclic[previous]) or
                                 (previous_phase is not None and previous_phase < config.delta_threshold)):
        return GateDecision(previous, GATE_KEEP)
    return GateDecision(None, GATE_NONE)
