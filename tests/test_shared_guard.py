"""Tests that need ../shared/ skip locally but fail loudly under CI=true."""

from __future__ import annotations

import pytest

import _shared


def test_absent_shared_file_skips_locally(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="not available"):
        _shared.require_shared("no-such-folder", "x.npz")


def test_absent_shared_file_fails_under_ci(monkeypatch):
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        _shared.require_shared("no-such-folder", "x.npz")


def test_present_shared_path_is_returned(monkeypatch, tmp_path):
    monkeypatch.setattr(_shared, "SHARED", tmp_path)
    (tmp_path / "reference").mkdir()
    monkeypatch.setenv("CI", "true")
    assert _shared.require_shared("reference") == tmp_path / "reference"


def test_a_missing_service_skips_locally_and_fails_under_ci_with_one_line(monkeypatch):
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="no PostgreSQL"):
        _shared.skip_or_fail("no PostgreSQL server", "install postgresql")
    monkeypatch.setenv("CI", "true")   # what .ci/run exports
    with pytest.raises(pytest.fail.Exception) as exc:
        _shared.skip_or_fail("no Chromium browser on PATH", "apt-get install -y chromium chromium-driver")
    message = str(exc.value)
    assert "\n" not in message and message.startswith("no Chromium browser on PATH, and CI=true: apt-get")


def test_ci_run_exports_ci_true():
    from pathlib import Path

    script = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    assert "\nexport CI=true\n" in script
