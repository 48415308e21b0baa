"""StageCache across real processes: one computation per key, crash safety.

Workers are separate interpreters (``python worker.py``), as joblib/loky
workers or jobs on other machines would be.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from filelock import FileLock

from regen_bench.cache import StageCache, load_arrays, save_arrays, stage_key

REPO = Path(__file__).resolve().parents[1]

WORKER = textwrap.dedent("""
    import json, os, sys, time
    from pathlib import Path
    import numpy as np
    from regen_bench.cache import StageCache, save_arrays

    root, stage, key, counter, go, enabled, sleep = sys.argv[1:]
    Path(go + f".ready-{os.getpid()}").touch()
    while not os.path.exists(go):
        time.sleep(0.005)

    def compute(directory):
        with open(counter, "a") as fh:
            fh.write(f"{os.getpid()}\\n")
        time.sleep(float(sleep))
        save_arrays(directory / "x.npz", x=np.arange(5) * 2)
        return {"pid": os.getpid()}

    cache = StageCache(root, enabled=enabled == "1", lock_timeout=60)
    hit = cache.get_or_compute(stage, key, compute)
    print(json.dumps({"path": str(hit.path), "reused": hit.reused}))
""")


def _start(tmp_path, root, key, *, sleep, enabled=True, tag="w"):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(REPO), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
        "OMP_NUM_THREADS": "1"}
    args = [sys.executable, str(script), str(root), "rwae", key,
            str(tmp_path / "counter.txt"), str(tmp_path / f"go-{tag}"),
            "1" if enabled else "0", str(sleep)]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def _wait_for(predicate, timeout=20.0, what="condition"):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def _release(tmp_path, procs, tag="w"):
    _wait_for(lambda: len(list(tmp_path.glob(f"go-{tag}.ready-*"))) == len(procs),
              what="workers to start")
    (tmp_path / f"go-{tag}").touch()


def _counter_lines(tmp_path):
    path = tmp_path / "counter.txt"
    return path.read_text().splitlines() if path.exists() else []


def test_two_processes_compute_a_missing_key_once(tmp_path):
    root = tmp_path / "cache"
    key = stage_key("rwae", "1", {"h": 8}, seed=0)
    procs = [_start(tmp_path, root, key, sleep=1.0) for _ in range(2)]
    _release(tmp_path, procs)
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
        results.append(json.loads(out.strip().splitlines()[-1]))
    assert len(_counter_lines(tmp_path)) == 1
    assert results[0]["path"] == results[1]["path"] == str(root / "rwae" / key)
    assert sorted(r["reused"] for r in results) == [False, True]
    np.testing.assert_array_equal(load_arrays(root / "rwae" / key / "x.npz")["x"],
                                  np.arange(5) * 2)
    assert not list((root / "rwae").glob(".tmp-*"))


def test_sigkill_mid_compute_publishes_nothing_and_lock_is_not_stale(tmp_path):
    root = tmp_path / "cache"
    key = stage_key("rwae", "1", {"h": 16}, seed=0)
    proc = _start(tmp_path, root, key, sleep=60)
    _release(tmp_path, [proc])
    _wait_for(lambda: len(_counter_lines(tmp_path)) == 1, what="compute to start")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL

    stage_dir = root / "rwae"
    assert not (stage_dir / key).exists()
    orphans = list(stage_dir.glob(f".tmp-{key}-{proc.pid}-*"))
    assert len(orphans) == 1  # the crash left only an untrusted tmp dir
    lock_path = stage_dir / f"{key}.lock"
    assert lock_path.exists()
    # The kernel released the dead holder's flock: the lock file is not stale.
    probe = FileLock(lock_path, timeout=0)
    probe.acquire()
    probe.release()

    cache = StageCache(root, lock_timeout=5)
    assert cache.lookup("rwae", key) is None

    def compute(directory):
        save_arrays(directory / "x.npz", x=np.arange(5) * 2)

    hit = cache.get_or_compute("rwae", key, compute)
    assert not hit.reused and hit.path == stage_dir / key
    assert not orphans[0].exists()  # removed while holding the key's lock
    np.testing.assert_array_equal(load_arrays(hit.path / "x.npz")["x"], np.arange(5) * 2)
    assert StageCache(root).get_or_compute("rwae", key, compute).reused


def test_sigkilled_cache_off_scratch_is_swept(tmp_path):
    root = tmp_path / "cache"
    key = stage_key("rwae", "1", {"h": 4})
    proc = _start(tmp_path, root, key, sleep=60, enabled=False)
    _release(tmp_path, [proc])
    _wait_for(lambda: len(_counter_lines(tmp_path)) == 1, what="compute to start")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    scratch = [p for p in (root / ".scratch").iterdir() if p.is_dir()]
    assert len(scratch) == 1
    live = StageCache(root, enabled=False)
    mine = live.get_or_compute("rwae", key, lambda d: None).path
    StageCache(root, stale_after_s=0)  # sweeps the dead one, not the live one
    assert not scratch[0].exists() and mine.exists()
    live.close()
    assert not mine.exists()
    assert not list((root / ".scratch").iterdir())


def test_a_live_holder_blocks_until_timeout(tmp_path):
    cache = StageCache(tmp_path, lock_timeout=0.2)
    key = stage_key("rwae", "1", {})
    (tmp_path / "rwae").mkdir()
    holder = FileLock(tmp_path / "rwae" / f"{key}.lock")
    with holder:
        with pytest.raises(TimeoutError):
            cache.get_or_compute("rwae", key, lambda d: None)
    assert not cache.get_or_compute("rwae", key, lambda d: None).reused
