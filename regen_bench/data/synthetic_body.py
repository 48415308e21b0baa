"""Bodies, arm kinematics and sensors of the synthetic two-person set (see ``synthetic.py``).

Each agent is the 15-joint upper body of the Rokoko joint set (metres, z up):
a rigid torso chain swaying about the hips and two arms, each a spherical
shoulder plus a hinge elbow. ``pose_agent`` solves the arm angles for the
designed wrist paths and poses both arms by forward kinematics with the
subject's limb lengths, vectorised over time. The sensor model adds
temporally correlated noise and a slow drift; the optional artifact model
adds what camera-based trackers do (short glitches, bone-length jitter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from .skeleton import UPPER_BODY_JOINTS

__all__ = ["Body", "Agent", "draw_body", "minimum_jerk", "pose_arm", "solve_arm_angles", "pose_agent",
           "rot_x", "rot_y", "rot_z", "correlated_noise", "add_sensor_noise", "add_tracking_artifacts"]

_J = {name: i for i, name in enumerate(UPPER_BODY_JOINTS)}

# Torso joint offsets from the hips (x forward, y left, z up) for a 1.0 scale body.
TORSO_OFFSETS = {
    "Hips": (0.0, 0.0, 0.0),
    "Spine1": (0.0, 0.0, 0.10),
    "Spine2": (0.0, 0.0, 0.20),
    "Spine3": (0.0, 0.0, 0.30),
    "Spine4": (0.0, 0.0, 0.42),
    "Neck": (0.0, 0.0, 0.52),
    "Head": (0.01, 0.0, 0.63),
    "LeftShoulder": (0.0, 0.035, 0.44),
    "LeftArm": (0.0, 0.175, 0.43),
    "RightShoulder": (0.0, -0.035, 0.44),
    "RightArm": (0.0, -0.175, 0.43),
}
_POLE_LOCAL = np.array([-0.4, 0.7, -1.0])  # elbow points back, out, down (y flipped per side)
_POLE_FALLBACK = np.array([0.6, 0.2, -0.8])  # forward, out, down: for hands raised across the body
# Sensor-noise scale per joint: extremities are tracked worse than the torso.
_NOISE_SCALE = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.3, 1.6, 1.0, 1.2, 1.0, 1.0, 1.3, 1.6])
_ARM_CHAINS = (("LeftArm", "LeftForeArm", "LeftHand"), ("RightArm", "RightForeArm", "RightHand"))


@dataclass(frozen=True)
class Body:
    scale: float
    hip_height: float
    shoulder_width: float
    upper_arm: float
    forearm: float
    hand: float


def draw_body(rng: np.random.Generator) -> Body:
    """One subject's body proportions (metres)."""
    s = rng.uniform(0.92, 1.08)
    return Body(scale=s, hip_height=0.98 * s * rng.uniform(0.98, 1.02),
                shoulder_width=rng.uniform(0.95, 1.05),
                upper_arm=0.29 * s * rng.uniform(0.97, 1.03),
                forearm=0.255 * s * rng.uniform(0.97, 1.03),
                hand=0.08 * s)


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress ``10 t^3 - 15 t^4 + 6 t^5`` of ``tau`` clipped to [0, 1] (same shape)."""
    t = np.clip(tau, 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def _rot(angle: np.ndarray, i: int, j: int) -> np.ndarray:
    angle = np.asarray(angle, dtype=np.float64)
    out = np.zeros(angle.shape + (3, 3))
    out[..., 0, 0] = out[..., 1, 1] = out[..., 2, 2] = 1.0
    c, s = np.cos(angle), np.sin(angle)
    out[..., i, i], out[..., j, j], out[..., i, j], out[..., j, i] = c, c, -s, s
    return out


def rot_x(angle: np.ndarray) -> np.ndarray:
    """Rotations about x: ``angle`` of shape ``S`` -> ``S + (3, 3)``."""
    return _rot(angle, 1, 2)


def rot_y(angle: np.ndarray) -> np.ndarray:
    """Rotations about y: ``angle`` of shape ``S`` -> ``S + (3, 3)``."""
    return _rot(angle, 2, 0)


def rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotations about z: ``angle`` of shape ``S`` -> ``S + (3, 3)``."""
    return _rot(angle, 0, 1)


def pose_arm(shoulder: np.ndarray, angles: np.ndarray, upper: float, fore: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of a spherical-shoulder, hinge-elbow arm.

    shoulder: ``(n_steps, 3)`` shoulder joint positions.
    angles: ``(n_steps, 4)``: upper-arm elevation from hanging down and its
    azimuth (rad, world frame), elbow flexion (0 = straight) and the angle of
    the elbow's bending plane about the upper arm.
    Returns elbow and wrist positions, ``(n_steps, 3)`` each.
    """
    theta, psi, flex, chi = angles.T
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    u = np.stack([st * cp, st * sp, -ct], axis=-1)
    e1 = np.stack([ct * cp, ct * sp, st], axis=-1)
    e2 = np.cross(u, e1)
    f = (np.cos(flex)[:, None] * u
         + np.sin(flex)[:, None] * (np.cos(chi)[:, None] * e1 + np.sin(chi)[:, None] * e2))
    elbow = shoulder + upper * u
    return elbow, elbow + fore * f


def solve_arm_angles(shoulder: np.ndarray, target: np.ndarray, upper: float, fore: float,
                     pole: np.ndarray) -> np.ndarray:
    """Analytic two-link inverse kinematics: the joint angles of ``pose_arm``.

    shoulder, target: ``(n_steps, 3)``; pole: ``(3,)`` or ``(n_steps, 3)``
    direction the elbow points to. Targets out of reach are pulled in to
    99.5 % of the arm length. Returns ``(n_steps, 4)`` angles.
    """
    d_vec = target - shoulder
    d = np.linalg.norm(d_vec, axis=-1)
    n = d_vec / np.maximum(d, 1e-12)[:, None]
    d = np.clip(d, abs(upper - fore) + 1e-3, 0.995 * (upper + fore))
    a = (upper ** 2 - fore ** 2 + d ** 2) / (2.0 * d)  # law of cosines: centre of the elbow circle
    r = np.sqrt(np.maximum(upper ** 2 - a ** 2, 0.0))
    p = pole - np.sum(pole * n, axis=-1, keepdims=True) * n
    p = p / np.maximum(np.linalg.norm(p, axis=-1, keepdims=True), 1e-12)
    elbow = shoulder + a[:, None] * n + r[:, None] * p
    wrist = shoulder + d[:, None] * n
    u = (elbow - shoulder) / upper
    f = (wrist - elbow) / fore
    theta = np.arccos(np.clip(-u[:, 2], -1.0, 1.0))
    psi = np.arctan2(u[:, 1], u[:, 0])
    flex = np.arccos(np.clip(np.sum(u * f, axis=-1), -1.0, 1.0))
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(psi), np.cos(psi)
    e1 = np.stack([ct * cp, ct * sp, st], axis=-1)
    e2 = np.cross(u, e1)
    chi = np.arctan2(np.sum(f * e2, axis=-1), np.sum(f * e1, axis=-1))
    return np.stack([theta, psi, flex, chi], axis=-1)


@dataclass
class Agent:
    """Placement of one agent: hips on the floor at ``base`` (3,), facing ``rot`` (3, 3)."""

    body: Body
    base: np.ndarray
    rot: np.ndarray

    def local_offset(self, joint: str) -> np.ndarray:
        o = np.array(TORSO_OFFSETS[joint]) * self.body.scale
        if joint.endswith("Arm"):
            o[1] *= self.body.shoulder_width
        return o

    def to_world(self, local_vec: np.ndarray) -> np.ndarray:
        return self.rot @ local_vec

    def rest_shoulder(self, side: str) -> np.ndarray:
        hips = np.array([0.0, 0.0, self.body.hip_height])
        return self.base + self.rot @ (hips + self.local_offset(f"{side}Arm"))

    def rest_wrist(self, side: str) -> np.ndarray:
        out = -1.0 if side == "Right" else 1.0
        reach = self.body.upper_arm + self.body.forearm
        hang = np.array([0.03, 0.04 * out, -0.96 * reach])
        return self.rest_shoulder(side) + self.to_world(hang)

    def pole(self, side: str, direction: np.ndarray) -> np.ndarray:
        """Direction the elbow points to, ``(n_steps, 3)``, for unit shoulder-to-target ``direction`` ``(n_steps, 3)``.

        Back, out and down; where the arm comes close to that direction (a
        hand raised across the body) a second, forward-down pole takes over
        smoothly, so the elbow never flips.
        """
        sign = -1.0 if side == "Right" else 1.0
        poles = []
        for local in (_POLE_LOCAL, _POLE_FALLBACK):
            q = self.to_world(local * np.array([1.0, sign, 1.0]))
            q = q / np.linalg.norm(q)
            poles.append(q - (direction @ q)[:, None] * direction)
        weight = 2.0 * (1.0 - np.linalg.norm(poles[0], axis=1)) ** 2
        return poles[0] + weight[:, None] * poles[1]


def pose_agent(agent: Agent, torso: np.ndarray, wrists: dict) -> np.ndarray:
    """All 15 joints of one agent: ``(n_steps, 15, 3)``.

    torso: ``(n_steps, 3, 3)`` torso rotation about the hips (agent frame).
    wrists: ``{"Right": (n_steps, 3), "Left": (n_steps, 3)}`` wrist targets (world).
    """
    n_steps = torso.shape[0]
    offs = np.stack([agent.local_offset(j) for j in TORSO_OFFSETS])  # (11, 3)
    hips = np.array([0.0, 0.0, agent.body.hip_height])
    local = hips + np.matmul(torso, offs.T).transpose(0, 2, 1)
    pts = np.empty((n_steps, len(UPPER_BODY_JOINTS), 3))
    pts[:, [_J[j] for j in TORSO_OFFSETS]] = agent.base + local @ agent.rot.T
    body = agent.body
    for side, target in wrists.items():
        shoulder = pts[:, _J[f"{side}Arm"]]
        reach = target - shoulder
        direction = reach / np.maximum(np.linalg.norm(reach, axis=1, keepdims=True), 1e-12)
        angles = solve_arm_angles(shoulder, target, body.upper_arm, body.forearm, agent.pole(side, direction))
        pts[:, _J[f"{side}ForeArm"]], pts[:, _J[f"{side}Hand"]] = pose_arm(shoulder, angles, body.upper_arm,
                                                                           body.forearm)
    return pts


def correlated_noise(rng: np.random.Generator, shape: tuple, std: float, corner_hz: float,
                     fps: float) -> np.ndarray:
    """First-order low-passed Gaussian noise along axis 0 with stationary ``std``: ``shape``."""
    rho = float(np.exp(-2.0 * np.pi * corner_hz / fps))
    white = rng.normal(0.0, std, size=shape)
    white[0] /= np.sqrt(1.0 - rho * rho)  # start in the stationary distribution
    return lfilter([np.sqrt(1.0 - rho * rho)], [1.0, -rho], white, axis=0)


def add_sensor_noise(rng: np.random.Generator, pts: np.ndarray, std: float, fps: float) -> np.ndarray:
    """Tracker noise on ``(n_steps, 15, 3)`` joints: correlated jitter (about 10 Hz) plus a slow drift.

    The jitter's std is ``std`` on the torso, up to 1.6 times that at the hands;
    the drift moves the whole body by up to about ``4 * std`` over tens of seconds.
    """
    n = pts.shape[0]
    jitter = correlated_noise(rng, pts.shape, std, 10.0, fps) * _NOISE_SCALE[None, :, None]
    t = np.arange(n) / fps
    freq = rng.uniform(0.02, 0.08, size=3)
    amp = rng.uniform(0.0, 4.0 * std, size=3)
    ph = rng.uniform(0.0, 2.0 * np.pi, size=3)
    drift = amp * (np.sin(2.0 * np.pi * freq * t[:, None] + ph) - np.sin(ph))
    return pts + jitter + drift[:, None, :]


def add_tracking_artifacts(rng: np.random.Generator, pts: np.ndarray, fps: float) -> np.ndarray:
    """Camera-tracker artifacts on ``(n_steps, 15, 3)``: bone-length jitter of the arms and glitches.

    Each arm bone is stretched by a correlated factor (std 3 %); about one
    glitch every 3 s moves an elbow or wrist by 5-15 cm for 2-8 frames (at 40 Hz).
    """
    out = pts.copy()
    n = pts.shape[0]
    for chain in _ARM_CHAINS:
        a, b, c = (_J[j] for j in chain)
        stretch = 1.0 + correlated_noise(rng, (n, 2), 0.03, 2.0, fps)
        out[:, b] = out[:, a] + (pts[:, b] - pts[:, a]) * stretch[:, :1]
        out[:, c] = out[:, b] + (pts[:, c] - pts[:, b]) * stretch[:, 1:]
    arm = [_J[j] for chain in _ARM_CHAINS for j in chain[1:]]
    for _ in range(int(rng.poisson(n / fps / 3.0))):
        j = arm[int(rng.integers(len(arm)))]
        length = max(1, int(round(rng.uniform(2, 8) * fps / 40.0)))
        start = int(rng.integers(0, max(1, n - length)))
        jump = rng.normal(size=3)
        out[start:start + length, j] += rng.uniform(0.05, 0.15) * jump / np.linalg.norm(jump)
    return out
