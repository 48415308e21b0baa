"""Seeded synthetic two-person interactions shaped like real motion capture.

Two people stand about 1 m apart facing each other (the observed, leading
agent at the origin facing +x; the controlled, following agent facing -x),
each the 15-joint Rokoko upper body (``synthetic_body.py``). The generator
designs the wrist paths and poses the arms by inverse kinematics.

An interaction is ``initiate -> n x main movement -> return`` (thesis 4.1):
wave = raise, 5-9 waves, return; handshake = reach, 4-7 shakes, return;
rocket = reach, one rise over 1.5-2.5 s to above the shoulder with a dip on
the way (the fists bounce, as in NuiSI), return;
parachute = a higher reach, 3-5 lateral swings while both hands descend,
return. The cycles are continuous: each is one segment whose phase follows a
minimum-jerk profile (the hands stop only at its turning point), with
per-cycle amplitude (CV 0.25) and period (CV 0.15) jitter; the first may miss
its first half cycle and the last its second half. Short pauses (both agents
still) separate initiation, main movement and return; the ground-truth
boundary is the middle of each pause, or the cycle's turning point.

How a person moves (tempo, amplitude, reach and wave heights) is drawn per
subject, so recordings of one subject resemble each other; the wave is held
anywhere from just above the shoulder (as in NuiSI) to above the head (as the
thesis describes). Secondary motion: the torso sways 1-3 deg and leans into
the reach, the left arm moves a few cm with the right, and the wrists tremble (3-6 Hz,
3-6 mm: real hands are never quite still; the 5 Hz segmentation input is
low-passed below that band, so ZCV still finds the turning points). Sensors: correlated
jitter and a slow drift (``artifacts=True`` adds tracking glitches and
bone-length jitter as camera-based trackers have).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt

from .skeleton import dof_names
from .synthetic_body import (Agent, Body, add_sensor_noise, add_tracking_artifacts, draw_body, minimum_jerk,
                             pose_agent, pose_arm, rot_x, rot_y, rot_z, solve_arm_angles)
from .types import MISSING_FIRST, MISSING_LAST, InteractionDataset, Recording, Segment
from .vocabulary import (INITIATION_SEGMENT, INTERACTION_NAMES, MAIN_SEGMENT, RETURN_SEGMENT, SEGMENT_CYCLIC,
                         SEGMENT_NAMES)

__all__ = ["generate_synthetic", "solve_arm_angles", "pose_arm", "minimum_jerk"]

logger = logging.getLogger(__name__)

_N_CYCLES = {"wave": (5, 9), "shake": (4, 7), "parachute": (3, 5)}
_PERIOD = {"wave": 1.3, "shake": 1.05, "parachute": 1.5}  # seconds per cycle at speed 1
_AMPLITUDE = {"wave": 0.23, "shake": 0.24, "parachute": 0.27}  # peak to peak (m) at amplitude 1
_AMPLITUDE_CV, _PERIOD_CV = 0.25, 0.15
_TREMOR_M, _TREMOR_HZ = (0.003, 0.006), (3.0, 6.0)  # wrist tremor: std (m) per recording, band (Hz)
_ROCKET_BOUNCE = (1.2, 2.0)
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class _Style:
    """How one subject moves: tempo, amplitude scale, reach-height offset (m), wave posture (m)."""

    speed: float
    amplitude: float
    height: float
    wave_height: float
    wave_reach: float  # shoulder-to-wrist distance while waving, share of the arm's length
    wave_out: float


def _draw_style(rng: np.random.Generator) -> _Style:
    return _Style(speed=rng.uniform(0.85, 1.2), amplitude=rng.uniform(0.75, 1.3), height=rng.uniform(-0.06, 0.06),
                  wave_height=rng.uniform(0.05, 0.45), wave_reach=rng.uniform(0.72, 0.88),
                  wave_out=rng.uniform(0.0, 0.12))


@dataclass(frozen=True)
class _Timeline:
    """The leader's schedule (s): initiation, main segments ``(t0, t1, phi0, phi1)``, return; follower lags."""

    init: tuple[float, float]
    cycles: list
    missing: list
    amps: np.ndarray  # (n_cycles,) amplitude factor per main segment
    ret: tuple[float, float]  # start, duration
    lags: tuple[float, float, float]  # follower lag at initiation, main movement, return
    end: float

    @property
    def phi_span(self) -> tuple[float, float]:
        return self.cycles[0][2], self.cycles[-1][3]


def _draw_cycles(rng: np.random.Generator, main: str, speed: float, t0: float, incomplete_prob: float):
    """Main segments from ``t0``: cycles ``[(t0, t1, phi0, phi1)]``, missing halves, amplitude factors."""
    if main not in _N_CYCLES:  # rocket: one rise
        dur = rng.uniform(1.5, 2.5) / np.sqrt(speed)
        return [(t0, t0 + dur, 0.0, 1.0)], [None], np.ones(1)
    lo, hi = _N_CYCLES[main]
    n_rep = int(rng.integers(lo, hi + 1))
    period = _PERIOD[main] * rng.uniform(0.9, 1.1) / speed
    miss_first, miss_last = rng.random(2) < incomplete_prob
    durations = period * np.clip(1.0 + _PERIOD_CV * rng.standard_normal(n_rep), 0.55, 1.6)
    amps = np.clip(1.0 + _AMPLITUDE_CV * rng.standard_normal(n_rep), 0.45, 1.6)
    cycles, missing, t, phi = [], [], t0, (0.5 if miss_first else 0.0)
    for k in range(n_rep):
        half_first, half_last = miss_first and k == 0, miss_last and k == n_rep - 1
        span = 1.0 - 0.5 * half_first - 0.5 * half_last
        dur = durations[k] * (0.5 + 0.5 * span)
        cycles.append((t, t + dur, phi, phi + span))
        missing.append(MISSING_FIRST if half_first else MISSING_LAST if half_last else None)
        phi, t = phi + span, t + dur
    return cycles, missing, amps


def _draw_timeline(rng: np.random.Generator, interaction: str, style: _Style, incomplete_prob: float) -> _Timeline:
    speed = style.speed * rng.uniform(0.93, 1.07)
    t_init0 = rng.uniform(0.3, 0.9)
    t_init1 = t_init0 + rng.uniform(0.9, 1.3) / speed
    t_main0 = t_init1 + rng.uniform(0.15, 0.4)
    cycles, missing, amps = _draw_cycles(rng, MAIN_SEGMENT[interaction], speed, t_main0, incomplete_prob)
    lag_main = {"wave": rng.uniform(0.0, 0.04), "handshake": 0.0,
                "rocket": rng.uniform(0.0, 0.05), "parachute": rng.uniform(0.0, 0.04)}[interaction]
    t_ret0 = cycles[-1][1] + lag_main + rng.uniform(0.15, 0.4)
    dur_ret = rng.uniform(0.9, 1.3) / speed
    lags = (rng.uniform(0.1, 0.3), lag_main, rng.uniform(0.0, 0.15))
    end = t_ret0 + lags[2] + dur_ret * 1.1 + rng.uniform(0.4, 0.9)
    return _Timeline(init=(t_init0, t_init1), cycles=cycles, missing=missing, amps=amps,
                     ret=(t_ret0, dur_ret), lags=lags, end=end)


def _phase_of_time(t: np.ndarray, cycles: list) -> np.ndarray:
    """Main-movement phase at times ``t`` ``(T,)``: minimum jerk within each cycle, held outside.

    The hands turn without pausing, but slow down into each turning point
    enough that zero-crossing-velocity segmentation at 5 Hz finds it.
    """
    phi = np.full(t.shape, cycles[0][2])
    for t0, t1, pa, pb in cycles:
        m = t >= t0
        phi[m] = pa + (pb - pa) * minimum_jerk((t[m] - t0) / (t1 - t0))
    return phi



@dataclass(frozen=True)
class _Path:
    """Main movement in world coordinates: start wrist of each agent, cyclic axes and net drift (m)."""

    start: tuple[np.ndarray, np.ndarray]
    primary: np.ndarray
    secondary: np.ndarray
    drift: np.ndarray
    bulge: float = 0.06  # forward arc (m) of the initiation (half of it on the return)
    bounce: float = 0.0  # rocket: depth of the dip on the way up (> 1: the fists move down for a moment)


def _design_path(rng: np.random.Generator, interaction: str, agents: tuple[Agent, Agent], styles,
                 main_seconds: float) -> _Path:
    leader, follower = agents
    fwd = [a.to_world(np.array([1.0, 0.0, 0.0])) for a in agents]
    left = fwd[0][[1, 0, 2]] * np.array([-1.0, 1.0, 0.0])  # the leader's left (horizontal)
    shoulders = [a.rest_shoulder("Right") for a in agents]
    amp = styles[0].amplitude * rng.uniform(0.9, 1.1)
    if interaction == "wave":
        p = _AMPLITUDE["wave"] * amp
        starts = []
        for agent, sh, st, side in ((leader, shoulders[0], styles[0], -1.0), (follower, shoulders[1], styles[1], 1.0)):
            height, out = st.wave_height * agent.body.scale, st.wave_out * agent.body.scale
            reach = st.wave_reach * (agent.body.upper_arm + agent.body.forearm)
            forward = np.sqrt(max(reach ** 2 - height ** 2 - out ** 2, 0.01))
            starts.append(sh + agent.to_world(np.array([forward, side * 0.5 * p - out, height])))
        return _Path(tuple(starts), p * left, rng.uniform(0.02, 0.05) * _UP, np.zeros(3), bulge=0.16)
    meet = 0.5 * (leader.base + follower.base)
    meet[1] += rng.uniform(-0.03, 0.03)
    shoulder_z = 0.5 * (shoulders[0][2] + shoulders[1][2])
    below = rng.uniform(0.05, 0.18) if interaction == "parachute" else rng.uniform(0.22, 0.34)
    meet[2] = shoulder_z - below + styles[0].height + rng.uniform(-0.03, 0.03)
    gap = 0.0 if interaction == "handshake" else rng.uniform(0.05, 0.08)
    if interaction == "handshake":
        primary, secondary, drift = _AMPLITUDE["shake"] * amp * _UP, rng.uniform(0.02, 0.04) * fwd[0], np.zeros(3)
    elif interaction == "parachute":
        primary, secondary = _AMPLITUDE["parachute"] * amp * left, rng.uniform(0.02, 0.04) * fwd[0]
        drift = -min(rng.uniform(0.04, 0.10) * main_seconds, 0.35) * _UP
    else:  # rocket: one rise to above the shoulder
        primary, secondary = np.zeros(3), rng.uniform(0.0, 0.04) * fwd[0]
        drift = (shoulder_z + rng.uniform(0.0, 0.12) - meet[2]) * _UP
    centre = meet - 0.5 * primary
    starts = (centre + 0.5 * gap * _UP - leader.body.hand * fwd[0],
              centre - 0.5 * gap * _UP - follower.body.hand * fwd[1])
    bounce = rng.uniform(*_ROCKET_BOUNCE) if interaction == "rocket" else 0.0
    return _Path(starts, primary, secondary, drift, bounce=bounce)


def _loop(phi: np.ndarray) -> np.ndarray:
    """Secondary (loop) shape over a cycle: zero with zero slope at the turning point, peak about 1."""
    x = 2.0 * np.pi * phi
    return (np.sin(x) - 0.5 * np.sin(2.0 * x)) / 1.3


def _displacement(path: _Path, tl: _Timeline, phi: np.ndarray) -> np.ndarray:
    """Main-movement displacement ``(T, 3)`` at phases ``phi`` ``(T,)``."""
    if len(tl.cycles) == 1 and not path.primary.any():  # rocket
        # the fists dip once on the way up (NuiSI's rockets bounce: about two peaks along the rise)
        rise = phi + path.bounce * np.sin(2.0 * np.pi * phi) / (2.0 * np.pi)
        return path.drift * rise[:, None] + path.secondary * np.sin(np.pi * phi)[:, None]
    a0, a1 = tl.phi_span
    k = np.clip(np.floor(phi).astype(int), 0, len(tl.amps) - 1)
    amp = tl.amps[k][:, None]
    return (amp * (path.primary * (0.5 * (1.0 - np.cos(2.0 * np.pi * phi)))[:, None]
                   + path.secondary * _loop(phi)[:, None])
            + path.drift * ((phi - a0) / (a1 - a0))[:, None])


def _tremor(rng: np.random.Generator, n_steps: int, fps: float) -> np.ndarray:
    """Wrist tremor ``(n_steps, 3)``: band-passed (3-6 Hz) noise, std drawn from ``_TREMOR_M`` (m).

    Real hands are never quite still (NuiSI: still 5-13 % of the active phase,
    27-34 % of the velocity power above 3 Hz); the 5 Hz segmentation input is
    low-passed below 2.5 Hz, so the tremor does not hide the turning points from ZCV.
    """
    lo, hi = _TREMOR_HZ
    sos = butter(2, [lo / (0.5 * fps), min(hi / (0.5 * fps), 0.95)], btype="bandpass", output="sos")
    w = sosfiltfilt(sos, rng.standard_normal((n_steps, 3)), axis=0) if n_steps > 15 else np.zeros((n_steps, 3))
    return rng.uniform(*_TREMOR_M) * w / max(float(w.std()), 1e-12)


def _point_to_point(t: np.ndarray, t0: float, t1: float, a: np.ndarray, b: np.ndarray,
                    bulge: np.ndarray) -> np.ndarray:
    s = minimum_jerk((t - t0) / max(t1 - t0, 1e-9))[:, None]
    return a + (b - a) * s + bulge * np.sin(np.pi * s)


def _move_agent(rng: np.random.Generator, k: int, agent: Agent, path: _Path, tl: _Timeline,
                t: np.ndarray, lean_max: float) -> np.ndarray:
    """One agent's joints ``(T, 15, 3)``: right wrist rest -> main -> rest, lean, sway, left arm."""
    lag_i, lag_m, lag_r = (0.0, 0.0, 0.0) if k == 0 else tl.lags
    phi_start, phi_end = tl.phi_span
    d0, d1 = _displacement(path, tl, np.array([phi_start, phi_end]))
    rest = agent.rest_wrist("Right")
    wrist = path.start[k] + _displacement(path, tl, _phase_of_time(t - lag_m, tl.cycles)) - d0
    ti0, ti1 = tl.init[0] + lag_i, tl.init[1]
    tr0 = tl.ret[0] + lag_r
    tr1 = tr0 + tl.ret[1] * (1.0 if k == 0 else rng.uniform(0.95, 1.1))
    bulge = path.bulge * agent.to_world(np.array([1.0, 0.0, 0.0])) + 0.03 * _UP
    m = t < ti1
    wrist[m] = _point_to_point(t[m], ti0, ti1, rest, path.start[k], bulge)
    m = t >= tr0
    wrist[m] = _point_to_point(t[m], tr0, tr1, path.start[k] + d1 - d0, rest, 0.5 * bulge)
    envelope = minimum_jerk((t - ti0) / (ti1 - ti0)) - minimum_jerk((t - tr0) / (tr1 - tr0))
    wrist = wrist + _tremor(rng, t.size, 1.0 / (t[1] - t[0]))
    amp = np.deg2rad(rng.uniform(1.0, 3.0, size=2))
    freq = rng.uniform(0.03, 0.1, size=2)
    ph = rng.uniform(0, 2 * np.pi, size=2)
    roll, yaw = (amp[:, None] * np.sin(2 * np.pi * freq[:, None] * t + ph[:, None]))
    torso = rot_z(yaw) @ rot_y(lean_max * envelope) @ rot_x(roll)
    lift = agent.to_world(np.array([rng.uniform(0.02, 0.08), rng.uniform(-0.03, 0.03), rng.uniform(0.0, 0.06)]))
    left = (agent.rest_wrist("Left") + envelope[:, None] * lift
            + rng.uniform(0.05, 0.12) * (wrist - rest))
    return pose_agent(agent, torso, {"Right": wrist, "Left": left})


def _place_agents(rng: np.random.Generator, bodies: tuple[Body, Body]) -> tuple[Agent, Agent]:
    """About 1 m apart, facing each other, small position and heading jitter."""
    dist = rng.uniform(0.85, 1.05)
    agents = []
    for body, x0, yaw0 in ((bodies[0], 0.0, 0.0), (bodies[1], dist, np.pi)):
        base = np.array([x0 + rng.uniform(-0.08, 0.08), rng.uniform(-0.10, 0.10), 0.0])
        agents.append(Agent(body=body, base=base, rot=rot_z(yaw0 + np.deg2rad(rng.uniform(-4.0, 4.0)))))
    return agents[0], agents[1]


def _ground_truth(tl: _Timeline, interaction: str, fps: float, n_steps: int) -> tuple[Segment, ...]:
    """Segments: boundaries in the middle of the both-still pauses and at the cycles' turning points."""
    lag = tl.lags[1]
    bounds = [0.5 * (tl.init[1] + tl.cycles[0][0])]
    bounds += [c[1] + 0.5 * lag for c in tl.cycles[:-1]]
    bounds.append(0.5 * (tl.cycles[-1][1] + lag + tl.ret[0]))
    frames = [0] + [int(round(b * fps)) for b in bounds] + [n_steps]
    main = SEGMENT_NAMES.index(MAIN_SEGMENT[interaction])
    labels = ([SEGMENT_NAMES.index(INITIATION_SEGMENT[interaction])] + [main] * len(tl.cycles)
              + [SEGMENT_NAMES.index(RETURN_SEGMENT)])
    miss = [None] + list(tl.missing) + [None]
    return tuple(Segment(start=a, stop=b, label=lab, complete=m is None, missing=m)
                 for a, b, lab, m in zip(frames[:-1], frames[1:], labels, miss))


def _simulate(rng: np.random.Generator, label: int, bodies: tuple[Body, Body], styles: tuple[_Style, _Style],
              fps: float, noise_std: float, incomplete_prob: float, artifact_rng: np.random.Generator | None):
    """One recording: observed ``(T, 45)``, controlled ``(T, 45)`` and its segments."""
    interaction = INTERACTION_NAMES[label]
    tl = _draw_timeline(rng, interaction, styles[0], incomplete_prob)
    n_steps = int(round(tl.end * fps))
    t = np.arange(n_steps) / fps
    agents = _place_agents(rng, bodies)
    path = _design_path(rng, interaction, agents, styles, tl.cycles[-1][1] - tl.cycles[0][0])
    lean_max = np.deg2rad(rng.uniform(0.0, 2.0) if interaction == "wave" else rng.uniform(2.0, 7.0))
    out = []
    for k, agent in enumerate(agents):
        pts = _move_agent(rng, k, agent, path, tl, t, lean_max)
        pts = add_sensor_noise(rng, pts, noise_std, fps)
        if artifact_rng is not None:
            pts = add_tracking_artifacts(artifact_rng, pts, fps)
        out.append(pts.reshape(n_steps, -1))
    return out[0], out[1], _ground_truth(tl, interaction, fps, n_steps)


def generate_synthetic(seed: int = 0, n_recordings: int = 192, *, fps: float = 40.0, n_pairs: int = 8,
                       noise_std: float = 0.0015, incomplete_prob: float = 0.25,
                       artifacts: bool = False) -> InteractionDataset:
    """Generate the synthetic human-human interaction set.

    seed: run seed; recording ``i`` draws from ``SeedSequence(seed).spawn``'s
    child ``i + 1`` (child 0 draws the subjects: bodies and movement styles),
    so the first k recordings do not depend on ``n_recordings`` and the same
    seed gives the same bytes. n_recordings: interactions, labels cycling
    through the 4 classes (balanced). fps: frame rate (native 40 Hz).
    n_pairs: subject pairs (``Recording.group``). noise_std: sensor jitter on
    the torso (metres; up to twice that at the hands). incomplete_prob: chance
    that the first (and, separately, the last) repetition of a cyclic movement
    misses a half cycle. artifacts: add tracking glitches and bone-length
    jitter (from a separate stream: the rest of each recording is unchanged).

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
    if not isinstance(artifacts, (bool, np.bool_)):
        raise ValueError(f"generate_synthetic: artifacts must be true or false, got {artifacts!r}")
    children = np.random.SeedSequence(int(seed)).spawn(int(n_recordings) + 1)
    subject_rng = np.random.default_rng(children[0])
    subjects = [(draw_body(subject_rng), _draw_style(subject_rng)) for _ in range(2 * int(n_pairs))]
    recordings = []
    for i in range(int(n_recordings)):
        label = i % len(INTERACTION_NAMES)
        pair = (i // len(INTERACTION_NAMES)) % int(n_pairs)
        (b0, s0), (b1, s1) = subjects[2 * pair], subjects[2 * pair + 1]
        rng = np.random.default_rng(children[i + 1])
        art = np.random.default_rng(children[i + 1].spawn(1)[0]) if artifacts else None
        obs, ctrl, segs = _simulate(rng, label, (b0, b1), (s0, s1), float(fps), float(noise_std),
                                    float(incomplete_prob), art)
        recordings.append(Recording(observed=obs, controlled=ctrl, label=label, segments=segs,
                                    group=pair, name=f"synthetic_{i:04d}_{INTERACTION_NAMES[label]}"))
    names = dof_names()
    logger.debug("generated %d synthetic recordings (seed %d)", n_recordings, seed)
    return InteractionDataset(
        recordings=tuple(recordings), label_names=INTERACTION_NAMES, fps=float(fps),
        segment_names=SEGMENT_NAMES, segment_cyclic=SEGMENT_CYCLIC, dof_names=names + names,
        source="synthetic",
        meta={"seed": int(seed), "n_pairs": int(n_pairs), "noise_std": float(noise_std),
              "incomplete_prob": float(incomplete_prob), "artifacts": bool(artifacts)},
    )
