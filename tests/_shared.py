"""What some tests need from outside the repository (``../shared/`` files, a PostgreSQL
server, Chromium), and the one rule for when it is missing.

Locally a test skips when its input is absent; under ``CI=true`` (``.ci/run`` exports it) it
fails with a one-line reason, because there a skip would silently drop the only independent
checks (the intprim reference of the BIP filter, the real data loaders, the two-worker
PostgreSQL study, the report in a real browser).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


def in_ci() -> bool:
    """True when the environment says CI (``CI`` is true, 1 or yes, any case)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def skip_or_fail(reason: str, remedy: str = "") -> None:
    """Skip locally; under CI fail with ``reason`` (and how to provide the input) on one line."""
    if in_ci():
        pytest.fail(f"{reason}, and CI=true: {remedy or 'CI must provide it'}", pytrace=False)
    pytest.skip(reason)


def require_shared(*parts: str) -> Path:
    """``../shared/<parts>``; skip when absent, or fail when ``CI=true``."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        skip_or_fail(f"../shared/{'/'.join(parts)} is not available",
                     "provide ../shared/ in CI (these tests must run there)")
    return path
