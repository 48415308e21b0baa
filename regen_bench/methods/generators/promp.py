"""``generator=promp``: interaction ProMPs with maximum-likelihood time-scaling, gated per class.

One :class:`~regen_bench.methods.generators.promp_core.ProMPPrimitive` per
class of the setting (NoSeg: interactions; Seg/SegW: segments), fitted on the
training split's demonstrations of both agents on the normalised joints (the
same demos the BIP library sees on raw joints). At run time the recogniser's
probabilities go through the gating unit (Algorithm 1, ``gating.*``); a new
(or resumed) primitive starts its speed filter afresh, as the BIP
conditioner does. No EKF: the phase comes from the speed grid.

Basis: the Gaussian candidate of ``generator.candidates`` with the most
functions that the class's demos can fit (at most median length /
``SAMPLES_PER_BASIS`` functions, the BIP library's rule), capped at
``generator.max_basis`` (the state is ``A (D B)^2`` numbers per class).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from regen_bench.bip.basis import make_basis
from regen_bench.methods.generators.promp_core import SpeedFilter, fit_primitive
from regen_bench.methods.protocols import GeneratorStep, run_steps
from regen_bench.pipeline.gating import GateConfig, decide_gate
from regen_bench.pipeline.library import collect_demos, fittable_candidates

__all__ = ["ProMPConfig", "ProMPGenerator"]


@dataclass(frozen=True)
class ProMPConfig:
    """``conf/generator/promp.yaml``: the speed grid, basis candidates and regularisation."""

    n_speeds: int = 15
    speed_margin: float = 0.25
    candidates: tuple = (("gaussian", 3, 0.08), ("gaussian", 4, 0.05), ("gaussian", 6, 0.025),
                         ("gaussian", 8, 0.015), ("gaussian", 12, 0.007))
    max_basis: int = 12
    prior_reg: float = 1e-4
    noise_floor: float = 1e-3

    @classmethod
    def from_dict(cls, cfg: dict) -> "ProMPConfig":
        keys = {k: cfg[k] for k in ("n_speeds", "speed_margin", "max_basis", "prior_reg", "noise_floor")
                if k in cfg}
        if "candidates" in cfg:
            keys["candidates"] = tuple(tuple(c) for c in cfg["candidates"])
        return cls(**keys)


def _choose_basis(config: ProMPConfig, demos: Sequence[np.ndarray]):
    cands = [c for c in fittable_candidates(config.candidates, demos)
             if make_basis(c[0], c[1], c[2]).n_basis <= config.max_basis]
    kind, degree, scale = max(cands or [min(config.candidates, key=lambda c: c[1])], key=lambda c: c[1])
    return make_basis(kind, degree, scale)


class ProMPGenerator:
    """Gated interaction ProMPs (see module doc); the Generator protocol of :mod:`regen_bench.methods`."""

    name = "promp"
    has_phase = True

    def __init__(self, config: ProMPConfig = ProMPConfig(), gate: GateConfig = GateConfig()):
        self.config, self.gate = config, gate
        self.filters: list[SpeedFilter | None] = []
        self.cyclic: tuple = ()

    def fit(self, prep, train: Sequence[int]) -> None:
        """One primitive per class from the training demos (a class with < 2 demos has none)."""
        demos, spans = collect_demos(prep.segments, prep.observed, prep.controlled, list(train),
                                     len(prep.class_names))
        d_o = prep.observed[0].shape[1]
        self.filters = []
        for per, span in zip(demos, spans):
            if len(per) < 2:
                self.filters.append(None)
                continue
            c = self.config
            prim = fit_primitive(_choose_basis(c, per), per, span, d_o, c.n_speeds, c.speed_margin,
                                 c.prior_reg, c.noise_floor)
            self.filters.append(SpeedFilter(prim))
        self.cyclic = tuple(bool(v) for v in prep.class_cyclic)

    def reset(self, initial_command: np.ndarray) -> None:
        self.command = np.array(initial_command, dtype=np.float64)
        self.current, self.inferred_last, self.phase = None, False, None

    def step(self, x: np.ndarray, probs: np.ndarray) -> GeneratorStep:
        prev = self.current if self.inferred_last else None
        decision = decide_gate(np.asarray(probs), prev, self.phase if self.inferred_last else None,
                               self.cyclic, self.gate)
        k = decision.primitive
        if k is None or self.filters[k] is None:
            self.inferred_last = False
            return GeneratorStep(self.command.copy(), None, None)
        if k != self.current or not self.inferred_last:
            self.filters[k].reset()
            self.current = k
        self.phase, _, cmd = self.filters[k].step(x)
        self.command = np.asarray(cmd, dtype=np.float64)
        self.inferred_last = True
        return GeneratorStep(self.command.copy(), k, self.phase)

    def run(self, x: np.ndarray, probs: np.ndarray, initial_command: np.ndarray):
        """The batch path: the recursion over the rows of ``x`` ``(T, D_o)`` (exact conditioning
        at each step, :func:`~regen_bench.methods.generators.promp_core.condition_closed_form`)."""
        return run_steps(self, x, probs, initial_command)
