"""Zero-crossing-velocity (ZCV) segment boundaries (thesis 3.2.1, Figure 3.2).

The velocity is approximated by forward differences, ``v[t] = x[t+1] - x[t]``
(units per step). A step is *still* when the absolute velocity of every DOF
is below the threshold. A boundary is created only where the velocity exceeds
the threshold again after undershooting it (moving -> still -> moving), so a
long period of stillness yields one boundary, not many; stillness at the
start or end of a recording yields none. The boundary is placed where the
velocity leaves the band (the last still frame, where the next movement
starts: thesis 3.2.1) by default; ``position="middle"`` places it in the
middle of the still run instead. Works on raw or normalised trajectories:
the threshold is in the trajectory's units per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "DEFAULT_ZCV_THRESHOLD",
    "ZCVSignals",
    "approximate_velocity",
    "find_still_runs",
    "find_zcv_boundaries",
    "zcv_signals",
    "split_at_boundaries",
    "match_boundaries",
]

# Normalised (z-scored) units per step at 5 Hz; see tests/test_segmentation_zcv.py.
DEFAULT_ZCV_THRESHOLD = 0.1

_POSITIONS = ("middle", "entry", "exit")


def _as_trajectory(trajectory, name: str = "trajectory") -> np.ndarray:
    x = np.asarray(trajectory, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise ValueError(f"{name}: expected (n_steps,) or (n_steps, n_dofs), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: contains NaN or inf values")
    return x


def _check_threshold(threshold) -> float:
    thr = float(threshold)
    if not thr > 0 or not np.isfinite(thr):
        raise ValueError(f"threshold: expected a positive finite number, got {threshold!r}")
    return thr


def approximate_velocity(trajectory: np.ndarray) -> np.ndarray:
    """Forward differences ``x[t+1] - x[t]``: ``(n_steps, n_dofs)`` -> ``(n_steps - 1, n_dofs)``."""
    return np.diff(_as_trajectory(trajectory), axis=0)


def find_still_runs(trajectory: np.ndarray, threshold: float) -> np.ndarray:
    """Runs of still steps that lie between movement, ``(n_runs, 2)`` int.

    Each row ``(first, last)`` gives the first and last still *frame*: the
    velocities ``v[first] .. v[last - 1]`` are all below the threshold, while
    ``v[first - 1]`` and ``v[last]`` exceed it. Runs touching the start or end
    of the trajectory are left out.
    """
    thr = _check_threshold(threshold)
    v = approximate_velocity(trajectory)
    if v.shape[0] < 3:
        return np.zeros((0, 2), dtype=np.int64)
    still = np.all(np.abs(v) < thr, axis=1)
    padded = np.concatenate([[False], still, [False]]).astype(np.int8)
    edges = np.diff(padded)
    starts = np.flatnonzero(edges == 1)  # first still step
    stops = np.flatnonzero(edges == -1)  # one past the last still step
    keep = (starts > 0) & (stops < still.size)
    return np.stack([starts[keep], stops[keep]], axis=1).astype(np.int64)


def find_zcv_boundaries(trajectory: np.ndarray, threshold: float = DEFAULT_ZCV_THRESHOLD,
                        position: str = "exit", min_gap: int = 1) -> np.ndarray:
    """ZCV segment boundaries of a trajectory.

    trajectory: ``(n_steps, n_dofs)`` (or ``(n_steps,)``).
    threshold: still when ``|v| < threshold`` for every DOF (units per step).
    position: where in a still run the boundary goes: ``"exit"`` (default: its
    last frame, where the velocity leaves the band and the next movement
    starts), ``"middle"`` or ``"entry"`` (its first frame).
    min_gap: boundaries closer than this many frames to each other or to
    either end are dropped (keeps segments non-empty).

    Returns sorted boundary frame indices ``(n_boundaries,)`` int64, each in
    ``[min_gap, n_steps - min_gap]``; boundary ``b`` starts a new segment at frame ``b``.
    """
    if position not in _POSITIONS:
        raise ValueError(f"position: expected one of {_POSITIONS}, got {position!r}")
    x = _as_trajectory(trajectory)
    runs = find_still_runs(x, threshold)
    if position == "middle":
        b = (runs[:, 0] + runs[:, 1] + 1) // 2
    elif position == "entry":
        b = runs[:, 0]
    else:
        b = runs[:, 1]
    n = x.shape[0]
    out: list[int] = []
    for value in b.tolist():
        if value < min_gap or value > n - min_gap:
            continue
        if out and value - out[-1] < min_gap:
            continue
        out.append(value)
    return np.asarray(out, dtype=np.int64)


@dataclass(frozen=True)
class ZCVSignals:
    """The signals of thesis Figure 3.2 for one DOF.

    position: ``(n_steps,)``; velocity: ``(n_steps - 1,)`` forward differences;
    entries: step indices where ``|v|`` enters the threshold band (below it
    after being above); exits: step indices where it leaves the band again;
    boundaries: the resulting segment boundaries (frames, the exit of each
    entry-exit run); threshold: the threshold used.
    """

    position: np.ndarray
    velocity: np.ndarray
    entries: np.ndarray
    exits: np.ndarray
    boundaries: np.ndarray
    threshold: float


def zcv_signals(trajectory_1d, threshold: float) -> ZCVSignals:
    """Position, velocity and threshold entry/exit indices of a 1-DOF trajectory (Figure 3.2).

    trajectory_1d: ``(n_steps,)``. Entries and exits are indices into the
    velocity array (step ``t`` is the move from frame ``t`` to ``t + 1``).
    """
    x = np.asarray(trajectory_1d, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"trajectory_1d: expected shape (n_steps,), got {x.shape}")
    thr = _check_threshold(threshold)
    v = approximate_velocity(x)[:, 0]
    inside = np.abs(v) < thr
    change = np.diff(inside.astype(np.int8))
    entries = np.flatnonzero(change == 1) + 1
    exits = np.flatnonzero(change == -1) + 1
    return ZCVSignals(position=x.copy(), velocity=v, entries=entries.astype(np.int64),
                      exits=exits.astype(np.int64), boundaries=find_zcv_boundaries(x, thr),
                      threshold=thr)


def split_at_boundaries(n_steps: int, boundaries) -> list[tuple[int, int]]:
    """Contiguous ``[start, stop)`` pieces covering ``range(n_steps)``, split at ``boundaries``."""
    b = sorted({int(v) for v in np.asarray(boundaries).ravel() if 0 < int(v) < n_steps})
    edges = [0, *b, int(n_steps)]
    return [(a, c) for a, c in zip(edges[:-1], edges[1:])]


def match_boundaries(detected, truth, tolerance: int) -> dict:
    """Agreement of detected with true boundaries (greedy one-to-one matching).

    A true boundary is found when an unmatched detected boundary lies within
    ``tolerance`` frames. Returns a dict: ``n_true``, ``n_detected``,
    ``n_matched``, ``recall``, ``precision``, ``mean_abs_error`` (frames, over
    matched pairs; NaN when none).
    """
    det = np.sort(np.asarray(detected, dtype=np.int64).ravel())
    tru = np.sort(np.asarray(truth, dtype=np.int64).ravel())
    used = np.zeros(det.size, dtype=bool)
    errors = []
    for b in tru:
        if det.size == 0:
            break
        dist = np.abs(det - b).astype(float)
        dist[used] = np.inf
        j = int(np.argmin(dist))
        if dist[j] <= tolerance:
            used[j] = True
            errors.append(dist[j])
    n_m = len(errors)
    return {
        "n_true": int(tru.size), "n_detected": int(det.size), "n_matched": n_m,
        "recall": n_m / tru.size if tru.size else 1.0,
        "precision": n_m / det.size if det.size else 1.0,
        "mean_abs_error": float(np.mean(errors)) if errors else float("nan"),
    }
