"""Coordinate frames of a recording: ``recorded``, ``agent`` or ``robot`` (``data.frame``).

- ``recorded``: the positions as given.
- ``agent``: each agent in its own body frame, fixed at its first frame.
- ``robot``: both agents in the controlled agent's first-frame body frame, so
  the human's place relative to the robot is kept (what a robot knows).

A body frame has its origin at the agent's torso joint (``Hips``, ``Pelvis``,
``SpineBase``...) where the joint names name one, else at the centroid of its
joints; its up axis is ``data.up_axis``; its forward axis is horizontal and
points

- where the left-right shoulder line is known from the joint names
  (``LeftShoulder``/``RightShoulder``, ``LeftArm``/``RightArm``,
  ``ShoulderLeft``/``ShoulderRight``): perpendicular to it, to the front
  (``forward = left x up``) -- the ``shoulders`` method;
- otherwise (generic names such as ``joint0_x``): toward the partner's
  centroid -- the ``partner`` method.

Rows of the rotation are (forward, left, up); a point ``p`` of the input maps
to ``R @ (p - origin)``, and back with ``R.T @ p' + origin``. The rotation is
always proper (``det R = +1``): mirrored (left-handed) input is never
reflected for some recordings and not others; it stays mirrored in every
recording alike. With the shoulder method a left-handed recording shows up as
a forward axis that points away from the partner; it is flagged
(``FrameTransform.mirrored``) and logged.

Positions must be ``x, y, z`` triples per joint (DOFs in multiples of 3).
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, replace

import numpy as np

from .errors import DataError
from .types import InteractionDataset

__all__ = ["FRAMES", "UP_AXES", "JointLayout", "FrameTransform", "joint_layout", "up_vector",
           "detect_up_axis", "transform_recording", "apply_frame"]

logger = logging.getLogger(__name__)

FRAMES = ("recorded", "agent", "robot")
UP_AXES = ("x", "y", "z", "-x", "-y", "-z", "auto")

_TORSO = ("hips", "pelvis", "spinebase", "hipcenter", "root", "spine")
_SHOULDERS = (("leftshoulder", "rightshoulder"), ("shoulderleft", "shoulderright"),
              ("leftarm", "rightarm"), ("lshoulder", "rshoulder"))
# Horizontal distances below this (input units) count as "the same place".
SAME_PLACE_TOL = 1e-6


@dataclass(frozen=True)
class JointLayout:
    """Joints of one agent: ``n_joints`` xyz triples; indices of the torso and the
    left/right shoulder joints where the names give them (else None)."""

    n_joints: int
    torso: int | None = None
    shoulders: tuple[int, int] | None = None


@dataclass(frozen=True)
class FrameTransform:
    """The frame used for one recording, per agent: ``p' = rotation @ (p - origin)``.

    rotation_*: ``(3, 3)`` proper rotations (rows: forward, left, up in input
    coordinates); origin_*: ``(3,)`` in input coordinates. method: ``"shoulders"``,
    ``"partner"`` or ``"identity"`` (``recorded``); mirrored: the shoulder line says
    the agent faces away from its partner (left-handed input), None if unknown.
    """

    frame: str
    rotation_observed: np.ndarray
    origin_observed: np.ndarray
    rotation_controlled: np.ndarray
    origin_controlled: np.ndarray
    method: str
    mirrored: bool | None = None

    def to_dict(self) -> dict:
        return {"frame": self.frame, "method": self.method, "mirrored": self.mirrored,
                "rotation_observed": self.rotation_observed.tolist(),
                "origin_observed": self.origin_observed.tolist(),
                "rotation_controlled": self.rotation_controlled.tolist(),
                "origin_controlled": self.origin_controlled.tolist()}


def _joint_key(dof_name: str) -> str:
    base = re.sub(r"[_.\s-]*[xyzXYZ]$", "", str(dof_name))
    return re.sub(r"[_.\s-]", "", base).lower()


def joint_layout(n_dofs: int, dof_names=None, agent: str = "agent") -> JointLayout:
    """Joint layout of one agent's ``n_dofs`` position DOFs (names ``<Joint>_x``... where known)."""
    if n_dofs % 3 or n_dofs == 0:
        raise DataError(f"data.frame: the {agent} agent has {n_dofs} DOFs; a body frame needs x, y, z "
                        "positions per joint (a multiple of 3); use data.frame=recorded")
    n = n_dofs // 3
    if dof_names is None or len(dof_names) != n_dofs:
        return JointLayout(n)
    keys = [_joint_key(dof_names[3 * j]) for j in range(n)]
    torso = next((keys.index(k) for k in _TORSO if k in keys), None)
    shoulders = next(((keys.index(a), keys.index(b)) for a, b in _SHOULDERS if a in keys and b in keys), None)
    return JointLayout(n, torso=torso, shoulders=shoulders)


def up_vector(up_axis: str) -> np.ndarray:
    """``"z"`` -> ``(0, 0, 1)``, ``"-y"`` -> ``(0, -1, 0)``: ``(3,)`` float."""
    if up_axis not in UP_AXES[:-1]:
        raise ValueError(f"data.up_axis: expected one of {list(UP_AXES)}, got {up_axis!r}")
    v = np.zeros(3)
    v["xyz".index(up_axis[-1])] = -1.0 if up_axis.startswith("-") else 1.0
    return v


def _joints(x: np.ndarray) -> np.ndarray:
    """``(T, 3J)`` -> ``(T, J, 3)``."""
    return x.reshape(x.shape[0], -1, 3)


def _horizontal(v: np.ndarray, up: np.ndarray) -> np.ndarray:
    return v - np.dot(v, up) * up


def detect_up_axis(recordings) -> str:
    """The vertical axis of a set of recordings from their first frames (``up_axis=auto``).

    Score per axis: the share of the agents' joint spread along it (a standing
    upper body is taller than wide or deep) minus the mean share of the
    partner offset along it (two people stand on one floor). Returns
    ``"x"``, ``"y"`` or ``"z"``; the sign is not identifiable and taken positive.
    """
    spread, along = np.zeros(3), np.zeros(3)
    for r in recordings:
        a, b = _joints(np.asarray(r.observed))[0], _joints(np.asarray(r.controlled))[0]
        s = a.std(axis=0) + b.std(axis=0)
        spread += s / max(float(s.sum()), 1e-12)
        d = b.mean(axis=0) - a.mean(axis=0)
        norm = float(np.linalg.norm(d))
        if norm > SAME_PLACE_TOL:
            along += np.abs(d) / norm
    n = max(len(recordings), 1)
    return "xyz"[int(np.argmax(spread / n - along / n))]


def _check_first_frame(pts: np.ndarray, where: str, agent: str) -> None:
    if not np.all(np.isfinite(pts)):
        raise DataError(f"{where}: data.frame: the {agent} agent has NaN/inf at frame 0; a body frame "
                        "needs a finite first frame (fill it, e.g. data.interpolate_gaps=N, or use data.frame=recorded)")


def _body_frame(pts: np.ndarray, partner: np.ndarray, layout: JointLayout, up: np.ndarray,
                where: str, agent: str) -> tuple[np.ndarray, np.ndarray, str, bool | None]:
    """Rotation ``(3, 3)``, origin ``(3,)``, method, mirrored of one agent's first frame ``(J, 3)``."""
    origin = pts[layout.torso] if layout.torso is not None else pts.mean(axis=0)
    to_partner = _horizontal(partner.mean(axis=0) - origin, up)
    dist = float(np.linalg.norm(to_partner))
    mirrored = None
    if layout.shoulders is not None:
        left = _horizontal(pts[layout.shoulders[0]] - pts[layout.shoulders[1]], up)
        if np.linalg.norm(left) <= SAME_PLACE_TOL:
            raise DataError(f"{where}: data.frame: the {agent} agent's shoulder line is vertical at frame 0 "
                            "(along data.up_axis); check data.up_axis")
        forward = np.cross(left, up)
        method = "shoulders"
        if dist > SAME_PLACE_TOL:
            mirrored = bool(np.dot(forward, to_partner) < 0)
    else:
        if dist <= SAME_PLACE_TOL:
            raise DataError(f"{where}: data.frame: both agents are at the same place at frame 0 (horizontal "
                            f"distance {dist:.3g}); the partner direction is undefined (data already per-agent "
                            "framed? use data.frame=recorded)")
        forward, method = to_partner, "partner"
    forward = forward / np.linalg.norm(forward)
    rot = np.stack([forward, np.cross(up, forward), up])
    return rot, origin, method, mirrored


def _apply(x: np.ndarray, rot: np.ndarray, origin: np.ndarray) -> np.ndarray:
    return ((_joints(x) - origin) @ rot.T).reshape(x.shape)


def transform_recording(observed: np.ndarray, controlled: np.ndarray, frame: str, up_axis: str,
                        layouts: tuple[JointLayout, JointLayout], where: str = "recording"
                        ) -> tuple[np.ndarray, np.ndarray, FrameTransform]:
    """One recording in the requested frame.

    observed ``(T, 3 J_o)``, controlled ``(T, 3 J_c)`` positions; frame: one of
    ``FRAMES``; up_axis: ``x|y|z|-x|-y|-z``; layouts: ``joint_layout`` of
    each agent. Returns new ``(T, 3 J_o)``, ``(T, 3 J_c)`` arrays and the
    ``FrameTransform`` used. Pure: the inputs are not modified.
    """
    if frame not in FRAMES:
        raise ValueError(f"data.frame: expected one of {list(FRAMES)}, got {frame!r}")
    obs, ctl = np.asarray(observed, dtype=np.float64), np.asarray(controlled, dtype=np.float64)
    eye, zero = np.eye(3), np.zeros(3)
    if frame == "recorded":
        return obs.copy(), ctl.copy(), FrameTransform(frame, eye, zero, eye, zero, "identity")
    up = up_vector(up_axis)
    a, b = _joints(obs)[0], _joints(ctl)[0]
    _check_first_frame(a, where, "observed")
    _check_first_frame(b, where, "controlled")
    rot_c, org_c, method, mirrored = _body_frame(b, a, layouts[1], up, where, "controlled")
    if frame == "robot":
        rot_o, org_o = rot_c, org_c
    else:
        rot_o, org_o, _, _ = _body_frame(a, b, layouts[0], up, where, "observed")
    t = FrameTransform(frame, rot_o, org_o.copy(), rot_c, org_c.copy(), method, mirrored)
    return _apply(obs, rot_o, org_o), _apply(ctl, rot_c, org_c), t


def apply_frame(ds: InteractionDataset, frame: str, up_axis: str = "auto") -> InteractionDataset:
    """Every recording of ``ds`` in ``frame`` (see ``transform_recording``).

    up_axis: ``x|y|z|-x|-y|-z`` or ``auto`` (``detect_up_axis``). The result's
    ``meta["frame"]`` records the frame, the up axis used, the methods and the
    number of mirrored recordings; ``meta["frame_transforms"]`` the per-recording
    ``FrameTransform``s by recording name (a subset keeps them). ``recorded``
    returns ``ds`` with only the meta added.
    """
    if frame not in FRAMES:
        raise ValueError(f"data.frame: expected one of {list(FRAMES)}, got {frame!r}")
    if up_axis not in UP_AXES:
        raise ValueError(f"data.up_axis: expected one of {list(UP_AXES)}, got {up_axis!r}")
    if frame == "recorded":
        return replace(ds, meta={**ds.meta, "frame": {"frame": "recorded"}})
    d_o = ds.observed_dims
    names = ds.dof_names
    layouts = (joint_layout(d_o, names[:d_o] if names else None, "observed"),
               joint_layout(ds.controlled_dims, names[d_o:] if names else None, "controlled"))
    axis = detect_up_axis(ds.recordings) if up_axis == "auto" else up_axis
    recs, transforms = [], []
    for i, r in enumerate(ds.recordings):
        where = f"{ds.source} recording {r.name or i!r}"
        obs, ctl, t = transform_recording(r.observed, r.controlled, frame, axis, layouts, where)
        recs.append(replace(r, observed=obs, controlled=ctl))
        transforms.append(t)
    n_mirrored = sum(bool(t.mirrored) for t in transforms)
    if n_mirrored:
        logger.warning("%s: %d of %d recordings face away from the partner by their shoulder line "
                       "(left-handed/mirrored input?); frames stay proper rotations", ds.source,
                       n_mirrored, len(transforms))
    info = {"frame": frame, "up_axis": axis, "up_axis_option": up_axis,
            "method": sorted({t.method for t in transforms}), "mirrored_recordings": n_mirrored}
    logger.info("%s: recordings in the %s frame (up axis %s%s, %s)", ds.source, frame, axis,
                " detected" if up_axis == "auto" else "", "/".join(info["method"]))
    keyed = {r.name or str(i): t for i, (r, t) in enumerate(zip(recs, transforms))}
    return replace(ds, recordings=tuple(recs), meta={**ds.meta, "frame": info, "frame_transforms": keyed})
