"""Multi-host studies: a live trial keeps its heartbeat fresh, so a peer on another host never reaps it.

Two worker processes pose as two hosts (``socket.gethostname`` patched), so
the pid check does not apply and only heartbeats tell live from dead. The
grace period is short and the first run of index 0 is longer than it.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import optuna
from optuna.trial import TrialState

WORKER = textwrap.dedent("""
    import socket, sys, time
    from pathlib import Path
    host, journal, log, interval = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
    socket.gethostname = lambda: host  # pose as another machine
    from regen_bench.tuning import open_storage, parse_space, run_study
    space = parse_space({"lr": {"low": 1e-4, "high": 1e-1, "log": True}})
    slow_marker = Path(log).with_suffix(".slow")
    def objective(params, idx):
        if idx == 0 and not slow_marker.exists():  # the first run of index 0 outlives the grace period
            slow_marker.write_text(host)
            time.sleep(6.0)
        else:
            time.sleep(0.1)
        with open(log, "a") as fh:
            fh.write(f"{idx} {host}\\n")
        return {"value": params["lr"], "folds": [params["lr"]]}
    run_study(open_storage(journal, None), "cell", space, 4, seed=0, objective=objective,
              heartbeat_interval=None if interval == "off" else float(interval), grace_period=2.0)
""")


def _run_workers(tmp_path, interval: str):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    journal, log = tmp_path / "journal.log", tmp_path / "runs.log"
    procs = [subprocess.Popen([sys.executable, str(script), host, str(journal), str(log), interval],
                              stderr=subprocess.PIPE, text=True) for host in ("host-a", "host-b")]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    runs = [line.split() for line in log.read_text().splitlines()]
    from regen_bench.tuning import open_storage

    study = optuna.load_study(study_name="cell", storage=open_storage(str(journal), None))
    return runs, study.get_trials(deepcopy=False), "\n".join(errs)


def test_a_slow_trial_on_another_host_is_not_reaped(tmp_path):
    runs, trials, _ = _run_workers(tmp_path, "0.2")
    assert sorted(int(i) for i, _ in runs) == [0, 1, 2, 3], "every index finishes exactly once"
    assert len({host for _, host in runs}) == 2, "both workers ran trials"
    complete = sorted(t.user_attrs["trial_index"] for t in trials if t.state == TrialState.COMPLETE)
    assert complete == [0, 1, 2, 3]
    reaped = [t for t in trials if t.state == TrialState.FAIL and not t.user_attrs.get("yielded")]
    assert not reaped, "a live trial was reaped"
    slow = next(t for t in trials if t.state == TrialState.COMPLETE and t.user_attrs["trial_index"] == 0)
    assert slow.user_attrs["heartbeat"] > slow.datetime_start.timestamp() + 2.0, "the heartbeat was refreshed"


def test_without_the_refresh_the_peer_reaps_it_and_the_worker_survives(tmp_path):
    # the defect the refresh prevents: the peer fails the slow trial and reruns its index
    runs, trials, errs = _run_workers(tmp_path, "off")
    assert sorted(int(i) for i, _ in runs) == [0, 0, 1, 2, 3]
    assert [t.user_attrs["trial_index"] for t in trials
            if t.state == TrialState.FAIL and not t.user_attrs.get("yielded")] == [0]
    assert "its result is dropped and the index runs again" in errs
