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
