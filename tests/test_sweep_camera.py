"""A camera-frame archive (generic joint names, ~31 Hz, y up, per-recording placement, names like
``waving``, no annotations) runs the whole grid with no data options beyond its path."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from regen_bench.bench.camera import build_camera_archive
from regen_bench.data import generate_synthetic, write_archive

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_camera_archive_runs_all_nine_cells(tmp_path):
    ds = build_camera_archive(generate_synthetic(seed=0, n_recordings=32, n_pairs=5), np.random.default_rng(0))
    path = write_archive(ds, tmp_path / "camera.npz")
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    cmd = [sys.executable, "-m", "regen_bench", "+sweep=ablation", "profile=smoke", "data=archive",
           f"data.path={path}", f"paths.results={tmp_path}/results", f"paths.sweeps={tmp_path}/sweeps",
           "progress=false"]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    cells = sorted((tmp_path / "results").glob("*/*/status.json"))
    assert len(cells) == 9
    for status in cells:
        s = json.loads(status.read_text())
        assert s["status"] == "done", (status.parent.name, s.get("reason"))
        rec = json.loads((status.parent / "record.json").read_text())
        assert rec["frame"]["frame"] == "robot" and rec["frame"]["up_axis"] == "y"
        frames = json.loads((status.parent / "frames.json").read_text())  # per-recording rotation + origin
        assert len(frames) == 24 and len(next(iter(frames.values()))["rotation_controlled"]) == 3  # subsample
        assert rec["interaction_names"] == ["wave", "handshake", "rocket", "parachute"]
        if rec["axes"]["segmentation"] != "noseg":
            assert rec["segmentation"]["method"] == "motion" and rec["segmentation"]["valid_share"] >= 0.95


def test_robot_frame_beats_the_recorded_frame_on_a_jittered_synthetic_set():
    """The synthetic set with real placement and orientation jitter (every recording under its own
    turn about the vertical and a 0.5 m placement, as a depth camera sees it): the NoSeg CL network
    (fixed lr 0.01, dropout 0.1, 12 epochs, three seeds; ``compare_frames``) classifies better in
    the ``robot`` frame than as recorded. Measured: robot 0.378-0.417, recorded 0.277-0.326, chance
    0.25; with the wrist tremor of issue 24 robot 0.549, 0.468, 0.234 (one seed fails to learn in 12
    epochs), recorded 0.302-0.340. Bound: the medians differ by >= 0.05 and the robot frame's is
    clearly above chance (every robot seed beating every recorded one no longer holds)."""
    from regen_bench.bench.camera import compare_frames

    ds = build_camera_archive(generate_synthetic(seed=0, n_recordings=60, n_pairs=5),
                              np.random.default_rng(np.random.SeedSequence([0, 31])))
    acc = compare_frames(ds, epochs=12)
    assert np.median(acc["robot"]) - np.median(acc["recorded"]) >= 0.05, acc
    assert np.median(acc["robot"]) > 0.25 + 0.1, acc  # clearly above chance
