"""The files under ``../shared/`` some tests need (reference outputs, real data sets).

Locally a test skips when they are absent; under ``CI=true`` it fails loudly,
because there a skip would silently drop the only independent checks (the
intprim reference of the BIP filter, the real data loaders).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def require_shared(*parts: str) -> Path:
    """``../shared/<parts>``; skip when absent, or fail when ``CI=true``."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        what = f"../shared/{'/'.join(parts)} is not available"
        if in_ci():
            pytest.fail(f"{what}, and CI=true: provide ../shared/ in CI (these tests must run there)",
                        pytrace=False)
        pytest.skip(what)
    return path
