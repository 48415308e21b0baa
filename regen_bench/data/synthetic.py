"""Seeded synthetic two-person interactions shaped like the Buetepage et al. set.

Two people stand about 1 m apart facing each other (the observed, leading
agent at the origin facing +x; the controlled, following agent facing -x).
Each agent is the 15-joint upper body of the Rokoko joint set (45 DOFs,
metres, z up). The torso is a rigid chain swaying slightly about the hips;
each arm is a spherical shoulder plus a hinge elbow: the generator designs a
wrist path, solves the arm's joint angles (shoulder direction, elbow flexion,
elbow plane) per frame and poses the arm by forward kinematics with the
subject's limb lengths, all vectorised over time.

An interaction is ``initiate -> n x main movement -> return`` (thesis 4.1):
wave = raise, wave x n, return; handshake = reach, shake x n, return;
rocket = reach, rocket, return; parachute = reach, parachute x n, return.
Each cyclic repetition is one segment; the first may miss its first half
cycle and the last its second half. Short pauses separate the segments (both
agents still), so zero-crossing-velocity segmentation has boundaries to find;
the ground-truth boundary is the middle of the interval in which both agents
are still.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .skeleton import UPPER_BODY_JOINTS, dof_names
from .types import MISSING_FIRST, MISSING_LAST, InteractionDataset, Recording, Segment
from .vocabulary import (
    INITIATION_SEGMENT,
    INTERACTION_NAMES,
    MAIN_SEGMENT,
    RETURN_SEGMENT,
    SEGMENT_CYCLIC,
    SEGMENT_NAMES,
)

__all__ = [
    "generate_synthetic",
    "solve_arm_angles",
    "pose_arm",
    "minimum_jerk",
]

logger = logging.getLogger(__name__)

_J = {name: i for i, name in enumerate(UPPER_BODY_JOINTS)}

# Torso joint offsets from the hips (x forward, y left, z up) for a 1.0 scale body.
_TORSO_OFFSETS = {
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
_WAVE_START = np.array([0.06, -0.10, 0.45])  # wrist above the right shoulder (local, x scale)


@dataclass(frozen=True)
class _Body:
    scale: float
    hip_height: float
    shoulder_width: float
    upper_arm: float
    forearm: float
    hand: float


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress ``10 t^3 - 15 t^4 + 6 t^5`` of ``tau`` clipped to [0, 1] (same shape)."""
    t = np.clip(tau, 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def _rot_z(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _rot_y(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rot_x(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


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
    p = _unit(p)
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


def _draw_body(rng: np.random.Generator) -> _Body:
    s = rng.uniform(0.92, 1.08)
    return _Body(scale=s, hip_height=0.98 * s * rng.uniform(0.98, 1.02),
                 shoulder_width=rng.uniform(0.95, 1.05),
                 upper_arm=0.29 * s * rng.uniform(0.97, 1.03),
                 forearm=0.255 * s * rng.uniform(0.97, 1.03),
                 hand=0.08 * s)


@dataclass
class _Agent:
    """Placement and torso motion of one agent; arrays over the recording's frames."""
    body: _Body
    base: np.ndarray  # (3,) hips on the floor plane
    rot: np.ndarray  # (3, 3) facing direction
    sway: tuple[np.ndarray, np.ndarray]  # (T,) roll and yaw sway angles
    torso: np.ndarray | None = None  # (T, 3, 3) torso rotation about the hips, set once the lean is known

    def local_offset(self, joint: str) -> np.ndarray:
        o = np.array(_TORSO_OFFSETS[joint]) * self.body.scale
        if joint.endswith("Arm"):
            o[1] *= self.body.shoulder_width
        return o

    def torso_points(self) -> np.ndarray:
        """World positions of the torso joints: ``(T, 11, 3)`` in ``_TORSO_OFFSETS`` order."""
        offs = np.stack([self.local_offset(j) for j in _TORSO_OFFSETS])  # (11, 3)
        hips = np.array([0.0, 0.0, self.body.hip_height])
        local = hips + np.einsum("tij,kj->tki", self.torso, offs)
        return self.base + local @ self.rot.T

    def rest_shoulder(self, side: str) -> np.ndarray:
        hips = np.array([0.0, 0.0, self.body.hip_height])
        return self.base + self.rot @ (hips + self.local_offset(f"{side}Arm"))

    def to_world(self, local_vec: np.ndarray) -> np.ndarray:
        return self.rot @ local_vec

    def rest_wrist(self, side: str) -> np.ndarray:
        out = -1.0 if side == "Right" else 1.0
        reach = self.body.upper_arm + self.body.forearm
        hang = np.array([0.03, 0.04 * out, -0.96 * reach])
        return self.rest_shoulder(side) + self.to_world(hang)

    def pole(self, side: str) -> np.ndarray:
        p = _POLE_LOCAL.copy()
        p[1] *= -1.0 if side == "Right" else 1.0
        return self.to_world(p)


def _point_to_point(t: np.ndarray, t0: float, t1: float, a: np.ndarray, b: np.ndarray,
                    bulge: np.ndarray) -> np.ndarray:
    s = minimum_jerk((t - t0) / max(t1 - t0, 1e-9))[:, None]
    return a + (b - a) * s + bulge * np.sin(np.pi * s)


def _phase_of_time(t: np.ndarray, cycles: list[tuple[float, float, float, float]], phi_start: float) -> np.ndarray:
    """Main-movement phase at times ``t``: min-jerk within each cycle, held in pauses."""
    phi = np.full(t.shape, phi_start)
    for t0, t1, pa, pb in cycles:
        m = t >= t0
        phi[m] = pa + (pb - pa) * minimum_jerk((t[m] - t0) / (t1 - t0))
    return phi


def _simulate(rng: np.random.Generator, label: int, leader_body: _Body, follower_body: _Body,
              fps: float, noise_std: float, incomplete_prob: float):
    """One recording: observed ``(T, 45)``, controlled ``(T, 45)`` and its segments."""
    interaction = INTERACTION_NAMES[label]
    main = MAIN_SEGMENT[interaction]
    cyclic = SEGMENT_CYCLIC[SEGMENT_NAMES.index(main)]
    speed = rng.uniform(0.8, 1.25)

    # --- timeline of the leading agent (seconds) ---
    t_init0 = rng.uniform(0.3, 0.9)
    t_init1 = t_init0 + rng.uniform(0.9, 1.3) / speed
    t_main0 = t_init1 + rng.uniform(0.3, 0.6)
    lag_main = {"wave": rng.uniform(0.0, 0.04), "handshake": 0.0,
                "rocket": rng.uniform(0.0, 0.05), "parachute": rng.uniform(0.0, 0.05)}[interaction]
    cycles: list[tuple[float, float, float, float]] = []
    missing: list[str | None] = []
    if cyclic:
        n_rep = int(rng.integers(1, 5))
        period = {"wave": 1.0, "shake": 0.85, "parachute": 1.1}[main] * rng.uniform(0.85, 1.15) / speed
        miss_first = rng.random() < incomplete_prob
        miss_last = rng.random() < incomplete_prob and not (n_rep == 1 and miss_first)
        t, phi = t_main0, (0.5 if miss_first else 0.0)
        phi_start = phi
        for k in range(n_rep):
            half_first = miss_first and k == 0
            half_last = miss_last and k == n_rep - 1
            span = 1.0 - 0.5 * half_first - 0.5 * half_last
            dur = period * (0.5 + 0.5 * span) * rng.uniform(0.93, 1.07)
            cycles.append((t, t + dur, phi, phi + span))
            missing.append(MISSING_FIRST if half_first else MISSING_LAST if half_last else None)
            phi += span
            t += dur
            if k < n_rep - 1:
                t += rng.uniform(0.2, 0.35) + lag_main  # dwell between repetitions
        phi_end = phi
    else:
        dur = rng.uniform(0.8, 1.2) / speed
        cycles.append((t_main0, t_main0 + dur, 0.0, 1.0))
        missing.append(None)
        phi_start, phi_end = 0.0, 1.0
    t_main1 = cycles[-1][1]
    t_ret0 = t_main1 + lag_main + rng.uniform(0.3, 0.6)
    dur_ret = rng.uniform(0.9, 1.3) / speed
    lag_init = rng.uniform(0.1, 0.3)
    lag_ret = rng.uniform(0.0, 0.15)
    t_end = t_ret0 + lag_ret + dur_ret * 1.1 + rng.uniform(0.4, 0.9)

    n_steps = int(round(t_end * fps))
    t = np.arange(n_steps) / fps

    # --- placement: ~1 m apart, facing each other, small position/heading jitter ---
    dist = rng.uniform(0.85, 1.05)
    agents = []
    for body, x0, yaw0 in ((leader_body, 0.0, 0.0), (follower_body, dist, np.pi)):
        base = np.array([x0 + rng.uniform(-0.08, 0.08), rng.uniform(-0.10, 0.10), 0.0])
        yaw = yaw0 + np.deg2rad(rng.uniform(-4.0, 4.0))
        amp = np.deg2rad(rng.uniform(0.2, 0.5, size=2))
        freq = rng.uniform(0.1, 0.3, size=2)
        ph = rng.uniform(0, 2 * np.pi, size=2)
        roll = amp[0] * np.sin(2 * np.pi * freq[0] * t + ph[0])
        sway_yaw = amp[1] * np.sin(2 * np.pi * freq[1] * t + ph[1])
        agents.append(_Agent(body=body, base=base, rot=_rot_z(np.array(yaw)), sway=(roll, sway_yaw)))

    # --- main-movement path: displacement D(phi) in world coordinates ---
    leader, follower = agents
    lead_fwd = leader.to_world(np.array([1.0, 0.0, 0.0]))
    fol_fwd = follower.to_world(np.array([1.0, 0.0, 0.0]))
    left = leader.to_world(np.array([0.0, 1.0, 0.0]))  # the leader's left
    up = np.array([0.0, 0.0, 1.0])
    sh_l, sh_f = leader.rest_shoulder("Right"), follower.rest_shoulder("Right")
    mean_shoulder_z = 0.5 * (sh_l[2] + sh_f[2])
    if interaction == "wave":
        start_l = sh_l + leader.to_world(_WAVE_START * leader.body.scale)
        wf = _WAVE_START * np.array([1.0, -0.8, 1.0])  # mirrored: the follower starts across its head
        start_f = sh_f + follower.to_world(wf * follower.body.scale)
        primary = rng.uniform(0.15, 0.27) * left
        secondary = rng.uniform(0.02, 0.04) * up
        drift = np.zeros(3)
    else:
        meet = 0.5 * (leader.base + follower.base)
        meet[1] += rng.uniform(-0.03, 0.03)
        meet[2] = mean_shoulder_z - rng.uniform(0.22, 0.38)
        gap = 0.0 if interaction == "handshake" else rng.uniform(0.05, 0.08)
        start_l = meet + 0.5 * gap * up - leader.body.hand * lead_fwd
        start_f = meet - 0.5 * gap * up - follower.body.hand * fol_fwd
        if interaction == "handshake":
            primary = rng.uniform(0.05, 0.10) * up
            secondary = rng.uniform(0.02, 0.04) * lead_fwd
            drift = np.zeros(3)
        elif interaction == "parachute":
            primary = rng.uniform(0.10, 0.20) * left
            secondary = np.zeros(3)
            drop = meet[2] - (0.5 * (leader.body.hip_height + follower.body.hip_height) + rng.uniform(0.05, 0.12))
            drift = -drop * up
        else:  # rocket: one upward movement to about shoulder height
            primary = np.zeros(3)
            secondary = rng.uniform(0.0, 0.03) * lead_fwd
            drift = (mean_shoulder_z + rng.uniform(-0.02, 0.05) - meet[2]) * up

    def displacement(phi: np.ndarray) -> np.ndarray:
        if cyclic:
            u = (phi - phi_start) / (phi_end - phi_start)
            d = (primary * (0.5 * (1 - np.cos(2 * np.pi * phi)))[:, None]
                 + secondary * np.sin(2 * np.pi * phi)[:, None] + drift * u[:, None])
        else:
            d = drift * phi[:, None] + secondary * np.sin(np.pi * phi)[:, None]
        return d

    d0 = displacement(np.array([phi_start]))[0]
    d1 = displacement(np.array([phi_end]))[0]

    # --- wrist paths per agent: rest -> initiation -> main -> return -> rest ---
    lean_max = np.deg2rad(rng.uniform(0.0, 2.0) if interaction == "wave" else rng.uniform(2.0, 7.0))
    wrists = []
    for k, (agent, start) in enumerate(((leader, start_l), (follower, start_f))):
        lag_i, lag_m, lag_r = (0.0, 0.0, 0.0) if k == 0 else (lag_init, lag_main, lag_ret)
        rest = agent.rest_wrist("Right")
        phi = _phase_of_time(t - lag_m, cycles, phi_start)
        w = start + displacement(phi) - d0
        p_start, p_end = start, start + d1 - d0
        ti0, ti1 = t_init0 + lag_i, t_init1
        tr0, tr1 = t_ret0 + lag_r, t_ret0 + lag_r + dur_ret * (1.0 if k == 0 else rng.uniform(0.95, 1.1))
        bulge_i = 0.06 * (lead_fwd if k == 0 else fol_fwd) + 0.03 * up
        m = t < ti1
        w[m] = _point_to_point(t[m], ti0, ti1, rest, p_start, bulge_i)
        m = t >= tr0
        w[m] = _point_to_point(t[m], tr0, tr1, p_end, rest, 0.5 * bulge_i)
        wrists.append(w)
        lean = lean_max * (minimum_jerk((t - ti0) / (ti1 - ti0)) - minimum_jerk((t - tr0) / (tr1 - tr0)))
        roll, sway_yaw = agent.sway
        agent.torso = _rot_z(sway_yaw) @ _rot_y(lean) @ _rot_x(roll)

    # --- pose both agents ---
    out = []
    for agent, wrist in zip(agents, wrists):
        pts = np.empty((n_steps, len(UPPER_BODY_JOINTS), 3))
        torso = agent.torso_points()
        for i, j in enumerate(_TORSO_OFFSETS):
            pts[:, _J[j]] = torso[:, i]
        body = agent.body
        for side, target in (("Right", wrist), ("Left", None)):
            shoulder = pts[:, _J[f"{side}Arm"]]
            if target is None:
                target = np.broadcast_to(agent.rest_wrist(side), shoulder.shape)
            angles = solve_arm_angles(shoulder, target, body.upper_arm, body.forearm, agent.pole(side))
            elbow, wr = pose_arm(shoulder, angles, body.upper_arm, body.forearm)
            pts[:, _J[f"{side}ForeArm"]] = elbow
            pts[:, _J[f"{side}Hand"]] = wr
        flat = pts.reshape(n_steps, -1)
        out.append(flat + rng.normal(0.0, noise_std, size=flat.shape))

    # --- ground-truth segments: boundaries in the middle of the both-still intervals ---
    bounds = [0.5 * (t_init1 + t_main0)]
    for (_, c1, _, _), (c0n, _, _, _) in zip(cycles[:-1], cycles[1:]):
        bounds.append(0.5 * (c1 + lag_main + c0n))
    bounds.append(0.5 * (t_main1 + lag_main + t_ret0))
    frames = [0] + [int(round(b * fps)) for b in bounds] + [n_steps]
    labels = ([SEGMENT_NAMES.index(INITIATION_SEGMENT[interaction])]
              + [SEGMENT_NAMES.index(main)] * len(cycles) + [SEGMENT_NAMES.index(RETURN_SEGMENT)])
    miss = [None] + missing + [None]
    segments = tuple(Segment(start=a, stop=b, label=lab, complete=m is None, missing=m)
                     for a, b, lab, m in zip(frames[:-1], frames[1:], labels, miss))
    return out[0], out[1], segments


def generate_synthetic(seed: int = 0, n_recordings: int = 192, *, fps: float = 40.0, n_pairs: int = 8,
                       noise_std: float = 0.0015, incomplete_prob: float = 0.25) -> InteractionDataset:
    """Generate the synthetic human-human interaction set.

    seed: run seed; recording ``i`` draws from ``SeedSequence(seed).spawn``'s
    child ``i + 1`` (child 0 draws the subjects), so the first k recordings do
    not depend on ``n_recordings`` and the same seed gives the same bytes.
    n_recordings: interactions, labels cycling through the 4 classes (balanced).
    fps: frame rate (native 40 Hz). n_pairs: subject pairs (``Recording.group``).
    noise_std: sensor noise (metres). incomplete_prob: chance that the first
    (and, separately, the last) repetition of a cyclic movement misses a half cycle.

    Returns an ``InteractionDataset``: observed/controlled ``(T_i, 45)`` each,
    7 segment classes with ground-truth ``Segment``s.
    """
    for name, value, low in (("n_recordings", n_recordings, 1), ("n_pairs", n_pairs, 1)):
        if int(value) != value or value < low:
            raise ValueError(f"generate_synthetic: {name} must be an integer >= {low}, got {value!r}")
    if not fps > 0:
        raise ValueError(f"generate_synthetic: fps must be positive, got {fps!r}")
    if not 0.0 <= incomplete_prob <= 1.0:
        raise ValueError(f"generate_synthetic: incomplete_prob must lie in [0, 1], got {incomplete_prob!r}")
    if not noise_std >= 0.0:
        raise ValueError(f"generate_synthetic: noise_std must be >= 0, got {noise_std!r}")
    children = np.random.SeedSequence(int(seed)).spawn(int(n_recordings) + 1)
    subject_rng = np.random.default_rng(children[0])
    bodies = [_draw_body(subject_rng) for _ in range(2 * int(n_pairs))]
    recordings = []
    for i in range(int(n_recordings)):
        label = i % len(INTERACTION_NAMES)
        pair = (i // len(INTERACTION_NAMES)) % int(n_pairs)
        rng = np.random.default_rng(children[i + 1])
        obs, ctrl, segs = _simulate(rng, label, bodies[2 * pair], bodies[2 * pair + 1],
                                    float(fps), float(noise_std), float(incomplete_prob))
        recordings.append(Recording(observed=obs, controlled=ctrl, label=label, segments=segs,
                                    group=pair, name=f"synthetic_{i:04d}_{INTERACTION_NAMES[label]}"))
    names = dof_names()
    logger.debug("generated %d synthetic recordings (seed %d)", n_recordings, seed)
    return InteractionDataset(
        recordings=tuple(recordings), label_names=INTERACTION_NAMES, fps=float(fps),
        segment_names=SEGMENT_NAMES, segment_cyclic=SEGMENT_CYCLIC, dof_names=names + names,
        source="synthetic",
        meta={"seed": int(seed), "n_pairs": int(n_pairs), "noise_std": float(noise_std),
              "incomplete_prob": float(incomplete_prob)},
    )
