"""``python -m regen_bench.bench datagen``: wall time of the synthetic generator (the default data set).

Generates ``--recordings`` recordings (default 192, the default data set)
``--repeats`` times and reports the median and the range.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time

import numpy as np

log = logging.getLogger(__name__)


def run(recordings: int, repeats: int, seed: int = 3) -> dict:
    from regen_bench.data import generate_synthetic

    seconds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        generate_synthetic(seed=seed, n_recordings=recordings)
        seconds.append(time.perf_counter() - t0)
    row = {"recordings": recordings, "repeats": repeats, "median_s": float(np.median(seconds)),
           "min_s": float(np.min(seconds)), "max_s": float(np.max(seconds))}
    log.info("generate_synthetic(%d): median %.2f s (%.2f..%.2f s over %d)", recordings, row["median_s"],
             row["min_s"], row["max_s"], repeats)
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m regen_bench.bench datagen", description=__doc__.split("\n")[0])
    parser.add_argument("--recordings", type=int, default=192)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.recordings < 1:
        parser.error("--repeats and --recordings must be >= 1")
    sys.stdout.write(json.dumps({"datagen": run(args.recordings, args.repeats)}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
