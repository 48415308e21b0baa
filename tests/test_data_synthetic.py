import numpy as np
import pytest

from regen_bench.data import (INTERACTION_NAMES, SEGMENT_NAMES, dof_names, generate_synthetic, joint_names,
                              skeleton_edges)
from regen_bench.data.synthetic import pose_arm, solve_arm_angles

from _data_helpers import synthetic


def test_default_set_shapes_and_balance():
    ds = synthetic()
    assert len(ds.recordings) == 192 and ds.fps == 40.0
    assert ds.observed_dims == 45 and ds.controlled_dims == 45
    assert ds.label_names == INTERACTION_NAMES and ds.segment_names == SEGMENT_NAMES
    assert np.bincount([r.label for r in ds.recordings]).tolist() == [48] * 4
    assert len(ds.dof_names) == 90 and ds.dof_names[:3] == ("Hips_x", "Hips_y", "Hips_z")
    for r in ds.recordings:
        assert r.observed.shape == r.controlled.shape and r.observed.dtype == np.float64
        assert np.all(np.isfinite(r.observed)) and np.all(np.isfinite(r.controlled))
        assert r.group is not None


def test_generation_is_deterministic():  # its speed: python -m regen_bench.bench datagen
    a = generate_synthetic(seed=3, n_recordings=192)
    b = generate_synthetic(seed=3, n_recordings=16)
    assert a.recordings[5].observed.tobytes() == b.recordings[5].observed.tobytes()
    assert [r.observed.tobytes() for r in a.recordings[:16]] == [r.observed.tobytes() for r in b.recordings]
    assert a.fingerprint() != synthetic().fingerprint()
    assert generate_synthetic(seed=3, n_recordings=16).fingerprint() == b.fingerprint()


def test_artifacts_are_a_separate_stream():
    clean = synthetic(0, 8)
    a = generate_synthetic(seed=0, n_recordings=8, artifacts=True)
    assert a.fingerprint() == generate_synthetic(seed=0, n_recordings=8, artifacts=True).fingerprint()
    assert a.meta["artifacts"] and not clean.meta["artifacts"]
    for r, c in zip(a.recordings, clean.recordings):
        assert r.segments == c.segments and r.observed.shape == c.observed.shape
        d = np.abs(r.observed - c.observed).reshape(r.n_steps, 15, 3).max(axis=(0, 2))
        assert np.all(d[:7] == 0.0) and d[[7, 8, 13, 14]].min() > 0.005  # only the arms: glitches, stretch
    forearm = lambda r: np.linalg.norm(r.observed[:, 39:42] - r.observed[:, 42:45], axis=1)  # noqa: E731
    # bone-length jitter (3 %, about 8 mm) against sensor noise alone (about 3 mm); median over the 8
    ratios = [forearm(r).std() / forearm(c).std() for r, c in zip(a.recordings, clean.recordings)]
    assert np.median(ratios) > 2.0, ratios
    with pytest.raises(ValueError, match="artifacts"):
        generate_synthetic(n_recordings=4, artifacts="yes")


def test_segments_follow_the_interaction_structure():
    ds = synthetic()
    init = {"wave": "raise", "handshake": "reach", "rocket": "reach", "parachute": "reach"}
    main = {"wave": "wave", "handshake": "shake", "rocket": "rocket", "parachute": "parachute"}
    n_incomplete, period_cv = 0, []
    for r in ds.recordings:
        segs = r.segments
        assert segs[0].start == 0 and segs[-1].stop == r.n_steps
        assert all(a.stop == b.start for a, b in zip(segs[:-1], segs[1:]))
        assert all(s.n_steps > 0 for s in segs)
        names = [ds.segment_names[s.label] for s in segs]
        inter = ds.label_names[r.label]
        assert names[0] == init[inter] and names[-1] == "return"
        assert set(names[1:-1]) == {main[inter]}
        n_main = len(names) - 2
        lo, hi = {"wave": (5, 9), "handshake": (4, 7), "rocket": (1, 1), "parachute": (3, 5)}[inter]
        assert lo <= n_main <= hi
        if inter in ("wave", "handshake"):  # per-cycle period jitter (CV about 0.15)
            full = [s.n_steps for s in segs[1:-1] if s.complete]
            period_cv.append(np.std(full) / np.mean(full))
        for s in segs[1:-1]:
            n_incomplete += not s.complete
            if not s.complete:
                assert ds.segment_cyclic[s.label] and s.missing in ("first", "last")
    assert n_incomplete > 10
    assert 0.08 < np.mean(period_cv) < 0.2, np.mean(period_cv)


def test_skeleton_is_rigid_and_hands_meet_in_a_handshake():
    ds = synthetic()
    edges = skeleton_edges()
    assert len(edges) == 14 and len(joint_names()) == 15 and len(dof_names()) == 45
    r = next(r for r in ds.recordings if ds.label_names[r.label] == "handshake")
    pts = r.observed.reshape(r.n_steps, 15, 3)
    lengths = np.stack([np.linalg.norm(pts[:, a] - pts[:, b], axis=1) for a, b in edges], axis=1)
    assert np.all(lengths.std(axis=0) < 0.006)  # only the 1.5-2.4 mm sensor jitter changes bone lengths
    # during the shake both wrists hold hands: about two hand lengths apart
    hands = np.linalg.norm(pts[:, 14] - r.controlled.reshape(r.n_steps, 15, 3)[:, 14], axis=1)
    mid = r.segments[1]
    assert np.all(hands[mid.start + 2: mid.stop - 2] < 0.25)
    assert hands[0] > 0.6
    # people stand about 1 m apart, upright
    assert 0.7 < abs(r.controlled[0, 0] - r.observed[0, 0]) < 1.25
    assert np.all(pts[:, 10, 2] > pts[:, 0, 2])


def _joint(r, name):
    return r.observed[:, 3 * joint_names().index(name): 3 * joint_names().index(name) + 3]


def test_main_movements_posture_and_secondary_motion():
    ds = synthetic()
    by = {n: [r for r in ds.recordings if ds.label_names[r.label] == n] for n in ds.label_names}
    z_main = lambda r, i: _joint(r, "RightHand")[r.segments[i].start, 2]  # noqa: E731
    drop = [z_main(r, 1) - z_main(r, -1) for r in by["parachute"]]  # descends while swinging
    assert np.median(drop) > 0.15 and min(drop) > 0.05
    rise = [z_main(r, -1) - z_main(r, 1) for r in by["rocket"]]
    assert min(rise) > 0.15
    assert all(1.2 < r.segments[1].n_steps / ds.fps < 3.0 for r in by["rocket"])  # rises over 1.5-2.5 s
    # parachute reaches higher than a handshake; the wave is held from just above the shoulder to above the head
    reach = {n: np.median([z_main(r, 1) - _joint(r, "RightArm")[0, 2] for r in by[n]]) for n in ds.label_names}
    assert reach["parachute"] > reach["handshake"] + 0.08
    wave = [np.max(_joint(r, "RightHand")[:, 2] - _joint(r, "RightArm")[:, 2]) for r in by["wave"]]
    assert min(wave) < 0.2 and max(wave) > 0.4
    for r in ds.recordings[:40]:
        left = _joint(r, "LeftHand")
        assert 0.02 < np.linalg.norm(left - left[0], axis=1).max() < 0.25  # the left arm moves a few cm
        spine = _joint(r, "Neck") - _joint(r, "Hips")
        tilt = np.degrees(np.arccos(spine[:, 2] / np.linalg.norm(spine, axis=1)))
        assert 0.5 < np.ptp(tilt) < 12.0  # sway of 1-3 deg plus the lean into a reach


def test_arm_inverse_and_forward_kinematics_agree():
    rng = np.random.default_rng(0)
    shoulder = rng.normal(size=(50, 3))
    target = shoulder + rng.normal(size=(50, 3)) * 0.2
    ang = solve_arm_angles(shoulder, target, 0.3, 0.25, np.array([-0.4, -0.7, -1.0]))
    elbow, wrist = pose_arm(shoulder, ang, 0.3, 0.25)
    assert np.allclose(np.linalg.norm(elbow - shoulder, axis=1), 0.3)
    assert np.allclose(np.linalg.norm(wrist - elbow, axis=1), 0.25)
    reach = np.linalg.norm(target - shoulder, axis=1) < 0.54
    assert np.allclose(wrist[reach], target[reach], atol=1e-9)
