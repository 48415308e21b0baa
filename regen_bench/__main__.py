"""``python -m regen_bench [overrides]``: run one grid cell, or a sweep with ``+sweep=ablation``.

Wiring only: Hydra composes the configuration, :mod:`regen_bench.app` runs the cell.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig


@hydra.main(version_base="1.3", config_path="pkg://regen_bench.conf", config_name="config")
def run(cfg: DictConfig) -> float | None:
    from regen_bench.app import run_cell

    return run_cell(cfg)


def main() -> None:
    run()


if __name__ == "__main__":
    main()
