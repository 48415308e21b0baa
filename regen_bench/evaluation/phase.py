"""Phase diagnostics of a BIP run on one test recording (pure functions of arrays).

The true phase of a step is where it lies in its true segment, on the phase grid the demos
were fitted on (:func:`regen_bench.bip.demos.demo_phases`): ``start + (end - start) * j / (n - 1)``
for step ``j`` of an ``n``-step segment with phase span ``(start, end)``. No Seg has one segment
per recording, so the truth is ``t / (T - 1)``; a complete Seg segment gives the fraction of it
elapsed; a half-cycle segment maps that fraction onto its span, ``(0, 0.5)`` or ``(0.5, 1)``.

Phase MAE: the mean absolute difference between the estimated and the true phase over the steps
with an estimate (a primitive was inferred), the circular distance ``min(d, 1 - d)`` on steps
of cyclic classes (their filters wrap from 1 to 0).

Lock rule (:func:`locked_segments`): a segment whose true phase reaches 1 is *locked* when the
estimated phase at its last step is below :data:`LOCK_PHASE` (0.5) and did not wrap (drop by
more than 0.5 between consecutive steps) within it: the filter stopped advancing. A recording is
locked when any of its segments is (No Seg: when its final estimated phase is below 0.5).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["LOCK_PHASE", "true_phases", "phase_errors", "phase_mae", "locked_segments", "recording_locked"]

#: the lock rule's threshold on the final estimated phase of a segment whose truth reaches 1
LOCK_PHASE = 0.5


def true_phases(segments: Sequence, n_steps: int) -> np.ndarray:
    """True phase per step ``(n_steps,)`` from ``segments`` (``start, stop, phase_span()``);
    NaN on steps no segment covers."""
    out = np.full(int(n_steps), np.nan)
    for seg in segments:
        a, b = (float(v) for v in seg.phase_span())
        n = int(seg.stop - seg.start)
        if n > 0:
            out[seg.start:seg.stop] = np.linspace(a, b, n) if n > 1 else a
    return out


def phase_errors(estimated: np.ndarray, truth: np.ndarray, cyclic_steps: np.ndarray | None = None) -> np.ndarray:
    """Absolute phase errors ``(T,)`` (NaN where either is NaN); ``cyclic_steps`` ``(T,)`` bool:
    circular distance there."""
    err = np.abs(np.asarray(estimated, dtype=np.float64) - np.asarray(truth, dtype=np.float64))
    if cyclic_steps is not None:
        cyc = np.asarray(cyclic_steps, dtype=bool)
        err = np.where(cyc, np.minimum(err, 1.0 - err), err)
    return err


def phase_mae(estimated: np.ndarray, truth: np.ndarray, cyclic_steps: np.ndarray | None = None) -> float:
    """Mean of :func:`phase_errors` over the steps where both are defined (NaN if none)."""
    err = phase_errors(estimated, truth, cyclic_steps)
    ok = np.isfinite(err)
    return float(err[ok].mean()) if ok.any() else float("nan")


def locked_segments(estimated: np.ndarray, segments: Sequence) -> list[bool]:
    """Per segment whose true phase reaches 1 (span end 1, at least 2 steps, an estimate at its
    last step): whether the lock rule holds (see the module docstring). ``estimated`` ``(T,)``
    with NaN where no primitive was inferred."""
    est = np.asarray(estimated, dtype=np.float64)
    out = []
    for seg in segments:
        if float(seg.phase_span()[1]) != 1.0 or seg.stop - seg.start < 2 or not np.isfinite(est[seg.stop - 1]):
            continue
        part = est[seg.start:seg.stop]
        part = part[np.isfinite(part)]
        wrapped = bool(np.any(np.diff(part) < -0.5))
        out.append(bool(part[-1] < LOCK_PHASE and not wrapped))
    return out


def recording_locked(estimated: np.ndarray, segments: Sequence) -> bool:
    """Whether any segment of the recording is locked (:func:`locked_segments`)."""
    return any(locked_segments(estimated, segments))
