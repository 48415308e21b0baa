"""Training data of the networks: padded sequence sets and their device copies.

Plain arrays in (no Hydra); the trainers (:mod:`regen_bench.nets.train`,
:mod:`regen_bench.nets.members`) read batches from :class:`DeviceSet`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

__all__ = ["SequenceSet", "DeviceSet", "check_weights", "check_targets"]


@dataclass(frozen=True)
class SequenceSet:
    """Padded sequences with a validity mask and optional per-frame targets.

    x: ``(n_seq, T_max, D)`` float32; mask: ``(n_seq, T_max)`` bool (True =
    real frame); targets: ``(n_seq, T_max)`` int64 class per frame or None
    (any value on padded frames). Padded frames never reach a loss; the
    recurrence is causal, so trailing padding never changes valid outputs.
    agents: ``(n_seq,)`` int64 agent id per sequence (0 observed, 1
    controlled) or None; a model with agent-specific layers reads each
    sequence's first D_a columns only (D = the widest agent's D_a).
    """

    x: np.ndarray
    mask: np.ndarray
    targets: np.ndarray | None = None
    agents: np.ndarray | None = None

    def __post_init__(self):
        x = np.asarray(self.x)
        mask = np.asarray(self.mask)
        if x.ndim != 3:
            raise ValueError(f"SequenceSet.x must be (n_seq, T_max, D); got shape {x.shape}")
        if mask.shape != x.shape[:2]:
            raise ValueError(f"SequenceSet.mask must be {x.shape[:2]} (n_seq, T_max); got "
                             f"{mask.shape}")
        mask = mask.astype(bool)
        x = np.where(mask[..., None], x, 0.0).astype(np.float32)  # padding content is irrelevant
        if not np.isfinite(x).all():
            raise ValueError("SequenceSet.x has non-finite values on unmasked frames")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "mask", mask)
        if self.targets is not None:
            t = np.asarray(self.targets)
            if t.shape != mask.shape:
                raise ValueError(f"SequenceSet.targets must be {mask.shape}; got {t.shape}")
            t = np.where(mask, t, 0).astype(np.int64)
            if (t < 0).any():
                raise ValueError("SequenceSet.targets has negative classes on unmasked frames")
            object.__setattr__(self, "targets", t)
        if self.agents is not None:
            a = np.asarray(self.agents)
            if a.shape != (x.shape[0],) or not np.issubdtype(a.dtype, np.integer) or (a < 0).any():
                raise ValueError(f"SequenceSet.agents must be ({x.shape[0]},) non-negative integers; got "
                                 f"shape {a.shape}, dtype {a.dtype}")
            object.__setattr__(self, "agents", a.astype(np.int64))

    @classmethod
    def from_sequences(cls, xs: Sequence[np.ndarray], targets: Sequence[np.ndarray] | None = None,
                       agents: Sequence[int] | None = None) -> "SequenceSet":
        """Pad a list of ``(n_steps_i, D)`` arrays (and ``(n_steps_i,)`` targets).

        agents: an agent id per sequence; then each agent's sequences share one
        width D_a, the agents' widths may differ and frames are zero-padded to the widest.
        """
        if len(xs) == 0:
            raise ValueError("from_sequences: no sequences given")
        d = np.asarray(xs[0]).shape[1]
        widths = None
        if agents is not None:
            if len(agents) != len(xs):
                raise ValueError(f"from_sequences: {len(agents)} agent ids for {len(xs)} sequences")
            widths = {}
            for i, (a, s) in enumerate(zip(agents, xs)):
                w = widths.setdefault(int(a), np.shape(s)[-1])
                if np.ndim(s) != 2 or np.shape(s)[1] != w:
                    raise ValueError(f"from_sequences: sequence {i} of agent {a} has shape {np.shape(s)}, "
                                     f"expected (n_steps, {w}) like the agent's first")
            d = max(widths.values())
        t_max = max(len(s) for s in xs)
        x = np.zeros((len(xs), t_max, d), np.float32)
        mask = np.zeros((len(xs), t_max), bool)
        y = None if targets is None else np.zeros((len(xs), t_max), np.int64)
        for i, s in enumerate(xs):
            s = np.asarray(s)
            if widths is None and (s.ndim != 2 or s.shape[1] != d):
                raise ValueError(f"from_sequences: sequence {i} has shape {s.shape}, expected "
                                 f"(n_steps, {d})")
            x[i, :len(s), :s.shape[1]] = s
            mask[i, :len(s)] = True
            if y is not None:
                ti = np.asarray(targets[i])
                if ti.shape != (len(s),):
                    raise ValueError(f"from_sequences: targets {i} has shape {ti.shape}, "
                                     f"expected ({len(s)},)")
                y[i, :len(s)] = ti
        return cls(x, mask, y, None if agents is None else np.asarray(agents, dtype=np.int64))

    @property
    def n_seq(self) -> int:
        return int(self.x.shape[0])

    @property
    def n_dofs(self) -> int:
        return int(self.x.shape[2])

    @property
    def lengths(self) -> np.ndarray:
        """``(n_seq,)`` index of the last valid frame + 1 (0 for empty rows)."""
        any_valid = self.mask.any(1)
        last = self.mask.shape[1] - np.argmax(self.mask[:, ::-1], axis=1)
        return np.where(any_valid, last, 0)

    def subset(self, index) -> "SequenceSet":
        """Rows ``index`` (array of ints or bool mask) as a new set."""
        idx = np.asarray(index)
        return SequenceSet(self.x[idx], self.mask[idx],
                           None if self.targets is None else self.targets[idx],
                           None if self.agents is None else self.agents[idx])


class DeviceSet:
    """A SequenceSet as time-major tensors on a device."""

    def __init__(self, data: SequenceSet, device: torch.device, need_targets: bool):
        if need_targets and data.targets is None:
            raise ValueError("this model needs per-frame targets; SequenceSet.targets is None")
        self.x = torch.from_numpy(np.ascontiguousarray(data.x.transpose(1, 0, 2))).to(device)
        self.mask = torch.from_numpy(np.ascontiguousarray(data.mask.T)).to(device)
        self.y = None
        if need_targets:
            self.y = torch.from_numpy(np.ascontiguousarray(data.targets.T)).to(device)
        self.agents = None if data.agents is None else torch.from_numpy(data.agents).to(device)
        self.lengths = data.lengths
        self.n = data.n_seq

    def batch(self, idx: np.ndarray):
        t = int(self.lengths[idx].max()) if len(idx) else 0
        t = max(t, 1)
        ii = torch.from_numpy(idx).to(self.x.device)
        xb = self.x[:t].index_select(1, ii)
        mb = self.mask[:t].index_select(1, ii)
        yb = None if self.y is None else self.y[:t].index_select(1, ii)
        return xb, mb, yb

    def agents_of(self, idx: np.ndarray) -> torch.Tensor | None:
        """``(len(idx),)`` agent ids of the sequences ``idx`` (None: the set has none)."""
        if self.agents is None:
            return None
        return self.agents.index_select(0, torch.from_numpy(np.asarray(idx)).to(self.agents.device))


def check_weights(class_weights, n_classes: int, device) -> torch.Tensor | None:
    """``(K,)`` finite non-negative CEL weights as a float32 tensor on ``device`` (None stays None)."""
    if class_weights is None:
        return None
    w = np.asarray(class_weights, dtype=np.float32)
    if w.shape != (n_classes,) or not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(f"class_weights must be ({n_classes},) finite and >= 0; got shape "
                         f"{w.shape}")
    return torch.from_numpy(w).to(device)


def check_targets(data: SequenceSet | None, n_classes: int, name: str) -> None:
    """ValueError unless ``data`` (None: nothing to check) has targets in ``0..n_classes-1``."""
    if data is None:
        return
    if data.targets is None:
        raise ValueError(f"{name}.targets is None but n_classes={n_classes} needs targets")
    hi = int(data.targets[data.mask].max()) if data.mask.any() else 0
    if hi >= n_classes:
        raise ValueError(f"{name}.targets has class {hi} >= n_classes={n_classes}")
