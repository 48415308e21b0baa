"""The two axes of a method: a recogniser and a generator (docs/methods/adding.md "Adding a method").

Shapes: ``D_o`` observed-agent DOFs, ``D_c`` controlled-agent DOFs, ``K``
classes of the setting (NoSeg: interactions; Seg/SegW: segments), ``T`` steps.
Every array is in the prepared data's normalised units (z-scores of the
training split, :class:`~regen_bench.data.PreparedData`); the pipeline maps
metres in and out.

Both axes fit on the training split's recordings (``prep`` and the indices
``train``), then run causally: ``step`` sees one observation at a time and
must not read anything later; ``run`` is the batch path over one whole
recording and must give the same numbers as ``reset`` + ``step`` per row
(``tests/test_methods_*.py`` check this for every method).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = ["Recognizer", "Generator", "GeneratorStep", "run_steps"]


@runtime_checkable
class Recognizer(Protocol):
    """Per-step class probabilities from the observed agent.

    ``fit(prep, train)``: learn from ``prep.observed[i]`` ``(T_i, D_o)`` and
    ``prep.targets[i]`` ``(T_i,)`` for ``i`` in ``train``.
    ``reset()``: start an interaction.
    ``step(x)``: ``x`` ``(D_o,)`` -> probabilities ``(K,)`` (sum 1).
    ``run(x)``: ``(T, D_o)`` -> ``(T, K)``, equal to ``step`` per row.
    """

    def fit(self, prep, train: Sequence[int]) -> None: ...

    def reset(self) -> None: ...

    def step(self, x: np.ndarray) -> np.ndarray: ...

    def run(self, x: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class GeneratorStep:
    """One generator step.

    command: ``(D_c,)`` the controlled agent's frame; primitive: the class
    whose model produced it (``None``: nothing was generated this step and the
    robot holds its last command); phase: the estimated phase in [0, 1], NaN
    for a generator without a phase (it still generated), ``None`` with
    ``primitive`` None.
    """

    command: np.ndarray
    primitive: int | None
    phase: float | None


@runtime_checkable
class Generator(Protocol):
    """The controlled agent's frame from the observed agent and the recogniser's output.

    ``name``: the ``generator.name`` it is registered under; ``has_phase``:
    whether ``GeneratorStep.phase`` is a phase estimate (Table 4.4 phase
    columns) or NaN.
    ``fit(prep, train)``: learn from the training recordings:
    ``prep.observed[i]`` ``(T_i, D_o)``, ``prep.controlled[i]`` ``(T_i, D_c)``,
    ``prep.targets[i]`` ``(T_i,)``, ``prep.segments[i]`` (start, stop,
    label), ``prep.class_names`` / ``prep.class_cyclic`` ``(K,)``.
    ``reset(initial_command)``: start an interaction holding ``(D_c,)`` (the
    robot's start pose, the only controlled-agent datum it may read).
    ``step(x, probs)``: ``x`` ``(D_o,)``, ``probs`` ``(K,)`` (one-hot under
    optimal classification) -> :class:`GeneratorStep`.
    ``run(x, probs, initial_command)``: ``(T, D_o)``, ``(T, K)``, ``(D_c,)`` ->
    ``(commands (T, D_c), primitives (T,) int, -1 where none, phases (T,))``,
    equal to ``reset`` + ``step`` per row.
    """

    name: str
    has_phase: bool

    def fit(self, prep, train: Sequence[int]) -> None: ...

    def reset(self, initial_command: np.ndarray) -> None: ...

    def step(self, x: np.ndarray, probs: np.ndarray) -> GeneratorStep: ...

    def run(self, x: np.ndarray, probs: np.ndarray,
            initial_command: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


def run_steps(generator, x: np.ndarray, probs: np.ndarray, initial_command: np.ndarray):
    """The batch path as a loop over ``step``: ``(T, D_o)``, ``(T, K)``, ``(D_c,)`` ->
    ``(commands (T, D_c), primitives (T,), phases (T,))`` (a generator without a faster
    batch path uses this as its ``run``)."""
    generator.reset(initial_command)
    T = x.shape[0]
    commands = np.empty((T, np.asarray(initial_command).shape[0]))
    prims = np.full(T, -1, dtype=np.int64)
    phases = np.full(T, np.nan)
    for t in range(T):
        out = generator.step(x[t], probs[t])
        commands[t] = out.command
        if out.primitive is not None:
            prims[t] = out.primitive
            phases[t] = np.nan if out.phase is None else out.phase
    return commands, prims, phases
