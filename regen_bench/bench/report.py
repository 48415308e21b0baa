"""``python -m regen_bench.bench report``: wall time of regen-report on the committed reference records.

Builds the report of ``results/reference`` (or ``--results``) into a
temporary folder ``--repeats`` times and reports the median and the range,
once with tables only and once in full (figures and GIFs).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


def run(results: Path, repeats: int, max_frames: int = 40) -> list[dict]:
    from regen_bench.reporting.cli import build_report

    rows = []
    for mode, figures in (("tables", False), ("full", True)):
        seconds, files = [], 0
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                files = len(build_report([results], Path(out) / "report", figures=figures, max_frames=max_frames,
                                         progress=False))
                seconds.append(time.perf_counter() - t0)
        row = {"mode": mode, "files": files, "repeats": repeats, "median_s": float(np.median(seconds)),
               "min_s": float(np.min(seconds)), "max_s": float(np.max(seconds))}
        log.info("regen-report %s: %d files, median %.1f s (%.1f..%.1f s over %d)", mode, files, row["median_s"],
                 row["min_s"], row["max_s"], repeats)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m regen_bench.bench report", description=__doc__.split("\n")[0])
    parser.add_argument("--results", default="results/reference", help="results folder (default results/reference)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-frames", type=int, default=40)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    rows = run(Path(args.results), args.repeats, args.max_frames)
    sys.stdout.write(json.dumps({"report": rows}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
