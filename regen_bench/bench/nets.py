"""Network variants against the linear baseline: ``model.input`` x ``tuning.refit_epochs`` over seeds.

``python -m regen_bench.bench nets run [options]`` runs one cell per (model, variant, seed)
(``python -m regen_bench`` subprocesses, one at a time, under ``--root``; a finished cell is
skipped, so an interrupted run resumes); ``python -m regen_bench.bench nets table --root DIR``
prints the accuracy of the NN classification (Table 4.3, mean +- sample std over seeds) beside
the linear and majority baselines of the same runs, how many seeds beat the linear baseline and
the epochs each seed's refit trained (``record.json`` ``refit_epochs``).

Options of ``run``: ``--data`` (a conf/data name), ``--models`` (comma list, default
``cl,mtl_rwae``), ``--seeds`` (``0-4`` or ``0,2``), ``--inputs`` (default
``absolute,displacement``), ``--refits`` (default ``search,full``), ``--cls-weights`` (default
``1``: ``model.cls_weight`` of the MTL RWAE; a weight other than 1 names the run ``...-w<weight>-s<seed>``),
``--segmentation`` (default ``noseg``), then any further Hydra overrides (e.g. ``profile=thesis
profile.epochs=100``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["main", "collect_table", "format_table"]

log = logging.getLogger(__name__)


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def _run(args, extra: list[str]) -> int:
    root = Path(args.root)
    failed = 0
    grid = itertools.product(args.models.split(","), args.inputs.split(","), args.refits.split(","),
                             args.cls_weights.split(","), _seeds(args.seeds))
    for model, inp, refit, weight, seed in grid:
        if float(weight) != 1.0 and model != "mtl_rwae":
            continue  # the weight is the MTL RWAE's alone
        tag = "" if float(weight) == 1.0 else f"-w{weight}"
        cmd = [sys.executable, "-m", "regen_bench", f"data={args.data}", f"model={model}",
               f"segmentation={args.segmentation}", f"seed={seed}", f"model.input={inp}",
               f"tuning.refit_epochs={refit}", f"paths.results={root / 'results'}",
               f"paths.sweeps={root / 'sweeps'}", f"sweep_name={args.data}-{inp}-{refit}{tag}-s{seed}",
               "progress=false", *([f"model.cls_weight={weight}"] if tag else []), *extra]
        log.info("%s", " ".join(cmd[1:]))
        rc = subprocess.run(cmd, env={**os.environ, "OMP_NUM_THREADS": "1"}).returncode
        failed += rc != 0
    return 1 if failed else 0


def collect_table(root: str | Path) -> pd.DataFrame:
    """One row per (data, model, input, refit, cls_weight, seed): NN / linear / majority accuracy."""
    rows = []
    for path in sorted(Path(root).glob("results/*/*/metrics.csv")):
        parts = path.parent.parent.name.split("-")  # data-input-refit[-w<weight>]-s<seed>
        data, inp, refit, seed = parts[0], parts[1], parts[2], parts[-1]
        weight = float(parts[3][1:]) if len(parts) == 5 else 1.0
        m = pd.read_csv(path, dtype={"table": str})
        m = m[(m["table"] == "4.3") & (m["metric"] == "accuracy")]
        acc = {c: float(v) for c, v in zip(m["classification"], m["value"])}
        record = json.loads((path.parent / "record.json").read_text())
        epochs = [v["epochs"] for v in (record.get("refit_epochs") or {}).values() if isinstance(v, dict)]
        rows.append({"data": data, "model": path.parent.name, "input": inp, "refit": refit,
                     "cls_weight": weight, "seed": int(seed[1:]), "nn": acc.get("nn"), "linear": acc.get("linear"),
                     "majority": acc.get("majority"), "epochs": max(epochs) if epochs else np.nan})
    return pd.DataFrame(rows)


def format_table(frame: pd.DataFrame) -> str:
    """Markdown: accuracy mean +- std over seeds of the NN and the baselines, seeds beating linear."""
    def ms(v):
        v = np.asarray(v, dtype=float)
        return f"{v.mean():.3f} ± {v.std(ddof=1):.3f}" if v.size > 1 else f"{v.mean():.3f}"

    lines = ["| data | model | model.input | refit_epochs | cls_weight | seeds | refit epochs | NN accuracy | linear "
             "| majority | NN > linear |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    if "cls_weight" not in frame:
        frame = frame.assign(cls_weight=1.0)
    groups = ["data", "model", "input", "refit", "cls_weight"]
    for (data, model, inp, refit, weight), g in frame.groupby(groups, sort=True):
        g = g.sort_values("seed")
        wins = int((g["nn"] > g["linear"]).sum())
        seeds = ",".join(str(s) for s in g["seed"])
        epochs = "/".join(str(int(e)) for e in g["epochs"] if e == e)
        lines.append(f"| {data} | {model} | {inp} | {refit} | {weight:g} | {seeds} | {epochs} | {ms(g['nn'])} | "
                     f"{ms(g['linear'])} | {ms(g['majority'])} | {wins}/{len(g)} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m regen_bench.bench nets")
    parser.add_argument("command", choices=("run", "table"))
    parser.add_argument("--root", default="sweeps/bench-nets")
    parser.add_argument("--data", default="synthetic")
    parser.add_argument("--models", default="cl,mtl_rwae")
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--inputs", default="absolute,displacement")
    parser.add_argument("--refits", default="search,full")
    parser.add_argument("--cls-weights", default="1")
    parser.add_argument("--segmentation", default="noseg")
    args, extra = parser.parse_known_args(argv)
    if args.command == "run":
        return _run(args, extra)
    frame = collect_table(args.root)
    if frame.empty:
        log.error("%s: no finished cells (results/*/*/metrics.csv)", args.root)
        return 1
    sys.stdout.write(format_table(frame) + "\n")
    return 0
