"""Shared helpers for the data and segmentation tests."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from regen_bench.data import generate_synthetic

from _shared import require_shared

def shared_file(*parts: str) -> Path:
    """A file under ../shared; absent: skip, or fail under CI=true (see ``_shared``)."""
    return require_shared(*parts)


@lru_cache(maxsize=4)
def synthetic(seed: int = 0, n: int = 192):
    """The synthetic set, generated once per (seed, n) per test session."""
    return generate_synthetic(seed=seed, n_recordings=n)
