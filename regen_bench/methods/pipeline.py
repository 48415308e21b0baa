"""A recogniser x generator pair as a streaming pipeline the evaluation runs like the ReGen one.

:class:`MethodPipeline` has the :class:`~regen_bench.pipeline.regen.ReGenPipeline`
surface the evaluation reads (``perception``, ``conditioner``, ``library``,
``controlled_norm``, ``reset``, ``step``), so
:func:`regen_bench.evaluation.evaluate.evaluate_pipeline` computes the same
Table 4.4 rows for every generator: the generator's time per step stands in
the ``bip_time_*`` columns, the whole step's in ``step_time_*``, and a step
counts as inferred (``coverage``, ``bip_mse_inferred``) when the generator
generated (``GeneratorStep.primitive`` not None).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from regen_bench.pipeline.gating import GateDecision
from regen_bench.pipeline.regen import Perception, ReGenPipeline, StepOutput

__all__ = ["ObservedPerception", "GeneratorConditioner", "GeneratorInfo", "MethodPipeline"]


class ObservedPerception(Perception):
    """A recogniser's perception whose representation is the normalised observed frame itself
    (generators other than the BIP library read joints, not an RWAE latent)."""

    def __init__(self, perception: Perception):
        self.inner = perception

    def reset(self):
        self.inner.reset()

    def step(self, x):
        return np.asarray(x, dtype=np.float64), self.inner.step(x)[1]

    def run(self, x):
        return np.asarray(x, dtype=np.float64), self.inner.run(x)[1]


@dataclass(frozen=True)
class GeneratorInfo:
    """What the evaluation reads of a library: class names ``(K,)``, no single library, the DOFs."""

    class_names: tuple
    n_dofs: int
    single: bool = False


class GeneratorConditioner:
    """The conditioner surface of a generator: ``step(rep, probs)`` -> (decision, phase, command, seconds)."""

    def __init__(self, generator):
        self.generator = generator
        self.current = None

    def reset(self, initial_command_normalised: np.ndarray) -> None:
        self.generator.reset(np.asarray(initial_command_normalised, dtype=np.float64))
        self.current = None

    def step(self, rep_t: np.ndarray, probs_t: np.ndarray):
        t0 = time.perf_counter()
        out = self.generator.step(rep_t, probs_t)
        seconds = time.perf_counter() - t0
        self.current = out.primitive
        if out.primitive is None:
            return GateDecision(None, "none"), None, np.asarray(out.command, dtype=np.float64), 0.0
        phase = float("nan") if out.phase is None else float(out.phase)
        return GateDecision(out.primitive, "generate"), phase, np.asarray(out.command, dtype=np.float64), seconds


class MethodPipeline(ReGenPipeline):
    """Streaming recogniser + generator: ``step(x_observed (D_o,) metres)`` -> :class:`StepOutput`
    (``phase`` NaN for a generator without a phase; ``primitive_name`` its name then)."""

    def __init__(self, perception: Perception, generator, class_names, observed_norm, controlled_norm,
                 initial_command: np.ndarray | None = None):
        self.perception = ObservedPerception(perception)
        self.generator = generator
        n_o, n_c = np.asarray(observed_norm.mean).shape[0], np.asarray(controlled_norm.mean).shape[0]
        self.library = GeneratorInfo(tuple(class_names), int(n_o + n_c))
        self.gate = None
        self.observed_norm, self.controlled_norm = observed_norm, controlled_norm
        self.conditioner = GeneratorConditioner(generator)
        self._initial = (np.asarray(controlled_norm.mean, dtype=np.float64) if initial_command is None
                         else np.asarray(initial_command, dtype=np.float64))
        self.reset()

    def step(self, x_observed: np.ndarray) -> StepOutput:
        t0 = time.perf_counter()
        x = self.observed_norm.transform(np.asarray(x_observed, dtype=np.float64)[None])[0]
        rep, probs = self.perception.step(x)
        decision, phase, cmd, gen_s = self.conditioner.step(rep, probs)
        out_m = self.controlled_norm.inverse_transform(cmd[None])[0]
        k = decision.primitive
        name = None if k is None else (self.library.class_names[k] if self.generator.has_phase
                                       else self.generator.name)
        return StepOutput(probs=probs, primitive=k, primitive_name=name, branch=decision.branch,
                          phase=phase, controlled=out_m,
                          controlled_normalised=cmd.copy(), bip_seconds=gen_s,
                          step_seconds=time.perf_counter() - t0)
