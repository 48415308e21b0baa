"""ZCV on what moves (thesis 3.2.1 for real recordings), and automatic structure repair.

The thesis cuts a recording where *every* DOF is still. On real motion
capture the two agents are rarely still at once, and one fixed threshold in
z-scored units suits no recording, so here

1. each agent's *speed signal* is the mean speed of its fastest-moving joints
   (``MotionParams.top_fraction`` of them; a joint is an x, y, z triple, or
   one DOF where the DOFs are not triples), ``(T - 1,)`` per agent;
2. it is made relative: divided by its ``scale_quantile`` quantile over the
   recording, so the band is a fraction of that recording's own motion;
3. hysteresis (thesis 3.2.1): a step is *inside* the band below ``low`` and
   *outside* above ``high``; a boundary is placed where the speed leaves the
   band after having been inside it (confirmed by exceeding ``high``), so a
   long pause gives one boundary, at the start of the next movement;
4. the agents are combined (``combine``): ``mean`` runs step 3 on the mean
   of their relative speeds (a pause is where both slow down; a direction
   reversal of one agent alone is no cut), ``union`` pools the boundaries of
   each agent's own signal; of boundaries closer than ``min_frames`` the
   earliest is kept, and none lies closer than that to either end;
5. structure repair (the thesis's manual review, automated): a recording
   needs initiation -> at least one main segment -> return, i.e. at least
   three pieces; missing cuts are added at the deepest minima of the pooled
   speed (the initiation's end in the first half, the return's start in the
   second half); then an initiation that runs into the main movement without
   a full pause ends at its first slow-down (a local minimum of the pooled
   speed below ``high``) and a return starts at its last one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["MotionParams", "MotionSegmentation", "agent_speed", "hysteresis_boundaries", "merge_close",
           "repair_structure", "segment_by_motion", "trim_ends"]

COMBINE = ("mean", "union")


@dataclass(frozen=True)
class MotionParams:
    """Parameters of ``segment_by_motion`` (defaults chosen on NuiSI and the synthetic set at 5 Hz).

    top_fraction: share of an agent's joints (the fastest by mean speed) in its
    speed signal; scale_quantile: quantile of the speed that ``low``/``high``
    are relative to; low, high: hysteresis band (entered below ``low``, left
    above ``high``); min_frames: shortest segment (frames at the target rate).
    """

    top_fraction: float = 0.25
    scale_quantile: float = 0.9
    low: float = 0.1
    high: float = 0.2
    min_still: int = 1
    min_frames: int = 2
    combine: str = "mean"

    def __post_init__(self):
        if not 0 < self.top_fraction <= 1:
            raise ValueError(f"top_fraction: expected a value in (0, 1], got {self.top_fraction!r}")
        if not 0 < self.scale_quantile <= 1:
            raise ValueError(f"scale_quantile: expected a value in (0, 1], got {self.scale_quantile!r}")
        if not 0 < self.low <= self.high:
            raise ValueError(f"low, high: expected 0 < low <= high, got {self.low!r}, {self.high!r}")
        if self.combine not in COMBINE:
            raise ValueError(f"combine: expected one of {COMBINE}, got {self.combine!r}")
        if int(self.min_frames) != self.min_frames or self.min_frames < 1:
            raise ValueError(f"min_frames: expected an integer >= 1, got {self.min_frames!r}")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MotionSegmentation:
    """Result for one recording: ``speed`` ``(2, T - 1)`` relative speed per agent
    (observed, controlled), ``boundaries`` ``(n_b,)`` after repair, ``detected``
    ``(n_d,)`` before repair, the band ``(low, high)``."""

    speed: np.ndarray
    boundaries: np.ndarray
    detected: np.ndarray
    band: tuple[float, float]


def agent_speed(x: np.ndarray, top_fraction: float = 0.25) -> np.ndarray:
    """Mean speed of an agent's fastest joints: ``(T, D)`` -> ``(T - 1,)`` (units per step).

    D a multiple of 3: joints are xyz triples and a joint's speed is the norm
    of its displacement; otherwise each DOF is one joint (``|dx|``).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 2:
        raise ValueError(f"trajectory: expected (n_steps >= 2, n_dofs), got shape {x.shape}")
    v = np.diff(x, axis=0)
    if x.shape[1] % 3 == 0:
        speed = np.linalg.norm(v.reshape(v.shape[0], -1, 3), axis=2)
    else:
        speed = np.abs(v)
    k = max(1, int(np.ceil(top_fraction * speed.shape[1])))
    top = np.argsort(-speed.mean(axis=0), kind="stable")[:k]
    return speed[:, top].mean(axis=1)


def hysteresis_boundaries(speed: np.ndarray, low: float, high: float, min_still: int = 1) -> np.ndarray:
    """Frames where ``speed`` ``(T - 1,)`` leaves the band after having been inside it.

    Step ``t`` moves frame ``t`` to ``t + 1``. Inside the band means below
    ``low``; a movement is confirmed when the speed then exceeds ``high``, and
    its boundary is the first step at or above ``low`` before it (the frame
    the velocity leaves the band from: the new segment starts with its first
    moving step). The band must be held for ``min_still`` steps (a one-step
    dip at a direction reversal inside a movement is no pause). Stillness at
    the start yields no boundary. Returns ``(n,)`` int64, increasing.
    """
    out, inside, seen_motion, left, run = [], False, False, None, 0
    for t, s in enumerate(np.asarray(speed, dtype=np.float64).tolist()):
        if s < low:
            run = run + 1 if left is None else 1
            inside, left = inside or run >= min_still, None
        else:
            if left is None:
                left = t
            if s > high:
                if inside and seen_motion:
                    out.append(left)
                inside, seen_motion = False, True
    return np.asarray(out, dtype=np.int64)


def merge_close(boundaries, n_steps: int, min_frames: int) -> np.ndarray:
    """Sorted boundaries with every piece at least ``min_frames`` long: of boundaries closer than that
    the earliest is kept (the first agent to move starts the segment); those too close to either end
    are dropped."""
    out: list[int] = []
    for b in sorted(int(v) for v in np.asarray(boundaries).ravel()):
        if b < min_frames or b > n_steps - min_frames:
            continue
        if not out or b - out[-1] >= min_frames:
            out.append(b)
    return np.asarray(out, dtype=np.int64)


def _deepest_minimum(speed: np.ndarray, lo: int, hi: int) -> int | None:
    """Frame in ``[lo, hi)`` after the slowest step of ``speed`` there, preferring local minima."""
    if hi <= lo:
        return None
    seg = speed[lo - 1:hi - 1] if lo >= 1 else speed[:hi - 1]
    if seg.size == 0:
        return None
    return int(np.argmin(seg)) + max(lo, 1)


def _slow_minima(speed: np.ndarray, lo: int, hi: int, high: float, piece: tuple[int, int]) -> list[int]:
    """Frames ``t + 1`` (in ``[lo, hi]``) after local minima ``t`` of ``speed`` below ``high`` that
    lie between movement (speed above ``high`` before and after them inside ``piece``)."""
    out = []
    a, b = piece
    for t in range(max(lo - 1, 1), min(hi, speed.size - 1)):
        if speed[t] < high and speed[t] <= speed[t - 1] and speed[t] <= speed[t + 1]:
            if speed[max(a, 0):t].max(initial=0) > high and speed[t + 1:b].max(initial=0) > high:
                out.append(t + 1)
    return out


def trim_ends(boundaries, speed: np.ndarray, n_steps: int, min_frames: int, high: float) -> np.ndarray:
    """Cut the initiation at its first slow-down and the return at its last (local minima of the pooled
    speed below ``high``): a main movement that runs on without a full pause is not initiation/return."""
    b = sorted(int(v) for v in np.asarray(boundaries).ravel())
    if len(b) < 2:
        return np.asarray(b, dtype=np.int64)
    first = _slow_minima(speed, min_frames, b[0] - min_frames, high, (0, b[0]))
    last = _slow_minima(speed, b[-1] + min_frames, n_steps - min_frames, high, (b[-1], n_steps))
    extra = ([first[0]] if first else []) + ([last[-1]] if last else [])
    return merge_close(b + extra, n_steps, min_frames)


def repair_structure(boundaries, speed: np.ndarray, n_steps: int, min_frames: int) -> np.ndarray:
    """Boundaries giving at least three pieces (initiation, main, return) where the length allows.

    speed: ``(T - 1,)`` pooled relative speed. Cuts are added at the slowest
    step of the first half (end of the initiation) and of the second half
    (start of the return), outside ``min_frames`` of existing cuts and the ends.
    """
    b = [int(v) for v in np.asarray(boundaries).ravel()]
    if n_steps < 3 * min_frames:
        return np.asarray(b, dtype=np.int64)
    for _ in range(2):
        if len(b) >= 2:
            break
        half = n_steps // 2
        if not b:
            cand = [_deepest_minimum(speed, min_frames, half + 1),
                    _deepest_minimum(speed, half, n_steps - min_frames + 1)]
        elif b[0] >= half:
            cand = [_deepest_minimum(speed, min_frames, b[0] - min_frames + 1)]
        else:
            cand = [_deepest_minimum(speed, b[0] + min_frames, n_steps - min_frames + 1)]
        for c in cand:
            if c is not None and all(abs(c - v) >= min_frames for v in b):
                b.append(c)
        b.sort()
    return merge_close(b, n_steps, min_frames)


def segment_by_motion(observed: np.ndarray, controlled: np.ndarray,
                      params: MotionParams = MotionParams()) -> MotionSegmentation:
    """Boundaries of one recording from both agents' motion (module docstring, steps 1-5).

    observed ``(T, D_o)``, controlled ``(T, D_c)`` at the target rate, in any
    units (positions: metres). Returns a ``MotionSegmentation``.
    """
    n = int(np.asarray(observed).shape[0])
    rel = []
    for x in (observed, controlled):
        s = agent_speed(x, params.top_fraction)
        scale = float(np.quantile(s, params.scale_quantile)) if s.size else 0.0
        rel.append(s / scale if scale > 0 else np.zeros_like(s))
    rel = np.stack(rel)
    signals = rel.mean(axis=0, keepdims=True) if params.combine == "mean" else rel
    found = np.concatenate([hysteresis_boundaries(s, params.low, params.high, int(params.min_still))
                            for s in signals])
    detected = merge_close(found, n, int(params.min_frames))
    pooled = rel.max(axis=0)
    boundaries = repair_structure(detected, pooled, n, int(params.min_frames))
    boundaries = trim_ends(boundaries, pooled, n, int(params.min_frames), params.high)
    return MotionSegmentation(speed=rel, boundaries=boundaries, detected=detected,
                              band=(float(params.low), float(params.high)))
