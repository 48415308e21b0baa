"""End to end: the smoke ablation sweep, the thesis table identities, resume after kill -9, the report.

One uninterrupted smoke sweep (module fixture) is the reference; a second
sweep on a two-cell grid is SIGKILLed mid-way and rerun with the same
command, and its records must equal the reference's.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
TIMING = ("bip_time_mean_s", "bip_time_p50_s", "bip_time_p99_s", "step_time_mean_s", "step_time_p50_s",
          "step_time_p99_s", "realtime_margin")


def _sweep_cmd(tmp, *extra):
    return [sys.executable, "-m", "regen_bench", "+sweep=ablation", "profile=smoke",
            f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps", *extra]


def _env():
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


@pytest.fixture(scope="module")
def smoke(smoke_sweep):
    """The session's smoke sweep (tests/conftest.py), the same command as ``_sweep_cmd``."""
    return smoke_sweep


def _cells(results: Path):
    return {p.parent.name: p.parent for p in results.glob("*/*/status.json")}


def _metrics(cell_dir: Path) -> pd.DataFrame:
    return pd.read_csv(cell_dir / "metrics.csv", dtype={"table": str})


def _value(frame, table, mode, metric):
    v = frame[(frame.table == table) & (frame.classification == mode) & (frame.metric == metric)]["value"]
    assert len(v) >= 1, (table, mode, metric)
    return v.tolist()


def test_smoke_sweep_writes_nine_complete_records(smoke):
    tmp, seconds = smoke
    cells = _cells(tmp / "results")
    expected = {f"{m}-{s}" for m in ("mtl_rwae", "rwae_cl", "cl") for s in ("seg", "segw", "noseg")}
    assert set(cells) == expected
    for name, d in cells.items():
        status = json.loads((d / "status.json").read_text())
        assert status["status"] == "done", (name, status["reason"])
        for f in ("record.json", "metrics.csv", "trials.csv", "confusion.csv", "history.csv",
                  "class_distribution.csv", "zcv_example.csv", "examples.npz", "per_class.csv"):
            assert (d / f).stat().st_size > 0, (name, f)
        m = _metrics(d)
        assert set(m.classification[m.table == "4.4"]) == {"optimal", "nn"}
        rec = json.loads((d / "record.json").read_text())
        assert rec["environment"]["versions"]["torch"].startswith("2.13")
        assert rec["dataset"]["fingerprint"]
    assert not list((tmp / "results").glob("*/.tmp-*")), "no half-written records"


def test_thesis_identities_hold_through_shared_stages(smoke):
    tmp, _ = smoke
    cells = _cells(tmp / "results")
    # Table 4.3: the RWAE of RWAE + CL is one model for Seg, SegW and NoSeg
    mses = [_value(_metrics(cells[f"rwae_cl-{s}"]), "4.3", "nn", "mse") for s in ("seg", "segw", "noseg")]
    assert mses[0] == mses[1] == mses[2]
    # Table 4.3 caption: CL-only uses the same classifier as RWAE + CL
    for s in ("seg", "segw", "noseg"):
        for metric in ("cel", "accuracy"):
            assert _value(_metrics(cells[f"rwae_cl-{s}"]), "4.3", "nn", metric) == \
                _value(_metrics(cells[f"cl-{s}"]), "4.3", "nn", metric)
    # Table 4.4: CL Seg and CL SegW share one raw-joint library -> identical optimal-classification rows
    a, b = _metrics(cells["cl-seg"]), _metrics(cells["cl-segw"])
    for metric in ("bip_mse", "bip_time_mean_s", "coverage", "bip_rmse_cm"):
        assert _value(a, "4.4", "optimal", metric) == _value(b, "4.4", "optimal", metric)
    # and the records say which stages were reused
    rec = json.loads((cells["rwae_cl-noseg"] / "record.json").read_text())
    assert any(st["stage"] == "rwae" for st in rec["stages"])
    reused = {(name, st["stage"]) for name, c in cells.items()
              for st in json.loads((c / "record.json").read_text())["stages"] if st["reused"]}
    # the grid runs seg, segw, noseg in turn: the plain RWAE is segmentation-free, CL-only reuses the
    # classifier of RWAE + CL, and SegW reuses Seg's libraries (same segments) and their optimal metrics
    assert reused == {("rwae_cl-segw", "rwae"), ("rwae_cl-noseg", "rwae"), ("cl-seg", "classifier"),
                      ("cl-segw", "classifier"), ("cl-noseg", "classifier"), ("rwae_cl-segw", "library"),
                      ("rwae_cl-segw", "optimal"), ("cl-segw", "library"), ("cl-segw", "optimal")} | {
        (f"{m}-{s}", "baselines") for m in ("rwae_cl", "cl") for s in ("seg", "segw", "noseg")}  # per setting


def test_rerun_skips_finished_cells(smoke):
    tmp, first = smoke
    before = {n: (d / "metrics.csv").read_bytes() for n, d in _cells(tmp / "results").items()}
    t0 = time.perf_counter()
    proc = subprocess.run(_sweep_cmd(tmp), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    log = proc.stderr + proc.stdout
    assert "already done" in log and "+force=true" in log and "sweep_name=" in log
    assert "smoke-grade preview" in log and "profile=thesis" in log
    after = {n: (d / "metrics.csv").read_bytes() for n, d in _cells(tmp / "results").items()}
    assert before == after


@pytest.mark.parametrize("batched", ["true", "false"])
def test_kill_and_resume_gives_the_uninterrupted_records(smoke, tmp_path, batched):
    """Killed while a batch of members trains (tuning.batched=true: both trials are claimed
    together, so the kill lands mid-batch) or while one trial trains (false); the reference
    records are the batched sweep's, so this also checks the two paths agree (pandas' default
    float tolerance, rtol 1e-5)."""
    ref_tmp, _ = smoke
    grid = ["segmentation=seg", "model=mtl_rwae,cl", f"tuning.batched={batched}"]
    cmd = _sweep_cmd(tmp_path, *grid)
    proc = subprocess.Popen(cmd, cwd=ROOT, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    journal = tmp_path / "sweeps" / "optuna" / "journal.log"
    deadline = time.time() + 300
    # kill -9 as soon as the second trial of the first study is claimed, i.e. in the middle of it
    while time.time() < deadline and proc.poll() is None:
        if journal.exists() and '"trial_index":1}' in journal.read_text(errors="ignore"):
            break
        time.sleep(0.01)
    killed = proc.poll() is None
    if killed:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert killed, "the sweep finished before it could be interrupted"
    assert not list((tmp_path / "results").glob("*/*/status.json")), "killed before any cell finished"
    resumed = subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "left running by a dead worker" in resumed.stdout + resumed.stderr, "the killed trial was not rerun"
    cells = _cells(tmp_path / "results")
    ref = _cells(ref_tmp / "results")
    assert set(cells) == {"mtl_rwae-seg", "cl-seg"}
    assert not list((tmp_path / "results").glob("*/.tmp-*")), "the killed run's temporary record was left"
    for name, d in cells.items():
        a, b = _metrics(d), _metrics(ref[name])
        a, b = (f[~f.metric.isin(TIMING)].reset_index(drop=True) for f in (a, b))
        pd.testing.assert_frame_equal(a, b)
        trials = pd.read_csv(d / "trials.csv")
        assert not trials.duplicated(["role", "trial"]).any(), "an interrupted trial ran twice"
        pd.testing.assert_frame_equal(trials.drop(columns=["cell"]),
                                      pd.read_csv(ref[name] / "trials.csv").drop(columns=["cell"]))


def test_report_from_the_smoke_sweep(smoke, tmp_path):
    tmp, _ = smoke
    out = tmp_path / "report"
    proc = subprocess.run([sys.executable, "-m", "regen_bench.reporting.cli", str(tmp / "results"),
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / "index.md").stat().st_size > 0 and (out / "index.html").stat().st_size > 0
    tables = sorted(out.rglob("*.csv"))
    assert tables
    for f in out.rglob("*"):
        if f.is_file():
            assert f.stat().st_size > 0, f
    t43 = [f for f in tables if "4_3" in f.name or "4.3" in f.name]
    assert t43, [f.name for f in tables]
    text = t43[0].read_text()
    for cell in ("mtl_rwae", "rwae_cl", "cl"):
        assert cell in text
    # every metric table of a fresh sweep has its baselines, per segmentation setting
    t43 = pd.read_csv(out / "tables" / "table_4_3.csv", keep_default_na=False)
    t44 = pd.read_csv(out / "tables" / "table_4_4.csv", keep_default_na=False)
    for table, names in ((t43, ("majority", "linear")), (t44, ("hold", "class_mean"))):
        assert {(m, s) for m, s in zip(table["model"], table["segmentation"])} >= {
            (m, s) for m in names for s in ("seg", "segw", "noseg")}
    ratios = pd.to_numeric(t44.loc[t44["model"].isin(["mtl_rwae", "rwae_cl", "cl"]), "nn_bip_mse_over_hold_mean"])
    assert ratios.notna().all() and (ratios > 0).all()
    basis = pd.read_csv(out / "tables" / "bip_basis.csv", keep_default_na=False)
    assert len(basis) == 9 and (basis["status"] == "done").all()
    # no thesis-profile run among the smoke records: the comparison says so instead of comparing
    assert "no thesis-profile run" in (out / "tables" / "thesis_comparison.md").read_text()


REFERENCE = ROOT / "results" / "reference" / "synthetic-smoke"


def test_the_committed_smoke_reference_reproduces(smoke):
    """results/reference/synthetic-smoke (``python -m regen_bench +sweep=ablation profile=smoke
    paths.results=results/reference``) is what the current code computes: same cells, same metric
    rows, same values (timings excluded). rtol 1e-6 for every metric, from how each is computed:
    the linear baseline is solved to its exact optimum (Newton-Cholesky, gradient tolerance 1e-10:
    ~1e-13 relative under a perturbation of its inputs; lbfgs at its default tolerance moved the CEL
    by 5e-6 between two x86-64 CPUs), the majority / hold / class-mean baselines are closed forms,
    the networks train single-threaded in float32 from fixed seeds (the same kernels give the same
    bits; the one metric reported to move on another x86-64 CPU was the linear baseline's) and the
    BIPs are deterministic float64 filters."""
    import numpy as np

    tmp, _ = smoke
    assert REFERENCE.is_dir(), f"{REFERENCE} is missing: regenerate it with the command above"
    ours = {p.parent.name: p.parent for p in (tmp / "results" / "synthetic-smoke").glob("*/status.json")}
    ref = {p.parent.name: p.parent for p in REFERENCE.glob("*/status.json")}
    assert sorted(ours) == sorted(ref)
    keys = ["table", "classification", "metric", "seed"]
    for name in sorted(ref):
        a, b = (_metrics(d) for d in (ours[name], ref[name]))
        a, b = (f[~f["metric"].isin(TIMING)].sort_values(keys).reset_index(drop=True) for f in (a, b))
        assert a[keys + ["cell", "model", "segmentation"]].equals(b[keys + ["cell", "model", "segmentation"]]), name
        np.testing.assert_allclose(a["value"].to_numpy(), b["value"].to_numpy(), rtol=1e-6, atol=1e-12,
                                   equal_nan=True, err_msg=f"{name}: {REFERENCE / name / 'metrics.csv'}")


def test_force_recomputes_a_finished_record_from_the_stage_cache(smoke):
    tmp, _ = smoke
    cell = _cells(tmp / "results")["cl-seg"]
    before = json.loads((cell / "status.json").read_text())
    cmd = [sys.executable, "-m", "regen_bench", "profile=smoke", "model=cl", "segmentation=seg", "+force=true",
           f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps"]
    proc = subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "already done" not in proc.stderr + proc.stdout
    after = json.loads((cell / "status.json").read_text())
    assert after["status"] == "done" and after["finished"] > before["finished"]
    stages = json.loads((cell / "record.json").read_text())["stages"]
    assert [st["stage"] for st in stages if not st["reused"]] == ["prep"], stages
