"""The documentation site built once per test session (``mkdocs build --strict`` into a tmp dir).

Both ``tests/test_docs_site.py`` and the browser test use it; without MkDocs (the ``[docs]``
extra) the tests that need it skip, except under ``CI=true``, where they fail.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_BUILT: dict[str, tuple[Path, str]] = {}


def build_site(tmp_path_factory) -> tuple[Path, str]:
    """``(site folder, build log)`` of ``mkdocs build --strict``; built on the first call only."""
    if "site" not in _BUILT:
        if importlib.util.find_spec("mkdocs") is None:
            message = "mkdocs is not installed (pip install -e '.[docs]')"
            if os.environ.get("CI") == "true":
                pytest.fail(f"{message} (required under CI=true)")
            pytest.skip(message)
        out = tmp_path_factory.mktemp("docs_site") / "site"
        env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
        proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                              cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stderr[-6000:]}"
        _BUILT["site"] = (out, proc.stderr)
    return _BUILT["site"]
