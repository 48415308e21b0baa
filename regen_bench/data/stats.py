"""Motion statistics of any dataset: how the observed agent's right wrist moves, per interaction.

Computed on the observed agent's right wrist (``RightHand`` or ``RightWrist``
DOFs) in a body frame: where the recording has the torso joints (Hips, Neck,
both shoulders) the wrist is expressed in the torso frame of its first frame
(origin between the shoulders, z along hips -> neck, y to the agent's left);
otherwise (NuiSI, the human-robot set: already torso- or shoulder-framed by
the publisher) as recorded. Every statistic is axis-free, so the numbers of
differently framed sets compare.

Per recording:

- *active phase*: the frames from the first to the last one where the wrist
  is more than ``ACTIVE_FRACTION`` of its largest excursion away from its
  starting pose (median of the first 0.25 s);
- *main axis*: the first principal axis of the wrist's band-passed
  (0.4-4 Hz) path in the active phase; *amplitude*: the standard deviation
  along it (cm); *cycles*: peaks of that projection with a prominence of at
  least one standard deviation, at least 0.25 s apart;
- *still share*: share of active frames where the low-passed (4 Hz) wrist
  speed is below ``STILL_SPEED`` (m/s);
- *high-frequency share*: share of the raw wrist velocity's power above
  3 Hz (periodogram over the active phase, all three axes);
- segment durations (s) per segment class, where the dataset annotates them.

Per class: means over its recordings, and the *subject share* of the
within-class variance (where recordings carry ``group``): the mean over a few
per-recording features (active duration, amplitude, period, mean wrist
position) of the between-group sum of squares over the total, with the value
expected from chance, ``(groups - 1) / (recordings - 1)``, beside it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, find_peaks, periodogram, sosfiltfilt

from .types import InteractionDataset, Recording

__all__ = ["RecordingStats", "motion_stats", "recording_stats", "wrist_in_body_frame", "format_stats"]

logger = logging.getLogger(__name__)

ACTIVE_FRACTION = 0.35
STILL_SPEED = 0.05  # m/s
HIGH_FREQUENCY = 3.0  # Hz
_WRIST_JOINTS = ("RightHand", "RightWrist")
_TORSO_JOINTS = ("Hips", "Neck", "LeftArm", "RightArm")


@dataclass(frozen=True)
class RecordingStats:
    """Statistics of one recording (see the module docstring); ``segments``: label -> list of seconds."""

    label: str
    group: int | None
    duration: float
    active_duration: float
    cycles: int
    amplitude_cm: float
    still_share: float
    high_frequency_share: float
    mean_position: tuple[float, float, float]
    segments: dict


def _joint_columns(names, joint: str) -> list[int] | None:
    idx = [names.index(f"{joint}_{a}") if f"{joint}_{a}" in names else -1 for a in "xyz"]
    return None if min(idx) < 0 else idx


def wrist_in_body_frame(rec: Recording, names) -> np.ndarray:
    """The observed right wrist ``(n_steps, 3)`` in metres, in the first frame's torso frame where known.

    names: the observed agent's DOF names (``dataset.dof_names[:observed_dims]``).
    """
    names = list(names)
    cols = next((c for c in (_joint_columns(names, j) for j in _WRIST_JOINTS) if c is not None), None)
    if cols is None:
        raise ValueError(f"{rec.name or 'recording'}: no right-wrist DOFs; expected one of "
                         f"{[j + '_x' for j in _WRIST_JOINTS]} among the observed DOF names, found {names[:6]}...")
    wrist = rec.observed[:, cols]
    torso = [_joint_columns(names, j) for j in _TORSO_JOINTS]
    if any(c is None for c in torso):
        return wrist.copy()
    hips, neck, left, right = (rec.observed[0, c] for c in torso)
    z = (neck - hips) / np.linalg.norm(neck - hips)
    y = left - right
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    rot = np.stack([np.cross(y, z), y, z])  # rows: x forward, y left, z up
    return (wrist - 0.5 * (left + right)) @ rot.T


def _active_span(wrist: np.ndarray, fps: float) -> tuple[int, int]:
    rest = np.median(wrist[: max(1, int(round(0.25 * fps)))], axis=0)
    d = np.linalg.norm(wrist - rest, axis=1)
    on = np.flatnonzero(d > ACTIVE_FRACTION * d.max()) if d.max() > 0 else np.zeros(0, dtype=int)
    if on.size < 2:
        return 0, wrist.shape[0]
    return int(on[0]), int(on[-1]) + 1


def _filtered(x: np.ndarray, fps: float, low: float | None, high: float) -> np.ndarray:
    nyq = 0.5 * fps
    high = min(high, 0.9 * nyq)
    if low is None:
        sos = butter(2, high / nyq, btype="lowpass", output="sos")
    else:
        sos = butter(2, [low / nyq, high / nyq], btype="bandpass", output="sos")
    if x.shape[0] <= 3 * (2 * sos.shape[0] + 1):
        return x - x.mean(axis=0) if low is not None else x.copy()
    return sosfiltfilt(sos, x, axis=0)


def _oscillation(band: np.ndarray, fps: float) -> tuple[int, float]:
    """Cycles and standard deviation (m) along the first principal axis of a band-passed path ``(n, 3)``."""
    centred = band - band.mean(axis=0)
    if centred.shape[0] < 3 or not np.any(centred):
        return 0, 0.0
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    p = centred @ axis
    sd = float(p.std())
    peaks, _ = find_peaks(p, prominence=sd, distance=max(1, int(round(0.25 * fps))))
    return int(peaks.size), sd


def _high_frequency_share(wrist: np.ndarray, fps: float) -> float:
    v = np.diff(wrist, axis=0) * fps
    if v.shape[0] < 8 or fps <= 2 * HIGH_FREQUENCY:
        return float("nan")
    f, p = periodogram(v, fs=fps, detrend="constant", axis=0)
    p = p.sum(axis=1)
    total = p.sum()
    return float(p[f > HIGH_FREQUENCY].sum() / total) if total > 0 else float("nan")


def recording_stats(rec: Recording, ds: InteractionDataset) -> RecordingStats:
    """The statistics of one recording of ``ds`` (see the module docstring)."""
    fps = float(ds.fps)
    names = ds.dof_names[: ds.observed_dims] if ds.dof_names else ()
    wrist = wrist_in_body_frame(rec, names)
    a, b = _active_span(wrist, fps)
    band = _filtered(wrist, fps, 0.4, 4.0)[a:b]
    cycles, sd = _oscillation(band, fps)
    smooth = _filtered(wrist, fps, None, 4.0)
    speed = np.linalg.norm(np.gradient(smooth, axis=0), axis=1) * fps
    segments: dict = {}
    for s in rec.segments:
        name = ds.segment_names[s.label] if ds.segment_names else str(s.label)
        segments.setdefault(name, []).append(s.n_steps / fps)
    return RecordingStats(
        label=ds.label_names[rec.label], group=rec.group, duration=rec.n_steps / fps,
        active_duration=(b - a) / fps, cycles=cycles, amplitude_cm=100.0 * sd,
        still_share=float(np.mean(speed[a:b] < STILL_SPEED)),
        high_frequency_share=_high_frequency_share(wrist[a:b], fps),
        mean_position=tuple(float(v) for v in wrist[a:b].mean(axis=0)), segments=segments)


def _subject_share(rows: list[RecordingStats]) -> tuple[float | None, float | None]:
    groups = np.array([-1 if r.group is None else r.group for r in rows])
    if any(r.group is None for r in rows) or not 2 <= np.unique(groups).size < len(rows):
        return None, None
    feats = np.array([[r.active_duration, r.amplitude_cm, r.active_duration / max(r.cycles, 1), *r.mean_position]
                      for r in rows])
    shares = []
    for x in feats.T:
        total = np.sum((x - x.mean()) ** 2)
        if total <= 0:
            continue
        between = sum(np.sum(groups == g) * (x[groups == g].mean() - x.mean()) ** 2 for g in np.unique(groups))
        shares.append(between / total)
    k, n = np.unique(groups).size, len(rows)
    return (float(np.mean(shares)) if shares else None), float((k - 1) / (n - 1))


def _mean(values) -> float | None:
    """Mean of the finite values, or None where there are none (JSON-safe)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=np.float64)
    return float(v.mean()) if v.size else None


def _summarise(rows: list[RecordingStats]) -> dict:
    share, chance = _subject_share(rows)
    seg_names = list(dict.fromkeys(k for r in rows for k in r.segments))
    per_rec = np.array([sum(len(r.segments.get(k, [])) for r in rows) for k in seg_names]) / len(rows)
    return {
        "recordings": len(rows),
        "duration_s": _mean(r.duration for r in rows),
        "active_duration_s": _mean(r.active_duration for r in rows),
        "cycles": _mean(r.cycles for r in rows),
        "amplitude_cm": _mean(r.amplitude_cm for r in rows),
        "still_share": _mean(r.still_share for r in rows),
        "high_frequency_share": _mean(r.high_frequency_share for r in rows),
        "subject_share": share,
        "subject_share_chance": chance,
        "segment_s": {k: _mean(v for r in rows for v in r.segments.get(k, [])) for k in seg_names},
        "segments_per_recording": {k: float(c) for k, c in zip(seg_names, per_rec)},
    }


def motion_stats(ds: InteractionDataset) -> dict:
    """Per-class motion statistics of a dataset: ``{"source", "frame", "classes": {name: {...}}}``."""
    if not ds.recordings:
        raise ValueError(f"{ds.source or 'dataset'}: no recordings to describe")
    names = ds.dof_names[: ds.observed_dims] if ds.dof_names else ()
    rows = [recording_stats(r, ds) for r in ds.recordings]
    framed = all(_joint_columns(list(names), j) is not None for j in _TORSO_JOINTS)
    classes = {}
    for name in ds.label_names:
        mine = [r for r in rows if r.label == name]
        if mine:
            classes[name] = _summarise(mine)
    logger.debug("motion statistics of %d recordings (%s)", len(rows), ds.source)
    return {"source": ds.source, "recordings": len(rows), "fps": float(ds.fps),
            "frame": "torso, first frame" if framed else "as recorded", "classes": classes}


_ROWS = (("recordings", "recordings", "{:.0f}"), ("duration_s", "recording length (s)", "{:.1f}"),
         ("active_duration_s", "active phase (s)", "{:.1f}"), ("cycles", "main-axis cycles", "{:.1f}"),
         ("amplitude_cm", "main-axis amplitude, std (cm)", "{:.1f}"), ("still_share", "still in active phase",
                                                                       "{:.0%}"),
         ("high_frequency_share", "velocity power > 3 Hz", "{:.0%}"),
         ("subject_share", "subject share of variance", "{:.0%}"),
         ("subject_share_chance", "  (chance level)", "{:.0%}"))


def format_stats(stats: dict) -> str:
    """A plain-text table of ``motion_stats`` (rows: statistics, columns: classes)."""
    classes = list(stats["classes"])
    lines = [f"{stats['source']}: {stats['recordings']} recordings, {stats['fps']:g} Hz, "
             f"right wrist of the observed agent ({stats['frame']})"]
    width = max(len(label) for _, label, _ in _ROWS) + 2
    lines.append(" " * width + "".join(f"{c:>12}" for c in classes))
    for key, label, fmt in _ROWS:
        vals = [stats["classes"][c][key] for c in classes]
        lines.append(f"{label:<{width}}" + "".join(f"{'-' if v is None else fmt.format(v):>12}" for v in vals))
    seg_names = list(dict.fromkeys(k for c in classes for k in stats["classes"][c]["segment_s"]))
    for k in seg_names:
        vals = [stats["classes"][c]["segment_s"].get(k) for c in classes]
        lines.append(f"{'segment ' + k + ' (s)':<{width}}" + "".join(
            f"{'-' if v is None else f'{v:.2f}':>12}" for v in vals))
    return "\n".join(lines)
