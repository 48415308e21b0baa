"""``python -m regen_bench.bench synth``: synthetic-set generation time and a linear learnability floor.

``speed`` (default): median wall time of ``generate_synthetic`` for the
default set (192 recordings, target <= 2 s) with and without tracker
artifacts, beside a fixed numpy workload timed in the same run (the machine
is shared: compare ratios). ``--linear``: the causal linear per-step
baseline, a logistic regression on the current normalised 5 Hz frame of the
observed agent (NoSeg targets, the dataset's train/test split), per class,
beside the majority-class share of the test steps; on the synthetic set and,
where ``../shared/data/nuisi`` exists, on NuiSI.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


def _median_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _reference_workload() -> None:
    """A fixed numpy workload of the generator's kind (elementwise trig, small matmuls, normals)."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(80_000, 3))
    for _ in range(20):
        np.matmul(np.sin(x)[:, None, :], np.cos(x)[:, :, None])


def time_generation(repeats: int = 5, n_recordings: int = 192) -> list[dict]:
    """Median seconds of ``generate_synthetic`` (default and with artifacts) and of the reference workload."""
    from regen_bench.data import generate_synthetic

    generate_synthetic(n_recordings=8)  # warm-up
    rows = [{"case": "reference numpy workload", "seconds": _median_seconds(_reference_workload, repeats)}]
    for artifacts in (False, True):
        sec = _median_seconds(lambda: generate_synthetic(n_recordings=n_recordings, artifacts=artifacts), repeats)
        rows.append({"case": f"generate_synthetic({n_recordings}{', artifacts' if artifacts else ''})",
                     "seconds": sec, "vs_reference": sec / rows[0]["seconds"]})
    for r in rows:
        log.info("%-40s %.3f s", r["case"], r["seconds"])
    return rows


def linear_per_step(loader: str, **options) -> dict:
    """Per-step accuracy of a logistic regression on the current observed frame (NoSeg), per class."""
    from sklearn.linear_model import LogisticRegression

    from regen_bench.data import load_dataset, prepare_dataset

    prep = prepare_dataset(load_dataset(loader, **options), setting="noseg", seed=0, n_folds=0)
    x_tr = np.concatenate([prep.observed[i] for i in prep.train_idx])
    y_tr = np.concatenate([prep.targets[i] for i in prep.train_idx])
    x_te = np.concatenate([prep.observed[i] for i in prep.test_idx])
    y_te = np.concatenate([prep.targets[i] for i in prep.test_idx])
    model = LogisticRegression(max_iter=2000).fit(x_tr, y_tr)
    pred = model.predict(x_te)
    names = prep.class_names
    per_class = {names[k]: float(np.mean(pred[y_te == k] == k)) for k in range(len(names)) if np.any(y_te == k)}
    return {"data": loader, "accuracy": float(np.mean(pred == y_te)), "per_class": per_class,
            "majority": float(np.bincount(y_te, minlength=len(names)).max() / y_te.size),
            "test_steps": int(y_te.size)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m regen_bench.bench synth", description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--recordings", type=int, default=192)
    parser.add_argument("--linear", action="store_true", help="the causal linear per-step baseline instead")
    parser.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    args = parser.parse_args(argv)
    if args.linear:
        out = [linear_per_step("synthetic")]
        if (Path("..") / "shared" / "data" / "nuisi" / "traj_data.npz").is_file():
            out.append(linear_per_step("nuisi", allow_pickle=True))
        for r in out:
            log.info("%s: linear per-step accuracy %.3f (majority %.3f); per class %s", r["data"], r["accuracy"],
                     r["majority"], {k: round(v, 3) for k, v in r["per_class"].items()})
    else:
        out = time_generation(args.repeats, args.recordings)
    if args.json:
        print(json.dumps(out, indent=2))
    return 0
