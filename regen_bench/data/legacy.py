"""The publisher's preprocessed ``traj_data.npz`` files (``../shared/data/``).

Object arrays of per-instance matrices: loading them needs pickle, so the
loaders refuse unless the caller opts in with ``allow_pickle=True`` (trusted
files only). Both keep the publisher's train/test split (``Recording.split``)
and carry no segment annotations.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import DataError
from .types import InteractionDataset, Recording
from .validation import check_recording, require_file
from .vocabulary import INTERACTION_NAMES

__all__ = ["load_nuisi", "load_buetepage_hr", "default_shared_path"]

_KEYS = ("train_data", "train_labels", "test_data", "test_labels")
_NUISI_JOINTS = ("RightShoulder", "RightElbow", "RightWrist")
_HR_HUMAN_JOINTS = ("RightArm", "RightForeArm", "RightHand")
NOT_ACTIVE = "not active"


def default_shared_path(name: str) -> Path:
    """``../shared/data/<name>/traj_data.npz`` relative to the current working directory."""
    return Path("..") / "shared" / "data" / name / "traj_data.npz"


def _load_object_npz(path, allow_pickle: bool, loader: str) -> dict:
    where = require_file(path, f"{loader} traj_data.npz")
    if not allow_pickle:
        raise DataError(
            f"{where}: this legacy file stores object arrays, which can only be loaded with pickle "
            f"(unpickling can run code); pass allow_pickle=True (data.allow_pickle=true) for trusted files only")
    try:
        with np.load(where, allow_pickle=True) as z:
            missing = [k for k in _KEYS if k not in z.files]
            if missing:
                raise DataError(f"{where}: missing key(s) {missing}; found {sorted(z.files)}")
            return {k: z[k] for k in _KEYS}
    except DataError:
        raise
    except Exception as e:  # a corrupt or foreign file: name it, keep one error type
        raise DataError(f"{where}: cannot read as a .npz archive ({type(e).__name__}: {e})") from None


def _instances(arr, key: str, where) -> list[np.ndarray]:
    if not isinstance(arr, np.ndarray) or arr.ndim < 1:
        raise DataError(f"{where}: {key} must be an array of per-instance matrices")
    out = []
    for i, a in enumerate(arr):
        try:
            a = np.asarray(a, dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(f"{where}: {key}[{i}] holds non-numeric values") from None
        if a.ndim != 2:
            raise DataError(f"{where}: {key}[{i}] has shape {a.shape}; expected (n_steps, n_dofs)")
        out.append(a)
    return out


def load_nuisi(path=None, allow_pickle: bool = False, interpolate_gaps: int = 0, fps: float = 30.0
               ) -> InteractionDataset:
    """NuiSI human-human recordings: agent 1 observed (9 DOFs), agent 2 controlled (9 DOFs).

    path: defaults to ``default_shared_path("nuisi")``. fps: the recordings'
    rate (about 30 Hz per the publisher). Labels: one per instance.
    """
    where = Path(path) if path is not None else default_shared_path("nuisi")
    z = _load_object_npz(where, allow_pickle, "nuisi")
    recs = []
    for split in ("train", "test"):
        data = _instances(z[f"{split}_data"], f"{split}_data", where)
        labels = np.asarray(z[f"{split}_labels"])
        if labels.shape != (len(data),):
            raise DataError(f"{where}: {split}_labels has shape {labels.shape}; expected ({len(data)},)")
        for i, (x, lab) in enumerate(zip(data, labels.tolist())):
            rw = f"{where} ({split} instance {i})"
            if x.shape[1] != 18:
                raise DataError(f"{rw}: {x.shape[1]} DOFs; expected 18 (9 per agent)")
            if not float(lab).is_integer() or not 0 <= int(lab) < len(INTERACTION_NAMES):
                raise DataError(f"{rw}: unknown label {lab!r}; expected 0..{len(INTERACTION_NAMES) - 1}")
            obs, ctl = check_recording(x[:, :9], x[:, 9:], rw, interpolate_gaps)
            recs.append(Recording(observed=obs, controlled=ctl, label=int(lab), split=split,
                                  name=f"nuisi_{split}_{i:03d}"))
    names = tuple(f"{j}_{a}" for j in _NUISI_JOINTS for a in "xyz")
    return InteractionDataset(recordings=tuple(recs), label_names=INTERACTION_NAMES, fps=float(fps),
                              dof_names=names + names, source="nuisi", meta={"path": str(where)})


def load_buetepage_hr(path=None, allow_pickle: bool = False, interpolate_gaps: int = 0, fps: float = 40.0
                      ) -> InteractionDataset:
    """Buetepage human-robot recordings: human right arm observed (9 DOFs), YuMi joints controlled (7).

    Per-frame one-hot labels ``(T_i, 5)`` (4 interactions + "not active"):
    the interaction label is the majority class over the active frames; the
    per-frame classes are kept in ``meta["frame_classes"]`` (tuple of
    ``(T_i,)`` int, 4 = not active) with ``meta["frame_class_names"]``.
    """
    where = Path(path) if path is not None else default_shared_path("buetepage_hr")
    z = _load_object_npz(where, allow_pickle, "buetepage_hr")
    recs, frame_classes = [], []
    for split in ("train", "test"):
        data = _instances(z[f"{split}_data"], f"{split}_data", where)
        labels = _instances(z[f"{split}_labels"], f"{split}_labels", where)
        if len(labels) != len(data):
            raise DataError(f"{where}: {len(labels)} {split}_labels for {len(data)} instances")
        for i, (x, onehot) in enumerate(zip(data, labels)):
            rw = f"{where} ({split} instance {i})"
            if x.shape[1] != 16:
                raise DataError(f"{rw}: {x.shape[1]} DOFs; expected 16 (9 human + 7 robot)")
            if onehot.shape != (x.shape[0], len(INTERACTION_NAMES) + 1):
                raise DataError(f"{rw}: labels have shape {onehot.shape}; expected ({x.shape[0]}, 5) one-hot")
            if not np.all(np.isfinite(onehot)):
                raise DataError(f"{rw}: labels contain NaN/inf")
            cls = np.argmax(onehot, axis=1)
            active = cls[cls < len(INTERACTION_NAMES)]
            if active.size == 0:
                raise DataError(f"{rw}: every frame is labelled 'not active'; expected an interaction")
            label = int(np.bincount(active, minlength=len(INTERACTION_NAMES)).argmax())
            obs, ctl = check_recording(x[:, :9], x[:, 9:], rw, interpolate_gaps)
            recs.append(Recording(observed=obs, controlled=ctl, label=label, split=split,
                                  name=f"buetepage_hr_{split}_{i:03d}"))
            frame_classes.append(cls.astype(np.int64))
    human = tuple(f"{j}_{a}" for j in _HR_HUMAN_JOINTS for a in "xyz")
    robot = tuple(f"yumi_joint_{k}" for k in range(1, 8))
    return InteractionDataset(
        recordings=tuple(recs), label_names=INTERACTION_NAMES, fps=float(fps), dof_names=human + robot,
        source="buetepage_hr",
        meta={"path": str(where), "frame_classes": tuple(frame_classes),
              "frame_class_names": INTERACTION_NAMES + (NOT_ACTIVE,), "controlled_unit": "rad"})
