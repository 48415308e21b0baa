"""data.frame (recorded | agent | robot), data.up_axis, and their bad-input errors."""

from dataclasses import replace

import numpy as np
import pytest

from regen_bench.bench.camera import build_camera_archive
from regen_bench.data import DataError, load_dataset, prepare_dataset, write_archive
from regen_bench.data.frames import apply_frame, detect_up_axis, joint_layout, transform_recording

from _data_helpers import synthetic


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def repose(ds, seed=0, up=2):
    """Every recording under its own random rotation about the vertical + translation (both agents)."""
    rng = np.random.default_rng(seed)
    perm = {2: [0, 1, 2], 1: [0, 2, 1]}[up]  # rotate about axis `up`
    recs = []
    for r in ds.recordings:
        rot = _rot_z(rng.uniform(0, 2 * np.pi))[np.ix_(perm, perm)]
        shift = rng.normal(0, 1.0, 3)
        shift[up] = rng.normal(0, 0.1)

        def move(x):
            return ((x.reshape(x.shape[0], -1, 3) @ rot.T) + shift).reshape(x.shape)

        recs.append(replace(r, observed=move(r.observed), controlled=move(r.controlled)))
    return ds.with_recordings(recs)


def _assert_same_frames(a, b, atol):
    for ra, rb in zip(a.recordings, b.recordings):
        np.testing.assert_allclose(ra.observed, rb.observed, atol=atol)
        np.testing.assert_allclose(ra.controlled, rb.controlled, atol=atol)


@pytest.mark.parametrize("frame", ["robot", "agent"])
def test_body_frames_undo_a_camera_placement(frame):
    ds = synthetic(0, 16)
    a, b = apply_frame(ds, frame, "z"), apply_frame(repose(ds), frame, "z")
    _assert_same_frames(a, b, 1e-9)
    assert a.meta["frame"]["method"] == ["shoulders"] and a.meta["frame"]["mirrored_recordings"] == 0
    for t in a.meta["frame_transforms"].values():
        assert np.linalg.det(t.rotation_controlled) == pytest.approx(1.0)
        np.testing.assert_allclose(t.rotation_controlled @ t.rotation_controlled.T, np.eye(3), atol=1e-12)


def test_robot_frame_geometry():
    ds = apply_frame(synthetic(0, 8), "robot", "z")
    for r in ds.recordings:
        hips_c, hips_o = r.controlled[0, :3], r.observed[0, :3]  # Hips is the first joint
        np.testing.assert_allclose(hips_c, 0.0, atol=1e-12)  # the robot's torso is the origin
        assert hips_o[0] > 0.7 and abs(hips_o[1]) < 0.2  # the human stands about 1 m in front of it
    t = ds.meta["frame_transforms"][ds.recordings[0].name]
    # recorded so a robot can map back: p = R^T p' + o
    orig = synthetic(0, 8).recordings[0].controlled[5, 3:6]
    back = t.rotation_controlled.T @ ds.recordings[0].controlled[5, 3:6] + t.origin_controlled
    np.testing.assert_allclose(back, orig, atol=1e-12)


def test_mirrored_input_is_flagged_and_never_reflected():
    ds = synthetic(0, 8)
    flip = np.tile([1.0, -1.0, 1.0], 15)
    mirrored = ds.with_recordings(replace(r, observed=r.observed * flip, controlled=r.controlled * flip)
                                  for r in ds.recordings)
    out = apply_frame(mirrored, "robot", "z")
    assert out.meta["frame"]["mirrored_recordings"] == len(ds.recordings)  # every one alike, detected
    assert all(np.linalg.det(t.rotation_controlled) > 0 for t in out.meta["frame_transforms"].values())


def test_generic_joint_names_use_the_partner_direction_and_up_axis_is_detected():
    cam = build_camera_archive(synthetic(0, 8), np.random.default_rng(1))
    assert detect_up_axis(cam.recordings) == "y" and detect_up_axis(synthetic(0, 8).recordings) == "z"
    a = apply_frame(cam, "robot", "auto")
    assert a.meta["frame"] == {"frame": "robot", "up_axis": "y", "up_axis_option": "auto",
                               "method": ["partner"], "mirrored_recordings": 0}
    again = apply_frame(repose(cam, seed=3, up=1), "robot", "auto")
    _assert_same_frames(a, again, 1e-9)


def test_frame_enters_the_fingerprints(tmp_path):
    path = write_archive(synthetic(0, 8), tmp_path / "s.npz")
    fps = {f: load_dataset("archive", path=str(path), frame=f).fingerprint() for f in ("recorded", "agent", "robot")}
    assert len(set(fps.values())) == 3
    preps = {f: prepare_dataset(load_dataset("archive", path=str(path), frame=f), setting="noseg", n_folds=0)
             for f in ("recorded", "robot")}
    assert preps["recorded"].fingerprint != preps["robot"].fingerprint


def test_bad_frames_name_the_recording_and_the_option():
    ds = synthetic(0, 4)
    r = ds.recordings[0]
    layouts = (joint_layout(45), joint_layout(45))  # generic names: the partner method
    nan = r.observed.copy()
    nan[0, 4] = np.nan
    with pytest.raises(DataError, match=r"rec7: data\.frame: the observed agent has NaN/inf at frame 0"):
        transform_recording(nan, r.controlled, "robot", "z", layouts, where="rec7")
    with pytest.raises(DataError, match=r"rec7: data\.frame: both agents are at the same place"):
        transform_recording(r.observed, r.observed.copy(), "robot", "z", layouts, where="rec7")
    with pytest.raises(ValueError, match=r"data\.up_axis: expected one of .* got 'w'"):
        apply_frame(ds, "robot", "w")
    with pytest.raises(ValueError, match=r"data\.frame: expected one of"):
        load_dataset("synthetic", n_recordings=4, frame="camera")
    same = ds.with_recordings(replace(x, controlled=x.observed.copy()) for x in ds.recordings)
    generic = replace(same, dof_names=None)
    with pytest.raises(DataError, match=r"recording 'synthetic_0000_wave'.*same place"):
        apply_frame(generic, "robot", "z")
    angles = ds.with_recordings(replace(x, controlled=x.controlled[:, :7]) for x in ds.recordings)
    with pytest.raises(DataError, match=r"controlled agent has 7 DOFs.*data\.frame=recorded"):
        apply_frame(replace(angles, dof_names=None), "robot", "z")
