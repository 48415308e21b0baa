"""Segment labels, cyclic/complete flags, per-frame targets and class weights.

Labels come from the dataset's annotations, from a label file (CSV columns
``recording, start, stop, label, cyclic, complete`` and optionally
``missing``: ``first``/``last``/empty), or, as a fallback, from the
interaction structure rule (thesis 4.1): first ZCV segment = initiation
(raise for waving, reach otherwise), last = return, the middle = the main
movement; for a non-cyclic main movement the middle pieces are merged into
one segment, for a cyclic one each piece is one repetition.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from regen_bench.data.errors import DataError
from regen_bench.data.types import MISSING_FIRST, MISSING_LAST, Segment
from regen_bench.data.vocabulary import SEGMENT_CYCLIC, SEGMENT_NAMES, interaction_structure

__all__ = [
    "LABEL_FILE_COLUMNS",
    "label_by_structure",
    "frame_targets",
    "class_weights",
    "segment_phase",
    "read_label_file",
    "write_label_file",
]

LABEL_FILE_COLUMNS = ("recording", "start", "stop", "label", "cyclic", "complete")
_TRUE = {"1", "true", "yes", "y", "t"}
_FALSE = {"0", "false", "no", "n", "f"}
# A cyclic piece shorter than this fraction of the median piece counts as a half cycle.
HALF_CYCLE_FRACTION = 0.7


def label_by_structure(pieces, interaction: str, segment_names=SEGMENT_NAMES,
                       segment_cyclic=SEGMENT_CYCLIC) -> tuple[Segment, ...]:
    """Label contiguous ZCV pieces ``[(start, stop), ...]`` of one recording by the structure rule.

    interaction: the interaction's name (``wave``, ``handshake``, ``rocket``,
    ``parachute``, an alias of them, or any other name: the generic structure
    ``reach -> <name> -> return``, see ``vocabulary.interaction_structure``).
    One piece: all main movement; two: initiation + return.
    For a cyclic main movement, a first/last middle piece shorter than
    ``HALF_CYCLE_FRACTION`` of the median middle piece is marked incomplete
    (missing its first/last half cycle).
    """
    names = tuple(segment_names)
    structure = interaction_structure(interaction)
    for n in structure:
        if n not in names:
            raise ValueError(f"segment_names: the structure rule for {interaction!r} needs segment {n!r}; "
                             f"got {names} (see vocabulary.segment_vocabulary)")
    pieces = [(int(a), int(b)) for a, b in pieces]
    if not pieces:
        return ()
    init, main, ret = (names.index(n) for n in structure)
    cyclic = bool(segment_cyclic[main]) if len(segment_cyclic) > main else False
    if len(pieces) == 1:
        return (Segment(pieces[0][0], pieces[0][1], main),)
    if len(pieces) == 2:
        return (Segment(*pieces[0], init), Segment(*pieces[1], ret))
    middle = pieces[1:-1]
    out = [Segment(*pieces[0], init)]
    if not cyclic:
        out.append(Segment(middle[0][0], middle[-1][1], main))
    else:
        lengths = np.array([b - a for a, b in middle], dtype=float)
        ref = float(np.median(lengths)) if lengths.size >= 3 else float(lengths.max())
        for k, (a, b) in enumerate(middle):
            missing = None
            if len(middle) > 1 and (b - a) < HALF_CYCLE_FRACTION * ref:
                missing = MISSING_FIRST if k == 0 else MISSING_LAST if k == len(middle) - 1 else None
            out.append(Segment(a, b, main, complete=missing is None, missing=missing))
    out.append(Segment(*pieces[-1], ret))
    return tuple(out)


def frame_targets(segments, n_steps: int) -> np.ndarray:
    """Per-frame segment class ``(n_steps,)`` int64 from contiguous segments covering the recording.

    Frames not covered (gaps) take the class of the preceding segment (the
    first segment's class before it).
    """
    segs = sorted(segments, key=lambda s: s.start)
    if not segs:
        raise ValueError("segments: need at least one segment to build per-frame targets")
    out = np.full(int(n_steps), segs[0].label, dtype=np.int64)
    for s in segs:
        out[s.start:] = s.label
    return out


def class_weights(targets, n_classes: int) -> np.ndarray:
    """Inverse-frequency class weights (thesis eq. 3.2), ``(n_classes,)`` float64.

    targets: sequence of per-frame class arrays (training recordings).
    ``w_k ~ 1 / n_k`` over the classes present, normalised so the mean weight
    over present classes is 1; classes absent from ``targets`` get weight 0.
    """
    counts = np.bincount(np.concatenate([np.asarray(t, dtype=np.int64).ravel() for t in targets]),
                         minlength=int(n_classes)).astype(np.float64)[: int(n_classes)]
    w = np.zeros(int(n_classes))
    present = counts > 0
    if not present.any():
        raise ValueError("targets: no frames to compute class weights from")
    w[present] = 1.0 / counts[present]
    w[present] /= w[present].mean()
    return w


def segment_phase(segment: Segment) -> np.ndarray:
    """Phase of each frame of a segment, ``(n_steps,)`` in [0, 1] (thesis 4.2.2).

    Complete: 0 -> 1; first half missing: 0.5 -> 1; last half missing: 0 -> 0.5.
    """
    a, b = segment.phase_span()
    n = segment.n_steps
    return np.linspace(a, b, n) if n > 1 else np.array([a])


def _parse_bool(value: str, where: str, column: str) -> bool:
    v = value.strip().lower()
    if v in _TRUE:
        return True
    if v in _FALSE:
        return False
    raise DataError(f"{where}: column {column!r} value {value!r} is not a boolean (expected true/false or 1/0)")


def read_label_file(path, recording_names, n_steps, segment_names=None):
    """Read a label file; frames are at the dataset's source rate.

    recording_names: names of the dataset's recordings (a ``recording``
    cell may hold a name or an index); n_steps: their lengths.
    segment_names: the allowed classes (``None``: the canonical 7 when all
    labels are among them, else the labels in order of first appearance).

    Returns ``(segments_per_recording, segment_names, segment_cyclic)``.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: label file not found (expected an existing CSV file)")
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        cols = [c.strip() for c in (reader.fieldnames or [])]
        missing_cols = [c for c in LABEL_FILE_COLUMNS if c not in cols]
        if missing_cols:
            raise DataError(f"{path}: missing column(s) {missing_cols}; expected {list(LABEL_FILE_COLUMNS)}, found {cols}")
        rows = [{k.strip(): (v or "").strip() for k, v in row.items() if k is not None} for row in reader]
    names = list(recording_names)
    index = {n: i for i, n in enumerate(names)}
    labels_seen: list[str] = []
    for row in rows:
        if row["label"] not in labels_seen:
            labels_seen.append(row["label"])
    if segment_names:
        classes = tuple(segment_names)
    elif set(labels_seen) <= set(SEGMENT_NAMES):
        classes = SEGMENT_NAMES
    else:
        classes = tuple(labels_seen)
    cyclic: dict[str, bool] = {}
    per_rec: list[list[Segment]] = [[] for _ in names]
    for line, row in enumerate(rows, start=2):
        where = f"{path}:{line}"
        rec = row["recording"]
        if rec in index:
            ri = index[rec]
        elif rec.isdigit() and int(rec) < len(names):
            ri = int(rec)
        else:
            raise DataError(f"{where}: unknown recording {rec!r} (expected a recording name or index < {len(names)})")
        try:
            start, stop = int(row["start"]), int(row["stop"])
        except ValueError:
            raise DataError(f"{where}: start/stop must be integers, got {row['start']!r}, {row['stop']!r}") from None
        if not 0 <= start < stop <= n_steps[ri]:
            raise DataError(f"{where}: segment [{start}, {stop}) outside recording {names[ri]!r} "
                            f"of {n_steps[ri]} frames")
        label = row["label"]
        if label not in classes:
            raise DataError(f"{where}: unknown label {label!r}; expected one of {list(classes)}")
        cyc = _parse_bool(row["cyclic"], where, "cyclic")
        if cyclic.setdefault(label, cyc) != cyc:
            raise DataError(f"{where}: label {label!r} marked cyclic={cyc} but cyclic={cyclic[label]} earlier")
        complete = _parse_bool(row["complete"], where, "complete")
        miss = row.get("missing", "").lower() or None
        if miss not in (None, MISSING_FIRST, MISSING_LAST):
            raise DataError(f"{where}: missing must be 'first', 'last' or empty, got {miss!r}")
        if not complete and miss is None:
            miss = MISSING_LAST if per_rec[ri] else MISSING_FIRST
        per_rec[ri].append(Segment(start, stop, classes.index(label), complete=complete and miss is None,
                                   missing=None if complete else miss))
    flags = tuple(cyclic.get(c, SEGMENT_CYCLIC[SEGMENT_NAMES.index(c)] if c in SEGMENT_NAMES else False)
                  for c in classes)
    out = []
    for ri, segs in enumerate(per_rec):
        segs.sort(key=lambda s: s.start)
        for s0, s1 in zip(segs[:-1], segs[1:]):
            if s1.start < s0.stop:
                raise DataError(f"{path}: segments [{s0.start}, {s0.stop}) and [{s1.start}, {s1.stop}) of "
                                f"recording {names[ri]!r} overlap")
        out.append(tuple(segs))
    return tuple(out), classes, flags


def write_label_file(path, recording_names, segments_per_recording, segment_names, segment_cyclic) -> Path:
    """Write segments as a label file (e.g. ZCV + structure rule output, to review by hand)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*LABEL_FILE_COLUMNS, "missing"])
        for name, segs in zip(recording_names, segments_per_recording):
            for s in segs:
                w.writerow([name, s.start, s.stop, segment_names[s.label],
                            str(bool(segment_cyclic[s.label])).lower(), str(bool(s.complete)).lower(),
                            s.missing or ""])
    return path
