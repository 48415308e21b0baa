"""The streaming ReGen pipeline: classify -> gate (Algorithm 1) -> condition a BIP -> command.

``pipeline.step(x_observed_t)`` takes the observed agent's joints at one step
``(D_o,)`` in metres and returns a :class:`StepOutput` with the class
probabilities, the chosen primitive, its phase, the controlled agent's
predicted joints ``(D_c,)`` in metres and the time the BIP conditioning and
the whole step took. No Hydra, no file writes, nothing that grows with time.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from regen_bench.nets.agents import CONTROLLED, OBSERVED
from regen_bench.nets.inputs import InputStream, restore_absolute, transform_input
from regen_bench.pipeline.artifacts import load_library
from regen_bench.pipeline.gating import GateConfig, GateDecision, decide_gate
from regen_bench.pipeline.library import PrimitiveLibrary

__all__ = ["StepOutput", "Perception", "MtlPerception", "SeparatePerception", "RawPerception",
           "Conditioner", "ReGenPipeline", "load_pipeline"]


@dataclass(frozen=True)
class StepOutput:
    """What one pipeline step returns.

    probs: ``(K,)``; primitive: class index or ``None``; branch: gate branch;
    phase: estimated phase (``None`` without inference); controlled: ``(D_c,)``
    metres; controlled_normalised: ``(D_c,)`` z-scored; bip_seconds and
    step_seconds: wall time of the BIP conditioning and of the whole step.
    """

    probs: np.ndarray
    primitive: int | None
    primitive_name: str | None
    branch: str
    phase: float | None
    controlled: np.ndarray
    controlled_normalised: np.ndarray
    bip_seconds: float
    step_seconds: float


class Perception:
    """The network side: per step, the BIP's observed representation and class probabilities.

    ``input_mode`` (``model.input``, :mod:`regen_bench.nets.inputs`): what the networks read of
    each frame; the online transform remembers the observed agent's first frame after ``reset``.
    """

    latent = False
    input_mode = "absolute"

    def _init_input(self, input_mode: str) -> None:
        self.input_mode = input_mode
        self._stream = InputStream(input_mode)
        self._x0_controlled = None

    def network_input(self, x: np.ndarray) -> np.ndarray:
        """A whole recording ``(T, D)`` normalised -> what the networks read ``(T, D')``."""
        return transform_input(x, self.input_mode)

    def reset(self) -> None:
        raise NotImplementedError

    def step(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x ``(D_o,)`` normalised -> (representation ``(D_rep,)``, probs ``(K,)``)."""
        raise NotImplementedError

    def run(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whole sequence ``(T, D_o)`` -> (``(T, D_rep)``, ``(T, K)``), same numbers as ``step``."""
        raise NotImplementedError

    def decode(self, rep_t: np.ndarray, rep_prev: np.ndarray) -> np.ndarray:
        """The controlled agent's representation at t -> normalised joints ``(D_c,)``."""
        return rep_t

    def represent_controlled(self, x: np.ndarray) -> np.ndarray:
        """The BIP representation of a controlled-agent pose ``(D_c,)`` normalised (raw: itself)."""
        return np.asarray(x, dtype=np.float64)


class _LatentPerception(Perception):
    """BIPs on an RWAE's latent space: ``self.encoder`` encodes poses and decodes BIP outputs.

    The observed agent's frames go through the RWAE as agent ``OBSERVED``, the controlled
    agent's poses and BIP outputs as agent ``CONTROLLED`` (an RWAE with agent-specific input
    and output layers decodes them to the controlled agent's own DOFs; a shared one ignores it).
    """

    latent = True
    encoder = None

    def decode(self, rep_t, rep_prev):
        z = np.stack([rep_prev, rep_t])
        out = self.encoder.decode_sequence(z, agent=CONTROLLED)[-1].astype(np.float64)
        # displacement: the decoder outputs x_t - x_0; x_0 is the robot's start pose (represent_controlled)
        return restore_absolute(out, self._x0_controlled, self.input_mode)

    def represent_controlled(self, x):
        """The robot's start pose: the controlled agent's first frame (its x_0 under ``displacement``)."""
        self._x0_controlled = np.asarray(x, dtype=np.float64).copy()
        first = transform_input(self._x0_controlled[None], self.input_mode)[0]
        z, _, _ = self.encoder.step(first, self.encoder.initial_state(), agent=CONTROLLED)
        return np.asarray(z, dtype=np.float64)


class MtlPerception(_LatentPerception):
    """MTL RWAE: one network encodes and classifies."""

    def __init__(self, net, input_mode: str = "absolute"):
        self.net = self.encoder = net
        self._init_input(input_mode)
        self.reset()

    def reset(self):
        self._state = self.net.initial_state()
        self._stream.reset()

    def step(self, x):
        z, probs, self._state = self.net.step(self._stream.step(x), self._state, agent=OBSERVED)
        return np.asarray(z, dtype=np.float64), np.asarray(probs, dtype=np.float64)

    def run(self, x):
        xi = self.network_input(x)
        return (self.net.encode(xi, agent=OBSERVED).astype(np.float64),
                self.net.predict_proba(xi, agent=OBSERVED).astype(np.float64))


class SeparatePerception(_LatentPerception):
    """RWAE + CL: a plain RWAE encodes, a separate recurrent classifier classifies."""

    def __init__(self, rwae, classifier, input_mode: str = "absolute"):
        self.rwae, self.classifier = rwae, classifier
        self.encoder = rwae
        self._init_input(input_mode)
        self.reset()

    def reset(self):
        self._zs = self.rwae.initial_state()
        self._cs = self.classifier.initial_state()
        self._stream.reset()

    def step(self, x):
        xi = self._stream.step(x)
        z, _, self._zs = self.rwae.step(xi, self._zs, agent=OBSERVED)
        _, probs, self._cs = self.classifier.step(xi, self._cs)
        return np.asarray(z, dtype=np.float64), np.asarray(probs, dtype=np.float64)

    def run(self, x):
        xi = self.network_input(x)
        return (self.rwae.encode(xi, agent=OBSERVED).astype(np.float64),
                self.classifier.predict_proba(xi).astype(np.float64))


class RawPerception(Perception):
    """CL only: the classifier gates BIPs that work on the normalised joints."""

    def __init__(self, classifier, input_mode: str = "absolute"):
        self.classifier = classifier
        self._init_input(input_mode)
        self.reset()

    def reset(self):
        self._cs = self.classifier.initial_state()
        self._stream.reset()

    def step(self, x):  # the BIPs read the joints themselves, the classifier model.input
        _, probs, self._cs = self.classifier.step(self._stream.step(x), self._cs)
        return np.asarray(x, dtype=np.float64), np.asarray(probs, dtype=np.float64)

    def run(self, x):
        probs = self.classifier.predict_proba(self.network_input(x)).astype(np.float64)
        return np.asarray(x, dtype=np.float64), probs


class Conditioner:
    """Gate + BIP conditioning + command hold, shared by the streaming and batch paths."""

    def __init__(self, library: PrimitiveLibrary, gate: GateConfig, perception: Perception):
        self.library, self.gate, self.perception = library, gate, perception
        # every filter is built up front: no allocation or set-up cost inside the control loop
        self._filters: dict[int, object] = {}
        for k, prim in enumerate(library.primitives):
            if prim is not None:
                self._filters[k] = library.make_filter(k)
                if library.config.anchor:
                    self._filters[k].prepare_step_all()
        self.current, self.inferred_last, self.phase = None, False, None
        self.command = self.rep_prev = None  # set by reset(initial_command)
        self._anchor = np.empty(library.n_observed + library.n_controlled)

    def reset(self, initial_command_normalised: np.ndarray):
        """Start an interaction; the robot holds ``initial_command`` until the first inference."""
        self.current: int | None = None
        self.inferred_last = False
        self.phase: float | None = None
        self.command = np.array(initial_command_normalised, dtype=np.float64)
        for filt in self._filters.values():  # sampling filters: an interaction's stream starts afresh
            filt.reseed()
        # The robot's own start pose is the only controlled-agent datum the pipeline reads
        # (latent: encoded once, it is z_{t-1} of the first decode; anchoring also conditions
        # on it). In a human-human evaluation it is the controlled person's first frame.
        self.rep_prev = self.perception.represent_controlled(self.command)
        self._anchor = np.empty(self.library.n_observed + self.library.n_controlled)

    def _usable(self, k):
        return k is not None and self.library.primitives[k] is not None

    def step(self, rep_t: np.ndarray, probs_t: np.ndarray):
        """One step -> (decision, phase, command ``(D_c,)`` normalised, bip seconds)."""
        prev = self.current if self.inferred_last else None
        if self.library.single:  # one primitive over every interaction: no classifier, no gate
            decision = GateDecision(0, "single")
        else:
            decision = decide_gate(probs_t, prev, self.phase if self.inferred_last else None,
                                   self.library.cyclic, self.gate)
        k = decision.primitive
        if not self._usable(k):
            self.inferred_last = False
            return decision, None, self.command, 0.0
        t0 = time.perf_counter()
        if k != self.current or not self.inferred_last:
            # switching to a different primitive (or resuming after a pause) starts its filter fresh
            filt = self._filters[k]
            filt.reset()
            self.current = k
            filt = self._filters[k]
            if self.library.config.anchor:
                # the robot knows its own pose: condition the fresh primitive on it once
                n_o = self.library.n_observed
                self._anchor[:n_o] = rep_t[:n_o]
                self._anchor[n_o:] = self.rep_prev
                phase, _, _ = filt.step_all(self._anchor)
            else:
                phase, _, _ = filt.step(rep_t[: self.library.n_observed])
        else:
            filt = self._filters[k]
            phase, _, _ = filt.step(rep_t[: self.library.n_observed])
        pred = filt.predict_current()
        bip_seconds = time.perf_counter() - t0
        rep_c = np.asarray(pred[self.library.n_observed:], dtype=np.float64)
        self.command = self.perception.decode(rep_c, self.rep_prev)
        self.rep_prev = rep_c
        self.phase = float(phase)
        self.inferred_last = True
        return decision, self.phase, self.command, bip_seconds


class ReGenPipeline:
    """Streaming inference for a robot control loop."""

    def __init__(self, perception: Perception, library: PrimitiveLibrary, gate: GateConfig,
                 observed_norm, controlled_norm, initial_command: np.ndarray | None = None):
        self.perception, self.library, self.gate = perception, library, gate
        self.observed_norm, self.controlled_norm = observed_norm, controlled_norm
        self.conditioner = Conditioner(library, gate, perception)
        self._initial = (np.asarray(controlled_norm.mean, dtype=np.float64) if initial_command is None
                         else np.asarray(initial_command, dtype=np.float64))
        self.reset()

    @classmethod
    def from_run(cls, path: str | Path, seed_index: int = 0) -> "ReGenPipeline":
        """Load the pipeline of a finished cell (its ``sweeps/`` job directory or ``pipeline/`` folder)."""
        return load_pipeline(path, seed_index=seed_index)

    def library_controlled_dims(self) -> int:
        """Number of controlled joints ``D_c`` the pipeline commands."""
        return int(np.asarray(self.controlled_norm.mean).shape[0])

    def reset(self, initial_command: np.ndarray | None = None) -> None:
        """Between interactions: fresh network state, no primitive; hold ``initial_command`` (metres)."""
        if initial_command is not None:
            self._initial = np.asarray(initial_command, dtype=np.float64)
        self.perception.reset()
        self.conditioner.reset(self.controlled_norm.transform(self._initial[None])[0])

    def step(self, x_observed: np.ndarray) -> StepOutput:
        """One observation ``(D_o,)`` in metres -> :class:`StepOutput`."""
        t0 = time.perf_counter()
        x = self.observed_norm.transform(np.asarray(x_observed, dtype=np.float64)[None])[0]
        rep, probs = self.perception.step(x)
        decision, phase, cmd, bip_s = self.conditioner.step(rep, probs)
        out_m = self.controlled_norm.inverse_transform(cmd[None])[0]
        k = self.conditioner.current if phase is not None else None
        return StepOutput(probs=probs, primitive=k,
                          primitive_name=None if k is None else self.library.class_names[k],
                          branch=decision.branch, phase=phase, controlled=out_m,
                          controlled_normalised=cmd.copy(), bip_seconds=bip_s,
                          step_seconds=time.perf_counter() - t0)


def load_pipeline(path: str | Path, seed_index: int = 0):
    """A :class:`ReGenPipeline` from a ``pipeline`` folder, or a job dir holding ``pipeline/seed<i>``."""
    from regen_bench.data import Normalizer
    from regen_bench.nets import load_model

    path = Path(path)
    if not (path / "manifest.json").is_file():
        cand = path / "pipeline" / f"seed{seed_index}"
        if not (cand / "manifest.json").is_file():
            raise ValueError(f"{path}: no pipeline manifest.json here nor in pipeline/seed{seed_index}/; "
                             "pass a finished cell's job directory")
        path = cand
    meta = json.loads((path / "manifest.json").read_text())
    nets = {role: load_model(path / f"{role}.pt") for role in meta["nets"]}
    kind = meta["kind"]
    mode = meta.get("input", "absolute")  # model.input; absent in manifests written before it existed
    if kind == "mtl_rwae":
        perception = MtlPerception(nets["rwae"], mode)
    elif kind == "rwae_cl":
        perception = SeparatePerception(nets["rwae"], nets["classifier"], mode)
    elif kind == "cl":
        perception = RawPerception(nets["classifier"], mode)
    else:
        raise ValueError(f"{path / 'manifest.json'}: unknown model kind {kind!r}")
    return ReGenPipeline(perception, load_library(path / "library"), GateConfig(**meta["gate"]),
                         Normalizer.from_dict(meta["observed_norm"]),
                         Normalizer.from_dict(meta["controlled_norm"]))
