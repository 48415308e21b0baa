"""``python -m regen_bench [overrides]``: run one grid cell, or a sweep with ``+sweep=ablation``.

Wiring only: Hydra composes the configuration, :mod:`regen_bench.app` runs the cell.
"""

from __future__ import annotations

import os

# one BLAS thread per cell process unless the caller says otherwise (set before numpy loads): the
# BIP filters' small matrix products run up to ~80x slower in CPU time with OpenBLAS threads
# spinning on a shared machine; cells run in parallel processes instead (max_parallel_cells)
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import hydra  # noqa: E402
from omegaconf import DictConfig  # noqa: E402


@hydra.main(version_base="1.3", config_path="pkg://regen_bench.conf", config_name="config")
def run(cfg: DictConfig) -> float | None:
    from regen_bench.app import run_cell

    return run_cell(cfg)


def main() -> None:
    run()


if __name__ == "__main__":
    main()
