"""Test-session settings and session-wide fixtures.

- One BLAS thread (set before numpy is imported), as the cells use: the sampling BIP filters
  multiply many small matrices, and OpenBLAS threads spinning on the shared CI cores cost up to
  ~80x CPU time there (regen_bench/__main__.py sets the same default).
- One smoke ablation sweep and one report of it, shared by every module. The sweep is the most
  expensive fixture of the suite; building it once keeps CI short. Tests must treat both folders
  as read-only (copy them to ``tmp_path`` to change anything).
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def smoke_sweep(tmp_path_factory):
    """``(tmp, seconds)``: the nine-cell smoke sweep with records under ``tmp/results/<sweep>/``
    and its Optuna journal at ``tmp/sweeps/optuna/journal.log``."""
    tmp = tmp_path_factory.mktemp("smoke")
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "regen_bench", "+sweep=ablation", "profile=smoke",
                           f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return tmp, time.perf_counter() - t0


@pytest.fixture(scope="session")
def smoke_report(smoke_sweep, tmp_path_factory):
    """A report (tables, figures, short GIFs) of the smoke sweep, built once: its folder."""
    from regen_bench.reporting.cli import build_report

    out = tmp_path_factory.mktemp("smoke_report") / "report"
    build_report([smoke_sweep[0] / "results"], out, max_frames=8)
    return out
