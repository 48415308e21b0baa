"""Input checks shared by the loaders; each failure is one ``DataError``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import DataError
from .types import Segment

__all__ = ["MIN_FRAMES", "fill_gaps", "check_recording", "check_segments", "require_file", "require_dir"]

# Recordings shorter than this (at the source rate) are rejected.
MIN_FRAMES = 5


def require_file(path, what: str = "file") -> Path:
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: {what} not found (expected an existing file)")
    return p


def require_dir(path, what: str = "folder") -> Path:
    p = Path(path)
    if not p.is_dir():
        raise DataError(f"{p}: {what} not found (expected an existing folder)")
    return p


def _runs(bad: np.ndarray) -> list[tuple[int, int]]:
    padded = np.concatenate([[False], bad, [False]]).astype(np.int8)
    d = np.diff(padded)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def fill_gaps(frames: np.ndarray, max_gap: int, where: str) -> np.ndarray:
    """Fill NaN/inf runs of at most ``max_gap`` frames per DOF by linear interpolation.

    frames: ``(n_steps, n_dofs)``. Runs at either end take the nearest valid
    value. ``max_gap=0`` means no filling: any non-finite value is an error.
    Raises ``DataError`` naming ``where``, the frame and DOF of the first
    offending run. Returns a new array (the input when all values are finite).
    """
    x = np.asarray(frames, dtype=np.float64)
    finite = np.isfinite(x)
    if finite.all():
        return x
    max_gap = int(max_gap)
    if max_gap < 0:
        raise ValueError(f"interpolate_gaps: expected an integer >= 0, got {max_gap}")
    out = x.copy()
    t = np.arange(x.shape[0])
    for d in np.flatnonzero(~finite.all(axis=0)):
        bad = ~finite[:, d]
        runs = _runs(bad)
        longest = max(b - a for a, b in runs)
        if max_gap == 0 or longest > max_gap or bad.all():
            a, b = max(runs, key=lambda r: r[1] - r[0])
            raise DataError(
                f"{where}: NaN/inf values in DOF {d}, frames {a}..{b - 1} ({b - a} frames); "
                f"expected finite values (interpolate_gaps={max_gap} fills runs of at most that many frames)")
        out[bad, d] = np.interp(t[bad], t[~bad], x[~bad, d])
    return out


def check_recording(observed: np.ndarray, controlled: np.ndarray, where: str,
                    interpolate_gaps: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Validate one recording's two agents: 2-D, same length, long enough, finite (or gap-filled)."""
    obs = np.asarray(observed)
    ctl = np.asarray(controlled)
    for name, a in (("observed", obs), ("controlled", ctl)):
        if a.ndim != 2 or a.shape[1] == 0:
            raise DataError(f"{where}: {name} agent: expected a (n_steps, n_dofs) array, got shape {a.shape}")
        if not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
            raise DataError(f"{where}: {name} agent: expected real numbers, got dtype {a.dtype}")
    if obs.shape[0] != ctl.shape[0]:
        raise DataError(f"{where}: the two agents differ in length: observed {obs.shape[0]} frames, "
                        f"controlled {ctl.shape[0]} frames (expected equal)")
    if obs.shape[0] < MIN_FRAMES:
        raise DataError(f"{where}: recording has {obs.shape[0]} frames; expected at least {MIN_FRAMES}")
    obs = fill_gaps(obs.astype(np.float64), interpolate_gaps, f"{where} (observed agent)")
    ctl = fill_gaps(ctl.astype(np.float64), interpolate_gaps, f"{where} (controlled agent)")
    return obs, ctl


def check_segments(segments, n_steps: int, n_labels: int, where: str) -> tuple[Segment, ...]:
    """Segments inside ``[0, n_steps)``, non-empty, non-overlapping, labels in range; sorted by start."""
    segs = sorted(segments, key=lambda s: s.start)
    prev_stop = 0
    for s in segs:
        if not (0 <= s.start < s.stop <= n_steps):
            raise DataError(f"{where}: segment [{s.start}, {s.stop}) outside the recording's "
                            f"{n_steps} frames (expected 0 <= start < stop <= {n_steps})")
        if not 0 <= s.label < n_labels:
            raise DataError(f"{where}: segment [{s.start}, {s.stop}) has unknown label {s.label} "
                            f"(expected 0..{n_labels - 1})")
        if s.start < prev_stop:
            raise DataError(f"{where}: segment [{s.start}, {s.stop}) overlaps the previous one (ends at {prev_stop})")
        prev_stop = s.stop
    return tuple(segs)
