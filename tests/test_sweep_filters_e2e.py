"""End to end on the smoke profile: a cell with bip.filter=enkf and a library=single cell write
complete records, and Table 4.4 shows them as labelled variants beside the EKF cell."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _run(tmp, sweep_name, *overrides):
    cmd = [sys.executable, "-m", "regen_bench", "profile=smoke", "model=cl", "segmentation=noseg",
           f"sweep_name={sweep_name}", f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps",
           "progress=false", *overrides]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return tmp / "results" / sweep_name / "cl-noseg"


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("filters")
    return {"ekf": _run(tmp, "smoke-ekf"),
            "enkf": _run(tmp, "smoke-enkf", "bip.filter=enkf"),
            "single": _run(tmp, "smoke-single", "bip.library=single", "bip.filter=enkf")}, tmp


def test_records_are_complete_and_carry_the_filter(cells):
    dirs, _ = cells
    for name, d in dirs.items():
        status = json.loads((d / "status.json").read_text())
        assert status["status"] == "done", (name, status["reason"])
        for f in ("record.json", "metrics.csv", "examples.npz"):
            assert (d / f).stat().st_size > 0, (name, f)
        m = pd.read_csv(d / "metrics.csv", dtype={"table": str})
        t44 = m[m.table == "4.4"]
        assert set(t44.classification) == {"optimal", "nn"}
        assert t44[t44.metric == "bip_mse"]["value"].notna().all()
    axes = {n: json.loads((d / "record.json").read_text())["axes"] for n, d in dirs.items()}
    assert (axes["ekf"]["filter"], axes["enkf"]["filter"], axes["single"]["library"]) == ("ekf", "enkf", "single")
    single = pd.read_csv(dirs["single"] / "metrics.csv", dtype={"table": str})
    assert (single[(single.table == "4.4") & (single.metric == "coverage")]["value"] == 1.0).all()
    # the EnKF's library stage is keyed apart from the EKF's (its optimal metrics are not reused)
    keys = {n: {s["stage"]: s["key"] for s in json.loads((d / "record.json").read_text())["stages"]}
            for n, d in dirs.items()}
    assert keys["ekf"]["classifier"] == keys["enkf"]["classifier"]
    assert len({keys[n]["library"] for n in keys}) == 3


def test_table_44_labels_the_variants(cells):
    from regen_bench.reporting import tables as T
    from regen_bench.reporting.collect import load_results

    _, tmp = cells
    results = load_results(tmp / "results")
    configs = results.configurations(results.records["data"].iloc[0])
    assert sorted(configs["variant"]) == ["", "filter=enkf", "filter=enkf library=single"]
    table = T.table_44(T.summarise_metrics(results.metrics), configs)
    text = table.text.to_string()
    assert "filter=enkf" in text and "library=single" in text
