"""Failures are loud: a failed single cell exits non-zero; a sweep with a failed cell exits non-zero after all ran."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from regen_bench.tracking import write_status
from regen_bench.tracking.summary import SweepSummary, failed_cells

ROOT = Path(__file__).resolve().parents[1]


def _run(tmp: Path, *overrides):
    cmd = [sys.executable, "-m", "regen_bench", "profile=smoke", "model=cl", f"paths.results={tmp}/results",
           f"paths.sweeps={tmp}/sweeps", *overrides]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_a_single_cell_on_a_truncated_file_fails_loudly_and_is_recorded(tmp_path):
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(b"PK\x03\x04" + bytes(100))
    proc = _run(tmp_path, "data=archive", f"data.path={bad}")
    assert proc.returncode != 0
    assert "cl-seg failed" in proc.stderr and str(bad) in proc.stderr, proc.stderr[-3000:]
    status = json.loads((tmp_path / "results" / "archive-smoke" / "cl-seg" / "status.json").read_text())
    assert status["status"] == "failed" and str(bad) in status["reason"]


def test_a_bad_setting_fails_before_anything_is_written(tmp_path):
    proc = _run(tmp_path, "gating.y_threshold=2")
    assert proc.returncode != 0
    assert "gating.y_threshold: expected a number in [0, 1], got 2" in proc.stderr, proc.stderr[-3000:]
    assert not (tmp_path / "results").exists()
    # Hydra's own job folder (.hydra/, the log) is all that exists: no cache, no study, no lock
    assert sorted(p.name for p in (tmp_path / "sweeps").iterdir()) == ["synthetic-smoke"]


def _summary_config(tmp: Path):
    return OmegaConf.create({"paths": {"results": str(tmp)}, "sweep_name": "s",
                             "profile": {"name": "thesis", "preview": False}})


def test_the_sweep_summary_names_failed_cells_and_exits_non_zero(tmp_path, caplog):
    cb = SweepSummary()
    cfg = _summary_config(tmp_path)
    write_status(tmp_path / "s" / "old-fail", status="failed", reason="from an earlier sweep", cell="old-fail",
                 sweep="s", seconds=1.0, started=0.0, finished=1.0)
    cb.on_multirun_start(config=cfg)
    now = time.time()
    write_status(tmp_path / "s" / "cl-seg", status="done", reason="", cell="cl-seg", sweep="s", seconds=1.0,
                 started=now, finished=now + 1)
    write_status(tmp_path / "s" / "cl-noseg", status="failed", reason="RuntimeError: loss became NaN",
                 cell="cl-noseg", sweep="s", seconds=1.0, started=now, finished=now + 1)
    with caplog.at_level(logging.INFO, logger="regen_bench"), pytest.raises(SystemExit) as info:
        cb.on_multirun_end(config=cfg)
    assert info.value.code == 1
    assert "1 cell(s) failed" in caplog.text and "cl-noseg: RuntimeError: loss became NaN" in caplog.text
    assert failed_cells(tmp_path / "s", since=cb.started) == {"cl-noseg": "RuntimeError: loss became NaN"}


def test_a_sweep_without_failures_ends_normally(tmp_path):
    cb = SweepSummary()
    cfg = _summary_config(tmp_path)
    cb.on_multirun_start(config=cfg)
    now = time.time()
    write_status(tmp_path / "s" / "cl-seg", status="done", reason="", cell="cl-seg", sweep="s", seconds=1.0,
                 started=now, finished=now + 1)
    cb.on_multirun_end(config=cfg)  # no SystemExit
