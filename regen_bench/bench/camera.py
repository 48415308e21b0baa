"""A camera-frame archive, as a lab's own Kinect-style recordings look (issue: real recordings).

``python -m regen_bench.bench camera --out FILE.npz [--recordings N] [--seed S] [--compare-frames]`` writes the
synthetic set as a depth camera would have seen it: 8 joints per person
(head, neck, both shoulders, elbows and hands) under generic names
(``joint0_x`` ...), about 31 Hz, y up, each recording under its own random
rotation about the vertical axis and its own translation (the pairs stood
at different places, facing different ways), no segment annotations, and
interactions named ``waving``, ``handshake``, ``rocket``, ``parachute``.
Then run the grid on it with no extra options::

    python -m regen_bench +sweep=ablation data=archive data.path=FILE.npz

``--compare-frames`` also trains the NoSeg classifier (quick-profile epochs,
fixed parameters, several seeds) on it in the ``robot`` and the ``recorded``
frame and prints the test accuracies (``compare_frames``).
"""

from __future__ import annotations

import argparse
import json
import logging
from dataclasses import replace

import numpy as np

from regen_bench.data import generate_synthetic, resample_trajectory, write_archive
from regen_bench.data.skeleton import UPPER_BODY_JOINTS
from regen_bench.data.types import InteractionDataset

__all__ = ["CAMERA_JOINTS", "CAMERA_LABELS", "camera_view", "build_camera_archive", "compare_frames", "main"]

logger = logging.getLogger(__name__)

CAMERA_JOINTS = ("Head", "Neck", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm", "RightHand")
CAMERA_LABELS = {"wave": "waving", "handshake": "handshake", "rocket": "rocket", "parachute": "parachute"}
CAMERA_FPS = 31.0
# World (x forward, y left, z up) -> camera (x, y up, z toward the camera): a proper rotation.
_TO_CAMERA = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def camera_view(positions: np.ndarray, yaw: float, offset: np.ndarray) -> np.ndarray:
    """World z-up positions ``(T, 3J)`` -> camera coordinates ``(T, 3J)`` after a turn by ``yaw``
    about the vertical and a shift by ``offset`` ``(3,)`` (world)."""
    p = positions.reshape(positions.shape[0], -1, 3) @ _rot_z(yaw).T + offset
    return (p @ _TO_CAMERA.T).reshape(positions.shape)


def build_camera_archive(ds: InteractionDataset, rng: np.random.Generator, fps: float = CAMERA_FPS,
                         spread: float = 0.5) -> InteractionDataset:
    """The camera-frame version of a 45-DOF-per-agent set (see the module docstring).

    spread: std (metres) of each recording's horizontal placement.
    """
    cols = np.concatenate([np.arange(3) + 3 * UPPER_BODY_JOINTS.index(j) for j in CAMERA_JOINTS])
    recs = []
    for r in ds.recordings:
        yaw = float(rng.uniform(0, 2 * np.pi))
        offset = np.array([*rng.normal(0.0, spread, 2), 0.0]) + np.array([2.5, 0.0, -1.0])
        agents = [camera_view(resample_trajectory(x[:, cols], ds.fps, fps), yaw, offset)
                  for x in (r.observed, r.controlled)]
        recs.append(replace(r, observed=agents[0], controlled=agents[1], segments=()))
    names = tuple(f"joint{j}_{a}" for j in range(len(CAMERA_JOINTS)) for a in "xyz")
    return InteractionDataset(recordings=tuple(recs), label_names=tuple(CAMERA_LABELS[n] for n in ds.label_names),
                              fps=float(fps), dof_names=names + names, source="camera")


def compare_frames(ds: InteractionDataset, frames=("robot", "recorded"), seeds=(0, 1, 2), epochs: int = 12,
                   lr: float = 0.01, up_axis: str = "auto") -> dict:
    """Per-frame NoSeg classifier test accuracies ``{frame: [acc per seed]}`` (observed agent only,
    the thesis's CL model with fixed parameters; split and z-scores as in a cell)."""
    from regen_bench.data import prepare_dataset
    from regen_bench.data.frames import apply_frame
    from regen_bench.nets import SequenceSet
    from regen_bench.nets.train import NetParams, TrainConfig, evaluate_classifier, train_classifier

    out = {}
    for frame in frames:
        p = prepare_dataset(apply_frame(ds, frame, up_axis), setting="noseg", n_folds=0, seed=0)
        sets = [SequenceSet.from_sequences([p.observed[i] for i in idx], [p.targets[i] for i in idx])
                for idx in (p.train_idx, p.test_idx)]
        out[frame] = []
        for seed in seeds:
            res = train_classifier(sets[0], None, NetParams(lr=lr, dropout=0.1),
                                   TrainConfig(epochs=epochs, batch_size=40, seed=int(seed)), n_classes=p.n_classes)
            out[frame].append(round(float(evaluate_classifier(res.model, sets[1])["accuracy"]), 4))
        logger.info("frame %s: NoSeg CL test accuracy %s", frame, out[frame])
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m regen_bench.bench camera", description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="output .npz archive")
    p.add_argument("--recordings", type=int, default=120)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--compare-frames", action="store_true", help="train NoSeg CL in the robot and recorded frames")
    args = p.parse_args(argv)
    rng = np.random.default_rng(np.random.SeedSequence([int(args.seed), 31]))
    ds = build_camera_archive(generate_synthetic(seed=args.seed, n_recordings=args.recordings, n_pairs=5), rng)
    path = write_archive(ds, args.out)
    logger.info("wrote %s", path)
    summary = {"out": str(path), "recordings": len(ds.recordings), "fps": ds.fps, "labels": list(ds.label_names)}
    if args.compare_frames:
        acc = compare_frames(ds)
        summary["noseg_cl_accuracy"] = {f: {"seeds": a, "median": float(np.median(a))} for f, a in acc.items()}
        summary["chance"] = 1.0 / len(ds.label_names)
    print(json.dumps(summary))
    return 0
