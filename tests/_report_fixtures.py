"""A realistic fake sweep written with the record writers (for the report tests).

``write_fake_sweep(root)`` writes ``root/<sweep>/<cell>/`` for the 3 x 3
ablation grid (every file of ``regen_bench.tracking.records``) plus one
failed cell of a model the thesis does not have, and a BIP benchmark CSV
under ``root/bench/``. Values are seeded random but plausible.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from regen_bench.tracking.records import (FORMAT_VERSION, METRIC_COLUMNS, TABLE_43_METRICS,
                                          TABLE_44_METRICS, write_csv, write_examples,
                                          write_json, write_status)

__all__ = ["write_fake_sweep", "INTERACTIONS", "SEGMENTS", "JOINTS", "EDGES"]

INTERACTIONS = ("wave", "handshake", "parachute", "rocket")
SEGMENTS = ("raise", "reach", "wave", "shake", "parachute", "rocket", "return")
JOINTS = ("Hips", "Spine", "Spine1", "Neck", "Head", "LeftShoulder", "LeftArm", "LeftForeArm",
          "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "Spine2",
          "HeadTop")
EDGES = np.array([[0, 1], [1, 2], [2, 13], [13, 3], [3, 4], [4, 14], [13, 5], [5, 6], [6, 7],
                  [7, 8], [13, 9], [9, 10], [10, 11], [11, 12]])
# T-pose-ish template, metres, agent facing +x
_TEMPLATE = np.array([
    [0, 0, 1.0], [0, 0, 1.15], [0, 0, 1.3], [0, 0, 1.55], [0, 0, 1.65], [0, 0.18, 1.45],
    [0, 0.2, 1.2], [0.1, 0.2, 1.0], [0.15, 0.2, 0.9], [0, -0.18, 1.45], [0, -0.2, 1.2],
    [0.1, -0.2, 1.0], [0.15, -0.2, 0.9], [0, 0, 1.45], [0, 0, 1.8]])

SEARCH_SPACE = {
    "latent_dim": {"type": "int", "low": 5, "high": 20},
    "lam": {"type": "float", "low": 0.0, "high": 10.0},
    "lr": {"type": "float", "low": 1e-4, "high": 1e-1, "log": True},
    "dropout": {"type": "float", "low": 0.0, "high": 0.75},
}
ROLES = {"mtl_rwae": ("mtl",), "rwae_cl": ("rwae", "classifier"), "cl": ("classifier",)}
ROLE_PARAMS = {"mtl": ("latent_dim", "lam", "lr", "dropout"),
               "rwae": ("latent_dim", "lam", "lr", "dropout"),
               "classifier": ("lr", "dropout")}


def _classes(segmentation: str) -> tuple[str, ...]:
    return INTERACTIONS if segmentation == "noseg" else SEGMENTS


def _sample_params(rng: np.random.Generator, role: str) -> dict:
    out = {}
    for name in ROLE_PARAMS[role]:
        space = SEARCH_SPACE[name]
        if space["type"] == "int":
            out[name] = int(rng.integers(space["low"], space["high"] + 1))
        elif space.get("log"):
            out[name] = float(10 ** rng.uniform(np.log10(space["low"]), np.log10(space["high"])))
        else:
            out[name] = float(rng.uniform(space["low"], space["high"]))
    return out


def _skeleton_motion(rng: np.random.Generator, n_steps: int, offset: float, mirror: bool,
                     cls_index: int) -> np.ndarray:
    """``(n_steps, 45)``: the template plus a moving right arm."""
    base = _TEMPLATE.copy()
    if mirror:
        base[:, 0] = -base[:, 0]
        base[:, 1] = -base[:, 1]
    base[:, 0] += offset
    t = np.linspace(0, 1, n_steps)
    frames = np.repeat(base[None], n_steps, axis=0)
    lift = np.sin(np.pi * t) * (0.3 + 0.1 * cls_index)
    wave = 0.1 * np.sin(2 * np.pi * (2 + cls_index) * t)
    sign = -1.0 if mirror else 1.0
    for j, scale in ((11, 0.5), (12, 1.0), (10, 0.2)):
        frames[:, j, 0] += sign * 0.3 * lift * scale
        frames[:, j, 1] += wave * scale
        frames[:, j, 2] += lift * scale
    frames += rng.normal(0, 0.005, frames.shape)
    return frames.reshape(n_steps, -1)


def _write_cell(cell_dir: Path, *, sweep: str, cell: str, data: str, model: str,
                segmentation: str, seeds: tuple[int, ...], rng: np.random.Generator,
                profile: str = "thesis") -> None:
    classes = _classes(segmentation)
    encoded = model in ("mtl_rwae", "rwae_cl")
    roles = ROLES.get(model, ("classifier",))
    best = {role: _sample_params(rng, role) for role in roles}
    latent = best.get("mtl", best.get("rwae", {})).get("latent_dim", 0)
    dofs = 2 * latent if encoded else 90

    rows = []
    for seed in seeds:
        acc = rng.uniform(0.65, 0.97)
        values43 = {"cel": rng.uniform(0.4, 1.7), "accuracy": acc,
                    "balanced_accuracy": acc - rng.uniform(0.0, 0.1),
                    "f1_macro": acc - rng.uniform(0.02, 0.15),
                    "mse": rng.uniform(0.5, 1.0) if encoded else np.nan}
        for metric in TABLE_43_METRICS:
            rows.append((seed, "4.3", "nn", metric, values43[metric]))
        for classification in ("optimal", "nn"):
            t_mean = 2e-5 * dofs ** 1.5 * rng.uniform(0.8, 1.2)
            mse = rng.uniform(2.0, 5.0)
            step_mean = t_mean * 1.1
            values44 = {"bip_mse": mse, "bip_rmse_cm": 100 * np.sqrt(mse) * 0.05,
                        "coverage": rng.uniform(0.8, 1.0), "bip_time_mean_s": t_mean,
                        "bip_time_p50_s": t_mean * 0.95, "bip_time_p99_s": t_mean * 1.8,
                        "step_time_mean_s": step_mean, "step_time_p50_s": step_mean * 0.95,
                        "step_time_p99_s": step_mean * 1.9,
                        "realtime_margin": (1 / 5.0) / (step_mean * 1.9), "bip_dofs": float(dofs)}
            for metric in TABLE_44_METRICS:
                rows.append((seed, "4.4", classification, metric, values44[metric]))
    # baselines (seed 0, as a cell writes them) and the MSE over inferred steps, from a stream of their own
    extra = np.random.default_rng(len(cell) + len(segmentation))
    for seed in seeds:
        for classification in ("optimal", "nn"):
            rows.append((seed, "4.4", classification, "bip_mse_inferred", extra.uniform(2.0, 5.0)))
    for name in ("majority", "linear"):
        for metric in TABLE_43_METRICS:
            rows.append((0, "4.3", name, metric, np.nan if metric == "mse" else extra.uniform(0.1, 0.6)))
    for classification in ("optimal", "nn"):
        for metric, value in (("hold_mse", 1.0), ("hold_rmse_cm", 9.0), ("mean_mse", 1.5), ("mean_rmse_cm", 7.0)):
            rows.append((0, "4.4", classification, metric, value))
    metrics = pd.DataFrame(rows, columns=["seed", "table", "classification", "metric", "value"])
    metrics.insert(0, "model", model)
    metrics.insert(0, "segmentation", segmentation)
    metrics.insert(0, "data", data)
    metrics.insert(0, "cell", cell)
    write_csv(cell_dir / "metrics.csv", metrics[METRIC_COLUMNS])
    write_csv(cell_dir / "bip_basis.csv", pd.DataFrame(
        [(cell, seed, c, "gaussian(4, 0.05)" if len(c) % 2 else "gaussian(16, 0.004)", 5)
         for seed in seeds for c in _classes(segmentation)],
        columns=["cell", "seed", "class", "basis", "n_demos"]))

    per_class, confusion = [], []
    k = len(classes)
    for seed in seeds:
        alpha = np.ones((k, k)) + np.eye(k) * rng.uniform(5, 30)
        matrix = np.vstack([rng.dirichlet(a) for a in alpha])
        for i, true in enumerate(classes):
            for j, pred in enumerate(classes):
                confusion.append((cell, seed, true, pred, matrix[i, j]))
            per_class.append((cell, seed, true, matrix[i, i], matrix[i, i], matrix[i, i],
                              int(rng.integers(50, 500))))
    write_csv(cell_dir / "confusion.csv",
              pd.DataFrame(confusion, columns=["cell", "seed", "true", "pred", "value"]))
    write_csv(cell_dir / "per_class.csv", pd.DataFrame(
        per_class, columns=["cell", "seed", "class", "precision", "recall", "f1", "support"]))

    trials = []
    for role in roles:
        for trial in range(5):
            params = best[role] if trial == 2 else _sample_params(rng, role)
            folds = rng.uniform(0.5, 1.5, 3) * (0.8 if trial == 2 else 1.0)
            trials.append({"cell": cell, "role": role, "trial": trial, "state": "COMPLETE",
                           "value": float(folds.mean()),
                           **{f"param_{k}": v for k, v in params.items()},
                           **{f"fold_{i}": float(f) for i, f in enumerate(folds)}})
    write_csv(cell_dir / "trials.csv", pd.DataFrame(trials))

    history = []
    for seed in seeds:
        for role in roles:
            for epoch in range(30):
                for split, bias in (("train", 0.0), ("val", 0.1)):
                    loss = 1.5 * np.exp(-epoch / 8) + 0.3 + bias + rng.normal(0, 0.02)
                    recon = loss * 0.6 if role != "classifier" else np.nan
                    mmd = loss * 0.1 if role != "classifier" else np.nan
                    cel = loss * 0.3 if role != "rwae" else np.nan
                    history.append((cell, seed, role, epoch, split, loss, recon, mmd, cel, "refit", None, None))
    for role in roles:  # the search's trial x fold curves (records since issue 24)
        for trial in range(2):
            for fold in range(2):
                for epoch in range(30):
                    for split, bias in (("train", 0.0), ("val", 0.1 + 0.002 * (epoch - 15) ** 2)):
                        loss = 1.5 * np.exp(-epoch / 8) + 0.3 + bias + rng.normal(0, 0.02)
                        parts = [loss * 0.6 if role != "classifier" else np.nan,
                                 loss * 0.1 if role != "classifier" else np.nan, loss * 0.3 if role != "rwae" else np.nan]
                        history.append((cell, None, role, epoch, split, loss, *parts, "search", trial, fold))
    write_csv(cell_dir / "history.csv", pd.DataFrame(history, columns=[
        "cell", "seed", "role", "epoch", "split", "loss", "recon", "mmd", "cel", "stage", "trial", "fold"]))

    dist = [(cell, "interaction", c, int(v)) for c, v in
            zip(INTERACTIONS, np.random.default_rng(7).integers(900, 1200, len(INTERACTIONS)))]
    if segmentation != "noseg":
        dist += [(cell, "segment", c, int(v)) for c, v in
                 zip(SEGMENTS, np.random.default_rng(8).integers(80, 900, len(SEGMENTS)))]
    write_csv(cell_dir / "class_distribution.csv",
              pd.DataFrame(dist, columns=["cell", "level", "class", "timesteps"]))

    t = np.arange(80) / 5.0
    position = np.sin(t) + 0.3 * np.sin(2.3 * t)
    velocity = np.gradient(position, t)
    threshold = 0.15
    inside = np.abs(velocity) < threshold
    event = np.array([""] * len(t), dtype=object)
    change = np.flatnonzero(np.diff(inside.astype(int)) != 0) + 1
    for i in change:
        event[i] = "enter" if inside[i] else "exit"
    write_csv(cell_dir / "zcv_example.csv", pd.DataFrame(
        {"t": t, "position": position, "velocity": velocity, "threshold": threshold,
         "event": event}))

    dof_names = [f"{j}_{a}" for j in JOINTS for a in "xyz"]
    examples = []
    for c_index, cls in enumerate(INTERACTIONS):
        n = int(rng.integers(30, 50))
        observed = _skeleton_motion(rng, n, 0.0, False, c_index)
        recorded = _skeleton_motion(rng, n, 1.2, True, c_index)
        generated = recorded + np.cumsum(rng.normal(0, 0.004, recorded.shape), axis=0)
        if segmentation == "noseg":
            labels = np.array([cls] * n)
        else:
            seq = {"wave": ("raise", "wave", "return"), "handshake": ("reach", "shake", "return"),
                   "parachute": ("reach", "parachute", "return"),
                   "rocket": ("reach", "rocket", "return")}[cls]
            labels = np.array([seq[min(2, 3 * i // n)] for i in range(n)])
        examples.append({"name": f"test_{cls}_{c_index:02d}", "class": cls, "observed": observed,
                         "recorded": recorded, "generated": generated, "labels": labels})
    write_examples(cell_dir / "examples.npz", examples, fps=5.0, dof_names_observed=dof_names,
                   dof_names_controlled=dof_names, skeleton_edges=EDGES)

    write_json(cell_dir / "record.json", _record(sweep, cell, data, model, segmentation, seeds,
                                                 classes, best, profile))
    write_status(cell_dir, status="done", reason="", cell=cell, sweep=sweep,
                 seconds=float(rng.uniform(30, 300)))


def _record(sweep, cell, data, model, segmentation, seeds, classes, best, profile="thesis") -> dict:
    return {
        "format_version": FORMAT_VERSION, "sweep": sweep, "cell": cell,
        "axes": {"data": data, "segmentation": segmentation, "model": model},
        "config": {"data": {"name": data, "source_fps": 40.0, "target_fps": 5.0},
                   "segmentation": {"name": segmentation}, "model": {"name": model},
                   "tuning": {"n_trials": 5, "n_folds": 3, "search_space": SEARCH_SPACE},
                   "profile": {"name": profile},
                   "seed": 0},
        "seeds": list(seeds),
        # one role: flat {param: value}; several roles: {role: {param: value}}
        "best_params": (next(iter(best.values())) if len(best) == 1 else best) if best else None,
        "search_space": SEARCH_SPACE,
        "dataset": {"name": data, "n_recordings": 40, "fingerprint": "0123456789abcdef"},
        "class_names": list(classes),
        "stages": {"segment": {"status": "computed", "key": "abc"}},
        "environment": {"python": "3.11", "git_revision": "deadbeef"},
        "timings": {"tune_s": 10.0, "refit_s": 2.0, "evaluate_s": 1.0},
    }


def write_fake_sweep(root: str | Path, *, sweep: str = "ablation", data: str = "buetepage",
                     seeds: tuple[int, ...] = (0, 1),
                     models: tuple[str, ...] = ("mtl_rwae", "rwae_cl", "cl"),
                     segmentations: tuple[str, ...] = ("seg", "segw", "noseg"),
                     failed: bool = True, bench: bool = True, seed: int = 0,
                     profile: str = "thesis") -> Path:
    """Write a fake sweep under ``root/sweep`` (records of ``profile``); return that sweep folder."""
    root = Path(root)
    sweep_dir = root / sweep
    rng = np.random.default_rng(seed)
    for model in models:
        for segmentation in segmentations:
            cell = f"model={model},segmentation={segmentation}"
            _write_cell(sweep_dir / cell, sweep=sweep, cell=cell, data=data, model=model,
                        segmentation=segmentation, seeds=seeds, rng=rng, profile=profile)
    if failed:
        cell = "model=transformer_cl,segmentation=seg"
        cell_dir = sweep_dir / cell
        write_json(cell_dir / "record.json", {
            "format_version": FORMAT_VERSION, "sweep": sweep, "cell": cell,
            "axes": {"data": data, "segmentation": "seg", "model": "transformer_cl"},
            "config": {"data": {"name": data, "target_fps": 5.0}, "profile": {"name": profile}},
            "seeds": list(seeds)})
        write_status(cell_dir, status="failed", reason="RuntimeError: loss became NaN at epoch 12",
                     cell=cell, sweep=sweep, seconds=12.5)
    if bench:
        dofs = np.array([4, 8, 16, 32, 64, 90, 128])
        mean = 2e-5 * dofs ** 1.5
        write_csv(root / "bench" / "bip_scaling.csv",
                  pd.DataFrame({"n_dofs": dofs, "time_mean_s": mean, "time_p99_s": mean * 1.7}))
    return sweep_dir
