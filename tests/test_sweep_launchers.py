"""Cells in parallel (joblib) and as local submitit jobs with a machine-wide cap; a failing cell."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(tmp, *overrides, timeout=600):
    cmd = [sys.executable, "-m", "regen_bench", "+sweep=ablation", "profile=smoke", "model=cl",
           f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps", *overrides]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def _statuses(tmp):
    return {p.parent.name: json.loads(p.read_text()) for p in Path(tmp).glob("results/*/*/status.json")}


def _max_overlap(statuses):
    events = sorted([(s["started"], 1) for s in statuses.values()] +
                    [(s["finished"], -1) for s in statuses.values()])
    now = peak = 0
    for _, d in events:
        now += d
        peak = max(peak, now)
    return peak


@pytest.mark.parametrize("launcher", ["joblib_cells", "submitit_local_cells"])
def test_launchers_run_every_cell_within_the_cap(tmp_path, launcher):
    # both launchers start more cells at once than the cap of 1 (joblib: 2 workers; submitit_local: all
    # jobs), so only the machine-wide slots keep the computing cells to one at a time
    proc = _run(tmp_path, f"hydra/launcher={launcher}", "max_parallel_cells=1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    st = _statuses(tmp_path)
    assert set(st) == {"cl-seg", "cl-segw", "cl-noseg"}
    assert all(s["status"] == "done" for s in st.values()), st
    assert _max_overlap(st) == 1


def test_a_failing_cell_is_recorded_and_the_others_run(tmp_path):
    # a learning rate of 1e6 makes training diverge (NaN loss): that cell fails, the sweep goes on,
    # then exits non-zero and its summary names the failed cells and why
    proc = _run(tmp_path, "segmentation=seg,noseg", "model=cl,mtl_rwae",
                "tuning.space.lr.low=1e5", "tuning.space.lr.high=1e6")
    assert proc.returncode == 1, proc.stderr[-3000:]
    st = _statuses(tmp_path)
    assert len(st) == 4, "every cell ran"
    failed = {k: v for k, v in st.items() if v["status"] == "failed"}
    assert failed, st
    log = proc.stdout + proc.stderr
    assert f"{len(failed)} cell(s) failed" in log
    for name, s in failed.items():
        assert s["reason"], name
        assert f"{name}: {s['reason']}" in log
        assert (tmp_path / "results" / s["sweep"] / name / "record.json").is_file()
    assert not list(tmp_path.glob("results/*/.tmp-*"))
