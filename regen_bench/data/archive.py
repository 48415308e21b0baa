"""The pickle-free interchange archive (``.npz``).

Keys (R recordings, N frames in all, D DOFs, K labels, S segments, M segment classes):

- ``frames`` float ``(N, D)``: recordings concatenated in time, observed agent's DOFs first
- ``lengths`` int ``(R,)`` (sums to N); ``observed_dims`` int; ``fps`` float
- ``labels`` int ``(R,)``; ``label_names`` str ``(K,)``
- optional: ``dof_names`` str ``(D,)``, ``groups`` int ``(R,)`` (-1 = none),
  ``split`` str ``(R,)`` (``"train"``/``"test"``/``""``), ``names`` str ``(R,)``,
  ``source`` str, ``segments`` int ``(S, 3)`` (recording, start, stop) with
  ``segment_labels`` int ``(S,)``, ``segment_names`` str ``(M,)``,
  ``segment_cyclic`` bool ``(M,)``, ``segment_complete`` bool ``(S,)``,
  ``segment_missing`` int ``(S,)`` (0 none, 1 first half, 2 last half).
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

from regen_bench.cache.io import atomic_write

from .errors import DataError
from .types import MISSING_FIRST, MISSING_LAST, InteractionDataset, Recording, Segment
from .validation import check_recording, check_segments, require_file

__all__ = ["write_archive", "load_archive"]

_REQUIRED = ("frames", "lengths", "observed_dims", "labels", "label_names", "fps")
_MISSING_CODE = {None: 0, MISSING_FIRST: 1, MISSING_LAST: 2}
_MISSING_NAME = {0: None, 1: MISSING_FIRST, 2: MISSING_LAST}


def write_archive(ds: InteractionDataset, path) -> Path:
    """Write ``ds`` as a pickle-free ``.npz`` archive; returns the path written."""
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"write_archive: path must end in .npz, got {str(path)!r}")
    recs = ds.recordings
    arrays: dict[str, np.ndarray] = {
        "frames": np.concatenate([r.frames() for r in recs], axis=0).astype(np.float64),
        "lengths": np.array([r.n_steps for r in recs], dtype=np.int64),
        "observed_dims": np.array(ds.observed_dims, dtype=np.int64),
        "labels": np.array([r.label for r in recs], dtype=np.int64),
        "label_names": np.array(ds.label_names, dtype=str),
        "fps": np.array(float(ds.fps)),
        "names": np.array([r.name for r in recs], dtype=str),
        "source": np.array(ds.source, dtype=str),
    }
    if ds.dof_names is not None:
        arrays["dof_names"] = np.array(ds.dof_names, dtype=str)
    if any(r.group is not None for r in recs):
        arrays["groups"] = np.array([-1 if r.group is None else r.group for r in recs], dtype=np.int64)
    if any(r.split is not None for r in recs):
        arrays["split"] = np.array([r.split or "" for r in recs], dtype=str)
    if ds.segment_names:
        rows = [(i, s.start, s.stop, s.label, s.complete, _MISSING_CODE[s.missing])
                for i, r in enumerate(recs) for s in r.segments]
        seg = np.array([row[:3] for row in rows], dtype=np.int64).reshape(-1, 3)
        arrays.update(
            segments=seg,
            segment_labels=np.array([row[3] for row in rows], dtype=np.int64),
            segment_complete=np.array([row[4] for row in rows], dtype=bool),
            segment_missing=np.array([row[5] for row in rows], dtype=np.int64),
            segment_names=np.array(ds.segment_names, dtype=str),
            segment_cyclic=np.array(ds.segment_cyclic or [False] * len(ds.segment_names), dtype=bool),
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))


#: what a damaged zip member raises while numpy reads it
_CORRUPT = (zipfile.BadZipFile, zlib.error, EOFError, OSError)


def _open(where: Path):
    """``np.load`` of an npz file; a text file, a truncated or corrupt zip is one DataError."""
    with open(where, "rb") as fh:
        head = fh.read(4)
    if head[:2] != b"PK":
        raise DataError(f"{where}: not an npz archive (expected a zip file as numpy.savez writes; "
                        f"the file starts with {head!r})")
    try:
        return np.load(where, allow_pickle=False)
    except (*_CORRUPT, ValueError) as e:
        raise DataError(f"{where}: truncated or corrupt npz archive ({type(e).__name__}: {e})") from None


def _read(z, key: str, where: Path) -> np.ndarray:
    """One member of the archive; object arrays and damaged members are DataErrors naming the key."""
    try:
        return z[key]
    except ValueError as e:
        if "allow_pickle" in str(e):
            raise DataError(f"{where}: key {key!r} is an object array, which needs pickle; expected a plain "
                            "numeric or string array") from None
        raise DataError(f"{where}: key {key!r} is truncated or corrupt ({e})") from None
    except _CORRUPT as e:
        raise DataError(f"{where}: key {key!r} is truncated or corrupt ({type(e).__name__}: {e})") from None


def _get(z, key: str, where: Path, kinds: str, ndim: int | None):
    a = _read(z, key, where)
    if a.dtype.kind not in kinds:
        raise DataError(f"{where}: key {key!r} has dtype {a.dtype}; expected kind {kinds!r}")
    if ndim is not None and a.ndim != ndim:
        raise DataError(f"{where}: key {key!r} has shape {a.shape}; expected {ndim} dimension(s)")
    return a


def _segments(opt: dict, r: int, where: Path) -> tuple[tuple[str, ...], list[list[Segment]]]:
    """(segment names, per-recording segments) from the optional ``segments*`` keys."""
    seg_names = tuple(str(s) for s in opt.get("segment_names", ()))
    per_rec: list[list[Segment]] = [[] for _ in range(r)]
    if "segments" in opt:
        seg = opt["segments"].astype(np.int64).reshape(-1, 3) if opt["segments"].size else np.zeros((0, 3), np.int64)
        s_n = seg.shape[0]
        s_lab = opt.get("segment_labels")
        if s_lab is None or s_lab.shape != (s_n,):
            raise DataError(f"{where}: segment_labels must have shape ({s_n},) to match segments")
        comp = opt.get("segment_complete", np.ones(s_n, dtype=bool))
        miss = opt.get("segment_missing", np.where(comp, 0, 0))
        if comp.shape != (s_n,) or miss.shape != (s_n,):
            raise DataError(f"{where}: segment_complete/segment_missing must have shape ({s_n},)")
        for (ri, a, b), lab, c, m in zip(seg.tolist(), s_lab.tolist(), comp.tolist(), miss.tolist()):
            if not 0 <= ri < r:
                raise DataError(f"{where}: segment refers to recording {ri}; expected 0..{r - 1}")
            if int(m) not in _MISSING_NAME:
                raise DataError(f"{where}: segment_missing value {m}; expected 0, 1 or 2")
            per_rec[ri].append(Segment(start=int(a), stop=int(b), label=int(lab),
                                       complete=bool(c) and int(m) == 0, missing=_MISSING_NAME[int(m)]))
    return seg_names, per_rec


def load_archive(path, interpolate_gaps: int = 0) -> InteractionDataset:
    """Load a pickle-free archive written by ``write_archive`` (or any tool following the format)."""
    where = require_file(path, "archive")
    with _open(where) as z:
        missing = [k for k in _REQUIRED if k not in z.files]
        if missing:
            raise DataError(f"{where}: missing key(s) {missing}; found {sorted(z.files)}")
        frames = _get(z, "frames", where, "fiu", 2).astype(np.float64)
        lengths = _get(z, "lengths", where, "iu", 1).astype(np.int64)
        d_o = int(_get(z, "observed_dims", where, "iu", 0))
        labels = _get(z, "labels", where, "iu", 1).astype(np.int64)
        label_names = tuple(str(s) for s in _get(z, "label_names", where, "U", 1))
        fps = float(_get(z, "fps", where, "fiu", 0))
        opt = {k: _read(z, k, where) for k in z.files if k not in _REQUIRED}
    n, d = frames.shape
    r = lengths.size
    if lengths.sum() != n or (lengths < 0).any():
        raise DataError(f"{where}: lengths sum to {int(lengths.sum())} but frames has {n} rows (expected equal)")
    if labels.size != r:
        raise DataError(f"{where}: {labels.size} labels for {r} recordings (expected one per recording)")
    if not 0 < d_o < d:
        raise DataError(f"{where}: observed_dims={d_o} must lie in 1..{d - 1} for {d} DOFs")
    if not fps > 0:
        raise DataError(f"{where}: fps={fps} must be positive")
    bad = labels[(labels < 0) | (labels >= len(label_names))]
    if bad.size:
        raise DataError(f"{where}: unknown label(s) {sorted(set(bad.tolist()))}; "
                        f"label_names has {len(label_names)} entries")
    dof_names = tuple(str(s) for s in opt["dof_names"]) if "dof_names" in opt else None
    if dof_names is not None and len(dof_names) != d:
        raise DataError(f"{where}: {len(dof_names)} dof_names for {d} DOFs")
    groups = opt.get("groups")
    split = opt.get("split")
    names = opt.get("names")
    for key, arr in (("groups", groups), ("split", split), ("names", names)):
        if arr is not None and arr.shape != (r,):
            raise DataError(f"{where}: {key} has shape {arr.shape}; expected ({r},)")
    if split is not None:
        unknown = set(split.tolist()) - {"train", "test", ""}
        if unknown:
            raise DataError(f"{where}: split values {sorted(unknown)}; expected 'train', 'test' or ''")
    seg_names, per_rec = _segments(opt, r, where)
    seg_cyclic = tuple(bool(v) for v in opt.get("segment_cyclic", [False] * len(seg_names)))
    if len(seg_cyclic) != len(seg_names):
        raise DataError(f"{where}: segment_cyclic has {len(seg_cyclic)} entries for {len(seg_names)} segment_names")
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    recs = []
    for i in range(r):
        rw = f"{where} (recording {i})"
        x = frames[offsets[i]:offsets[i + 1]]
        obs, ctl = check_recording(x[:, :d_o], x[:, d_o:], rw, interpolate_gaps)
        segs = check_segments(per_rec[i], obs.shape[0], len(seg_names), rw)
        g = None if groups is None or int(groups[i]) < 0 else int(groups[i])
        sp = None if split is None or str(split[i]) == "" else str(split[i])
        recs.append(Recording(observed=obs, controlled=ctl, label=int(labels[i]), segments=segs, group=g,
                              split=sp, name=str(names[i]) if names is not None else f"recording_{i:04d}"))
    if not recs:
        raise DataError(f"{where}: holds no recordings")
    source = str(opt["source"]) if "source" in opt else "archive"
    return InteractionDataset(recordings=tuple(recs), label_names=label_names, fps=fps, segment_names=seg_names,
                              segment_cyclic=seg_cyclic, dof_names=dof_names, source=source,
                              meta={"path": str(where)})
