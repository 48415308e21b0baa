"""``python -m regen_bench.bench synth``: a linear learnability floor of the synthetic set, beside NuiSI.

The causal linear per-step baseline: a logistic regression on the current
normalised 5 Hz frame of the observed agent (NoSeg targets, the dataset's
train/test split), per class, beside the majority-class share of the test
steps; on the synthetic set and, where ``../shared/data/nuisi`` exists, on
NuiSI. (The generator's speed: ``python -m regen_bench.bench datagen``.)
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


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
    parser.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    args = parser.parse_args(argv)
    out = [linear_per_step("synthetic")]
    if (Path("..") / "shared" / "data" / "nuisi" / "traj_data.npz").is_file():
        out.append(linear_per_step("nuisi", allow_pickle=True))
    for r in out:
        log.info("%s: linear per-step accuracy %.3f (majority %.3f); per class %s", r["data"], r["accuracy"],
                 r["majority"], {k: round(v, 3) for k, v in r["per_class"].items()})
    if args.json:
        print(json.dumps(out, indent=2))
    return 0
