"""Two workers share one cell's study through a real PostgreSQL server.

`.ci/run` starts the server and exports REGEN_TEST_PG_URL; without it the
test starts its own throwaway server when initdb/pg_ctl exist, else skips (fails under CI=true).
"""

import os
import shutil
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from _shared import skip_or_fail

WORKER = textwrap.dedent("""
    import os, sys, time
    from regen_bench.tuning import open_storage, parse_space, run_study
    url, log = sys.argv[1], sys.argv[2]
    space = parse_space({"lr": {"low": 1e-4, "high": 1e-1, "log": True}})
    def objective(params, idx):
        time.sleep(0.3)
        with open(log, "a") as fh:
            fh.write(f"{idx} {os.getpid()}\\n")
        return {"value": params["lr"], "folds": [params["lr"]]}
    run_study(open_storage(url, None), "cell", space, 8, seed=0, objective=objective)
""")


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture(scope="module")
def pg_url(tmp_path_factory):
    url = os.environ.get("REGEN_TEST_PG_URL")
    if url:
        yield url
        return
    if not (shutil.which("initdb") and shutil.which("pg_ctl")):
        skip_or_fail("no PostgreSQL server (REGEN_TEST_PG_URL unset, initdb/pg_ctl not found)",
                     "install postgresql (initdb, pg_ctl) or export REGEN_TEST_PG_URL")
    import tempfile

    root = Path(tempfile.mkdtemp(prefix="regen-pg-"))  # outside pytest's 0700 tmp: postgres must reach it
    os.chmod(root, 0o755)
    runas = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
    if runas:
        shutil.chown(root, "postgres")
    port = _free_port()
    subprocess.run(runas + ["initdb", "-D", str(root / "data"), "-U", "regen", "--auth=trust"],
                   check=True, capture_output=True)
    subprocess.run(runas + ["pg_ctl", "-D", str(root / "data"), "-l", str(root / "log"), "-w", "-o",
                            f"-c listen_addresses=127.0.0.1 -p {port} -k {root}", "start"],
                   check=True, capture_output=True)
    try:
        yield f"postgresql+psycopg://regen@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(runas + ["pg_ctl", "-D", str(root / "data"), "-m", "fast", "stop"], capture_output=True)
        shutil.rmtree(root, ignore_errors=True)


def test_two_workers_share_a_study_without_lost_or_duplicated_trials(pg_url, tmp_path):
    import optuna

    from regen_bench.tuning import completed_trials, open_storage

    name = f"cell-{os.getpid()}"
    storage = open_storage(pg_url, None)
    optuna.create_study(storage=storage, study_name=name)  # schema + study created once, before workers
    script = tmp_path / "worker.py"
    script.write_text(WORKER.replace('"cell"', repr(name)))
    log = tmp_path / "calls.log"
    procs = [subprocess.Popen([sys.executable, str(script), pg_url, str(log)]) for _ in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    lines = [line.split() for line in log.read_text().splitlines()]
    calls = sorted(int(idx) for idx, _ in lines)
    assert calls == list(range(8)), "every trial index ran exactly once across both workers"
    workers = {int(pid) for _, pid in lines}
    assert workers == {p.pid for p in procs}, "both workers ran trials"
    study = optuna.load_study(study_name=name, storage=storage)
    done = completed_trials(study)
    assert sorted(done) == list(range(8))
    assert sum(t.state.name == "COMPLETE" for t in study.get_trials()) == 8
