"""Shared helpers for the data and segmentation tests."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pytest

from regen_bench.data import generate_synthetic

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


def shared_file(*parts: str) -> Path:
    """A file under ../shared, or skip the test when it is absent."""
    p = SHARED.joinpath(*parts)
    if not p.is_file():
        pytest.skip(f"shared data not available: ../shared/{'/'.join(parts)}")
    return p


@lru_cache(maxsize=4)
def synthetic(seed: int = 0, n: int = 192):
    """The synthetic set, generated once per (seed, n) per test session."""
    return generate_synthetic(seed=seed, n_recordings=n)
