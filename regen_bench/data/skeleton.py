"""The Rokoko/Buetepage joint set: names, upper-body subset, edges, DOF names.

Positions are in metres in a z-up frame (x forward of the observed agent,
y to its left). The Buetepage CSVs list 26 joints in ``BUETEPAGE_JOINTS``
order; the project keeps the 15 joints from the hips up
(``UPPER_BODY_JOINTS``, the same relative order), 45 DOFs per agent.
"""

from __future__ import annotations

__all__ = [
    "BUETEPAGE_JOINTS",
    "BUETEPAGE_EDGES",
    "UPPER_BODY_JOINTS",
    "UPPER_BODY_INDEX",
    "skeleton_edges",
    "joint_names",
    "dof_names",
]

BUETEPAGE_JOINTS: tuple[str, ...] = (
    "Root", "Hips", "LeftThigh", "LeftShin", "LeftFoot", "LeftToe", "LeftToeTip",
    "RightThigh", "RightShin", "RightFoot", "RightToe", "RightToeTip",
    "Spine1", "Spine2", "Spine3", "Spine4",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "Neck", "Head",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
)

# Parent-child pairs over BUETEPAGE_JOINTS (Root hangs under Hips for drawing).
BUETEPAGE_EDGES: tuple[tuple[int, int], ...] = (
    (1, 0),
    (1, 12), (12, 13), (13, 14), (14, 15), (15, 20), (20, 21),
    (15, 16), (16, 17), (17, 18), (18, 19),
    (15, 22), (22, 23), (23, 24), (24, 25),
    (1, 2), (2, 3), (3, 4), (4, 5), (5, 6),
    (1, 7), (7, 8), (8, 9), (9, 10), (10, 11),
)

UPPER_BODY_JOINTS: tuple[str, ...] = (
    "Hips", "Spine1", "Spine2", "Spine3", "Spine4",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "Neck", "Head",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand",
)

# Index of each upper-body joint in BUETEPAGE_JOINTS.
UPPER_BODY_INDEX: tuple[int, ...] = tuple(BUETEPAGE_JOINTS.index(j) for j in UPPER_BODY_JOINTS)

_J = {name: i for i, name in enumerate(UPPER_BODY_JOINTS)}
_UPPER_EDGES: tuple[tuple[int, int], ...] = tuple(
    (_J[a], _J[b]) for a, b in (
        ("Hips", "Spine1"), ("Spine1", "Spine2"), ("Spine2", "Spine3"), ("Spine3", "Spine4"),
        ("Spine4", "Neck"), ("Neck", "Head"),
        ("Spine4", "LeftShoulder"), ("LeftShoulder", "LeftArm"),
        ("LeftArm", "LeftForeArm"), ("LeftForeArm", "LeftHand"),
        ("Spine4", "RightShoulder"), ("RightShoulder", "RightArm"),
        ("RightArm", "RightForeArm"), ("RightForeArm", "RightHand"),
    )
)


def skeleton_edges() -> tuple[tuple[int, int], ...]:
    """Parent-child joint index pairs over ``UPPER_BODY_JOINTS`` (14 edges)."""
    return _UPPER_EDGES


def joint_names() -> tuple[str, ...]:
    """The 15 upper-body joint names, in DOF order."""
    return UPPER_BODY_JOINTS


def dof_names(joints: tuple[str, ...] = UPPER_BODY_JOINTS) -> tuple[str, ...]:
    """``"<Joint>_x", "<Joint>_y", "<Joint>_z"`` per joint: ``(3 * n_joints,)`` names."""
    return tuple(f"{j}_{axis}" for j in joints for axis in "xyz")
