"""The human-human CSV layout of the public Buetepage et al. repository.

::

    <root>/hh/p1/<action>_s1_<take>.csv     observed (leading) person
    <root>/hh/p2/<action>_s2_<take>.csv     controlled (following) person
    <root>/hh/segmentation/<action>_<take>.npy   int (n_instances, 2): [start, end) frames

actions: ``hand_wave``, ``hand_shake``, ``rocket``, ``parachute``. A CSV has a
header row of column names; the first column is time (seconds); position
columns have ``'P'`` as third-last character of their name (x, y, z per joint,
26 joints in ``BUETEPAGE_JOINTS`` order), quaternion columns ``'Q'``. The
files are y-up (Rokoko); the loader turns them into the project's z-up frame
like the publisher's preprocessing (``(x, y, z) <- (z, -x, y)``) and keeps the
15 joints from the hips up. Each instance of the segmentation file becomes
one recording.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .errors import DataError
from .skeleton import BUETEPAGE_JOINTS, UPPER_BODY_INDEX, UPPER_BODY_JOINTS, dof_names
from .types import InteractionDataset, Recording
from .validation import MIN_FRAMES, check_recording, require_dir, require_file
from .vocabulary import INTERACTION_NAMES

__all__ = ["BUETEPAGE_ACTIONS", "write_buetepage", "load_buetepage", "read_buetepage_csv"]

logger = logging.getLogger(__name__)

BUETEPAGE_ACTIONS: dict[str, str] = {
    "hand_wave": "wave", "hand_shake": "handshake", "rocket": "rocket", "parachute": "parachute",
}
_N_JOINTS = len(BUETEPAGE_JOINTS)
_UB = {name: i for i, name in enumerate(UPPER_BODY_JOINTS)}


def _to_file_frame(p: np.ndarray) -> np.ndarray:
    """Project z-up ``(..., 3)`` -> file y-up: inverse of ``(x, y, z) <- (z, -x, y)``."""
    return np.stack([-p[..., 1], p[..., 2], p[..., 0]], axis=-1)


def _from_file_frame(p: np.ndarray) -> np.ndarray:
    return np.stack([p[..., 2], -p[..., 0], p[..., 1]], axis=-1)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _full_skeleton(upper: np.ndarray) -> np.ndarray:
    """Standing legs and a floor root under the 15 upper-body joints: ``(T, 45)`` -> ``(T, 26, 3)``."""
    ub = upper.reshape(upper.shape[0], len(UPPER_BODY_JOINTS), 3)
    t = ub.shape[0]
    out = np.zeros((t, _N_JOINTS, 3))
    for k, j in enumerate(UPPER_BODY_INDEX):
        out[:, j] = ub[:, k]
    hips = ub[:, _UB["Hips"]]
    up = np.array([0.0, 0.0, 1.0])
    lateral = ub[:, _UB["LeftArm"]] - ub[:, _UB["RightArm"]]
    lateral[:, 2] = 0.0
    lateral = _unit(lateral)
    fwd = _unit(np.cross(lateral, up))
    s = np.maximum(hips[:, 2:3], 0.5) / 0.98  # body scale from the hip height
    idx = {n: i for i, n in enumerate(BUETEPAGE_JOINTS)}
    out[:, idx["Root"]] = hips * np.array([1.0, 1.0, 0.0])
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        thigh = hips + s * (0.09 * sign * lateral - 0.06 * up)
        shin = thigh + s * (0.01 * fwd - 0.44 * up)
        foot = shin + s * (-0.01 * fwd - 0.42 * up)
        toe = foot + s * (0.13 * fwd - 0.04 * up)
        out[:, idx[f"{side}Thigh"]] = thigh
        out[:, idx[f"{side}Shin"]] = shin
        out[:, idx[f"{side}Foot"]] = foot
        out[:, idx[f"{side}Toe"]] = toe
        out[:, idx[f"{side}ToeTip"]] = toe + s * 0.06 * fwd
    return out


def _matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` -> unit quaternions ``(..., 4)`` (w, x, y, z), w >= 0."""
    w = np.sqrt(np.maximum(1.0 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2], 0.0)) / 2
    x = np.sqrt(np.maximum(1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2], 0.0)) / 2
    y = np.sqrt(np.maximum(1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2], 0.0)) / 2
    z = np.sqrt(np.maximum(1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2], 0.0)) / 2
    x = np.copysign(x, m[..., 2, 1] - m[..., 1, 2])
    y = np.copysign(y, m[..., 0, 2] - m[..., 2, 0])
    z = np.copysign(z, m[..., 1, 0] - m[..., 0, 1])
    return _unit(np.stack([w, x, y, z], axis=-1))


def _orientations(full: np.ndarray) -> np.ndarray:
    """Global joint orientations from the bone directions: ``(T, 26, 3)`` -> ``(T, 26, 4)``.

    Each joint's z axis points along its bone to its (first) child (leaves:
    from the parent), its x axis towards the body's front; a plausible filler
    for the quaternion columns, not a measured orientation.
    """
    parent = {c: p for p, c in _EDGES}
    first_child: dict[int, int] = {}
    for p, c in _EDGES:
        first_child.setdefault(p, c)
    lateral = full[:, 17] - full[:, 23]  # LeftArm - RightArm
    lateral[:, 2] = 0.0
    fwd = _unit(np.cross(_unit(lateral), np.array([0.0, 0.0, 1.0])))
    quats = np.empty(full.shape[:2] + (4,))
    for j in range(_N_JOINTS):
        if j in first_child:
            z = full[:, first_child[j]] - full[:, j]
        else:
            z = full[:, j] - full[:, parent[j]]
        z = _unit(z)
        x = fwd - np.sum(fwd * z, axis=-1, keepdims=True) * z
        degenerate = np.linalg.norm(x, axis=-1) < 1e-6
        x[degenerate] = np.array([0.0, 0.0, 1.0])
        x = _unit(x)
        y = np.cross(z, x)
        m = np.stack([x, y, z], axis=-1)  # columns are the joint's axes
        quats[:, j] = _matrix_to_quaternion(m)
    return quats


_EDGES = ((1, 0), (1, 12), (12, 13), (13, 14), (14, 15), (15, 20), (20, 21), (15, 16), (16, 17), (17, 18),
          (18, 19), (15, 22), (22, 23), (23, 24), (24, 25), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6),
          (1, 7), (7, 8), (8, 9), (9, 10), (10, 11))


def _header() -> list[str]:
    cols = ["time"]
    for j in BUETEPAGE_JOINTS:
        cols += [f"{j}_P_{a}" for a in "xyz"] + [f"{j}_Q_{a}" for a in "wxyz"]
    return cols


def _write_csv(path: Path, upper: np.ndarray, fps: float) -> None:
    full = _full_skeleton(upper)  # project frame, z up
    quats = _orientations(full)
    # The quaternions rotate the same axes as the positions: convert both to the file frame.
    p_file = _to_file_frame(full)
    perm = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # file <- project
    rq = _quaternion_to_matrix(quats)
    q_file = _matrix_to_quaternion(perm @ rq @ perm.T)
    t = upper.shape[0]
    table = np.concatenate([np.arange(t)[:, None] / fps,
                            np.concatenate([p_file, q_file], axis=2).reshape(t, -1)], axis=1)
    np.savetxt(path, table, fmt="%.9g", delimiter=",", header=",".join(_header()), comments="")


def _quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def write_buetepage(ds: InteractionDataset, root, n_takes: int = 2) -> Path:
    """Write ``ds`` in the Buetepage human-human layout under ``root/hh``.

    ds: 45 upper-body DOFs per agent in ``UPPER_BODY_JOINTS`` order (e.g. the
    synthetic set) and the 4 canonical interaction labels. The recordings of
    each interaction are split over ``n_takes`` takes, concatenated in time
    per take; the segmentation files give each instance's ``[start, end)``.
    Legs, root and quaternion columns are filled with a plausible standing
    pose. Returns ``root``.
    """
    expected = dof_names()
    if ds.observed_dims != 45 or ds.controlled_dims != 45:
        raise ValueError(f"write_buetepage: expected 45 upper-body DOFs per agent, got "
                         f"{ds.observed_dims} and {ds.controlled_dims}")
    if ds.dof_names is not None and tuple(ds.dof_names) != expected + expected:
        raise ValueError("write_buetepage: DOF names must be the upper-body '<Joint>_x' names in skeleton order")
    if int(n_takes) < 1:
        raise ValueError(f"write_buetepage: n_takes must be >= 1, got {n_takes!r}")
    unknown = set(ds.label_names) - set(BUETEPAGE_ACTIONS.values())
    if unknown:
        raise ValueError(f"write_buetepage: labels {sorted(unknown)} have no Buetepage action name")
    root = Path(root)
    for sub in ("p1", "p2", "segmentation"):
        (root / "hh" / sub).mkdir(parents=True, exist_ok=True)
    for action, name in BUETEPAGE_ACTIONS.items():
        if name not in ds.label_names:
            continue
        lab = ds.label_names.index(name)
        recs = [r for r in ds.recordings if r.label == lab]
        if not recs:
            continue
        for k, chunk in enumerate(np.array_split(np.arange(len(recs)), min(int(n_takes), len(recs)))):
            take = str(k + 1)
            part = [recs[i] for i in chunk]
            lengths = np.array([r.n_steps for r in part])
            starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
            _write_csv(root / "hh" / "p1" / f"{action}_s1_{take}.csv",
                       np.concatenate([r.observed for r in part]), ds.fps)
            _write_csv(root / "hh" / "p2" / f"{action}_s2_{take}.csv",
                       np.concatenate([r.controlled for r in part]), ds.fps)
            np.save(root / "hh" / "segmentation" / f"{action}_{take}.npy",
                    np.stack([starts, starts + lengths], axis=1).astype(np.int64))
    return root


def read_buetepage_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """One Buetepage CSV: times ``(T,)`` and z-up positions ``(T, 26, 3)`` (metres)."""
    path = require_file(path, "Buetepage CSV")
    with open(path, "rt") as fh:
        header = fh.readline().strip()
    names = [c.strip() for c in header.split(",")]
    if len(names) < 2 or header == "":
        raise DataError(f"{path}: missing header row of column names")
    p_idx = [i for i, n in enumerate(names) if len(n) >= 3 and n[-3] == "P"]
    if len(p_idx) != 3 * _N_JOINTS:
        raise DataError(f"{path}: found {len(p_idx)} position columns (name with 'P' third-last); "
                        f"expected {3 * _N_JOINTS} (26 joints x 3)")
    if 0 in p_idx:
        raise DataError(f"{path}: the first column must be time, found position column {names[0]!r}")
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
    except ValueError as e:
        raise DataError(f"{path}: non-numeric or malformed value ({e})") from None
    if table.shape[1] != len(names):
        raise DataError(f"{path}: rows have {table.shape[1]} values but the header names {len(names)} columns")
    times = table[:, 0]
    if table.shape[0] < MIN_FRAMES:
        raise DataError(f"{path}: {table.shape[0]} frames; expected at least {MIN_FRAMES}")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise DataError(f"{path}: time column must be finite and strictly increasing")
    pos = table[:, p_idx].reshape(-1, _N_JOINTS, 3)
    return times, _from_file_frame(pos)


def load_buetepage(root, interpolate_gaps: int = 0) -> InteractionDataset:
    """Load the Buetepage human-human recordings under ``root`` (the folder holding ``hh/``).

    Returns 45 upper-body DOFs per agent at the rate derived from the time
    column, one recording per annotated instance, no segment annotations.
    """
    root = require_dir(root, "Buetepage root")
    hh = require_dir(root / "hh", "Buetepage hh folder")
    for sub in ("p1", "p2", "segmentation"):
        require_dir(hh / sub, f"Buetepage {sub} folder")
    recs: list[Recording] = []
    rates: list[tuple[Path, float]] = []
    for action, name in BUETEPAGE_ACTIONS.items():
        label = INTERACTION_NAMES.index(name)
        for f1 in sorted((hh / "p1").glob(f"{action}_s1_*.csv")):
            take = f1.stem[len(f"{action}_s1_"):]
            f2 = hh / "p2" / f"{action}_s2_{take}.csv"
            fseg = hh / "segmentation" / f"{action}_{take}.npy"
            t1, p1 = read_buetepage_csv(f1)
            t2, p2 = read_buetepage_csv(f2)
            if p1.shape[0] != p2.shape[0]:
                raise DataError(f"{f2}: {p2.shape[0]} frames but {f1.name} has {p1.shape[0]}; "
                                "the two agents must have the same length")
            fps = 1.0 / float(np.median(np.diff(t1)))
            rates.append((f1, fps))
            seg = _read_segmentation(require_file(fseg, "segmentation file"), p1.shape[0])
            obs_all = p1[:, UPPER_BODY_INDEX].reshape(p1.shape[0], -1)
            ctl_all = p2[:, UPPER_BODY_INDEX].reshape(p2.shape[0], -1)
            for i, (a, b) in enumerate(seg):
                where = f"{f1} instance {i} [{a}, {b})"
                obs, ctl = check_recording(obs_all[a:b], ctl_all[a:b], where, interpolate_gaps)
                recs.append(Recording(observed=obs, controlled=ctl, label=label, name=f"{action}_{take}_{i}"))
    if not recs:
        raise DataError(f"{hh / 'p1'}: no <action>_s1_<take>.csv files for actions {list(BUETEPAGE_ACTIONS)}")
    fps0 = rates[0][1]
    for f, fps in rates:
        if abs(fps - fps0) > 0.01 * fps0:
            raise DataError(f"{f}: frame rate {fps:.3f} Hz differs from {rates[0][0].name}'s {fps0:.3f} Hz")
    names = dof_names()
    return InteractionDataset(recordings=tuple(recs), label_names=INTERACTION_NAMES,
                              fps=float(f"{np.mean([r for _, r in rates]):.6g}"), dof_names=names + names,
                              source="buetepage", meta={"root": str(root)})


def _read_segmentation(path: Path, n_frames: int) -> np.ndarray:
    try:
        seg = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as e:
        raise DataError(f"{path}: not a plain .npy array of [start, end) pairs ({e})") from None
    if seg.ndim != 2 or seg.shape[1] != 2 or seg.dtype.kind not in "iuf":
        raise DataError(f"{path}: expected an (n_instances, 2) integer array, got shape {seg.shape} dtype {seg.dtype}")
    seg = seg.astype(np.int64)
    for a, b in seg.tolist():
        if not 0 <= a < b <= n_frames:
            raise DataError(f"{path}: instance [{a}, {b}) outside the recording's {n_frames} frames")
    return seg
