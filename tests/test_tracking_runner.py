"""The cell runner: leftovers of interrupted runs are cleaned, locks are kernel locks, _job_dir is narrow."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest
from hydra import compose, initialize_config_module

from regen_bench import app, cell
from regen_bench.tracking import runner


@pytest.fixture
def spec(tmp_path):
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        cfg = compose("config", overrides=["model=cl", f"paths.results={tmp_path}/results",
                                           f"paths.sweeps={tmp_path}/sweeps", "sweep_name=s"])
    return app.spec_from_config(cfg)


def _compute(spec, out, job_dir):
    (out / "record.json").write_text("{}")
    return {}


def test_the_next_run_removes_tmp_and_old_folders_of_an_interrupted_one(spec, tmp_path):
    sweep = tmp_path / "results" / "s"
    leftovers = [sweep / ".tmp-cl-seg-ab12cd_x", sweep / ".old-cl-seg-4242"]
    other = sweep / ".tmp-cl-seg-x-ab12cd_x"  # a cell named 'cl-seg-x' is not ours to clean
    for d in leftovers + [other]:
        d.mkdir(parents=True)
        (d / "status.json").write_text("{}")
    status = runner.execute_cell(spec, tmp_path / "job", _compute)
    assert status["status"] == "done"
    assert not any(d.exists() for d in leftovers)
    assert other.is_dir()
    assert sorted(p.name for p in sweep.iterdir()) == [".tmp-cl-seg-x-ab12cd_x", "cl-seg"]


def test_every_lock_of_a_cell_has_the_soft_fallback_off(spec, tmp_path, monkeypatch):
    import filelock

    made = []

    class Spy(filelock.FileLock):
        def __init__(self, *args, **kwargs):
            made.append((str(args[0]), kwargs.get("fallback_to_soft", True)))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(filelock, "FileLock", Spy)
    runner.execute_cell(spec, tmp_path / "job", _compute)
    cell.open_cell_storage(spec)
    names = {os.path.basename(path) for path, _ in made}
    assert {"s--cl-seg.lock", "storage.lock"} <= names and any("slot" in n for n in names), names
    assert all(off is False for _, off in made), made


def test_a_killed_holder_of_the_cell_lock_and_slot_does_not_block_the_next_run(spec, tmp_path):
    holder = textwrap.dedent(f"""
        import time
        from filelock import FileLock
        FileLock({str(tmp_path / 'sweeps' / 'locks' / 's--cl-seg.lock')!r}, fallback_to_soft=False).acquire()
        from regen_bench.tracking.runner import cell_slot
        from pathlib import Path
        with cell_slot(Path({str(tmp_path / 'sweeps' / 'slots')!r}), 1):
            print("holding", flush=True)
            time.sleep(600)
    """)
    (tmp_path / "sweeps" / "locks").mkdir(parents=True)
    proc = subprocess.Popen([sys.executable, "-c", holder], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "holding"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    spec.extra["max_parallel_cells"] = 1
    status = runner.execute_cell(spec, tmp_path / "job", _compute)
    assert status["status"] == "done"
    assert json.loads((tmp_path / "results" / "s" / "cl-seg" / "status.json").read_text())["status"] == "done"


def test_job_dir_falls_back_only_when_hydra_is_not_running(spec, monkeypatch):
    assert app._job_dir(spec).as_posix().endswith("sweeps/s/runs/cl-seg")
    from hydra.core.hydra_config import HydraConfig

    def broken():
        raise RuntimeError("a real bug")

    monkeypatch.setattr(HydraConfig, "get", staticmethod(broken))
    with pytest.raises(RuntimeError, match="a real bug"):
        app._job_dir(spec)
