"""``python -m regen_bench.bench pipeline``: per-step latency of the streaming ReGen pipeline.

Two configurations on the synthetic set (Seg, 5 Hz): a latent one (MTL RWAE,
D_z = 16, so the BIPs filter 2 x 16 DOFs) and CL-only on raw joints (45 + 45
DOFs). Latency does not depend on how well the networks are trained, so they
are used untrained (seeded); the gate threshold is 0 so that every step
conditions a BIP (the worst case). Reports p50/p99 of the whole
``pipeline.step`` and of its BIP part, over every step of the test
interactions, repeated.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import os
import sys
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

CANDIDATES = (("gaussian", 3, 0.08), ("gaussian", 4, 0.05), ("polynomial", 3, None))


def _measure(pipe, prep, repeats: int):
    steps, bips = [], []
    for _ in range(repeats):
        for i in prep.test_idx:
            pipe.reset(prep.raw_controlled[i][0])
            for x in prep.raw_observed[i]:
                out = pipe.step(x)
                steps.append(out.step_seconds)
                if out.primitive is not None:
                    bips.append(out.bip_seconds)
    return np.asarray(steps), np.asarray(bips)


def run(repeats: int = 5, recordings: int = 96, latent_dim: int = 16) -> list[dict]:
    import torch

    from regen_bench.data import load_dataset, prepare_dataset
    from regen_bench.nets import RWAE, Classifier, limit_threads
    from regen_bench.pipeline import (BipConfig, GateConfig, MtlPerception, RawPerception, ReGenPipeline,
                                      build_library, collect_demos)

    limit_threads(1)
    prep = prepare_dataset(load_dataset("synthetic", seed=0, n_recordings=recordings), setting="seg", seed=0)
    K, D = len(prep.class_names), prep.observed[0].shape[1]
    cfg = BipConfig(candidates=CANDIDATES, criterion="bic")
    rows = []
    torch.manual_seed(0)
    net = RWAE(D, latent_dim=latent_dim, hidden=64, n_classes=K, dropout=0.0).eval()
    clf = Classifier(D, K, hidden=64, dropout=0.0).eval()
    for name, perception, obs, ctl in (
            ("mtl_rwae", MtlPerception(net), [net.encode(x).astype(np.float64) for x in prep.observed],
             [net.encode(x).astype(np.float64) for x in prep.controlled]),
            ("cl", RawPerception(clf), list(prep.observed), list(prep.controlled))):
        demos, offsets = collect_demos(prep.segments, obs, ctl, prep.train_idx, K)
        lib = build_library(demos, offsets, prep.class_names, prep.class_cyclic, obs[0].shape[1], cfg)
        pipe = ReGenPipeline(perception, lib, GateConfig(y_threshold=0.0), prep.norm_observed,
                             prep.norm_controlled)
        _measure(pipe, prep, 1)  # warm-up
        steps, bips = _measure(pipe, prep, repeats)
        row = {"config": name, "dofs": int(lib.n_dofs), "steps": int(steps.size),
               "p50_s": float(np.percentile(steps, 50)), "p99_s": float(np.percentile(steps, 99)),
               "bip_p50_s": float(np.percentile(bips, 50)), "bip_p99_s": float(np.percentile(bips, 99))}
        log.info("%s (%d BIP DOFs): step p50 %.3f ms p99 %.3f ms; BIP p50 %.3f ms p99 %.3f ms", name,
                 row["dofs"], 1e3 * row["p50_s"], 1e3 * row["p99_s"], 1e3 * row["bip_p50_s"],
                 1e3 * row["bip_p99_s"])
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m regen_bench.bench pipeline", description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print the timings as JSON on stdout")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--recordings", type=int, default=96)
    parser.add_argument("--out", default="sweeps/bench", help="folder for pipeline_timings.csv")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.recordings < 8:
        parser.error("--repeats must be >= 1 and --recordings >= 8")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    rows = run(repeats=args.repeats, recordings=args.recordings)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "pipeline_timings.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    if args.json:
        sys.stdout.write(json.dumps({"pipeline": rows}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
