"""``networks=reference``: cells evaluate on the committed refit networks instead of training.

results/reference-networks holds the refit networks of the committed reference cells
(``python -m regen_bench.reference_nets export``), by stage key. A cell run with
``networks=reference`` takes each network stage from there: the committed smoke records come
out again without training, a BIP variant on those networks equals the same variant computed by
training, and a configuration no reference cell trained fails naming the key it missed.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from regen_bench.reference_nets import check_networks, export_networks

ROOT = Path(__file__).resolve().parents[1]
NETWORKS = ROOT / "results" / "reference-networks"
SMOKE = ROOT / "results" / "reference" / "synthetic-smoke"
TIMING = ("bip_time_mean_s", "bip_time_p50_s", "bip_time_p99_s", "step_time_mean_s", "step_time_p50_s",
          "step_time_p99_s", "realtime_margin")
KEYS = ["table", "classification", "metric", "seed"]


def _run_cell(tmp: Path, *overrides, results=None, sweeps=None):
    cmd = [sys.executable, "-m", "regen_bench", "profile=smoke", "progress=false",
           f"paths.results={results or tmp / 'results'}", f"paths.sweeps={sweeps or tmp / 'sweeps'}", *overrides]
    return subprocess.run(cmd, cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True,
                          text=True, timeout=600)


def _metrics(cell: Path) -> pd.DataFrame:
    m = pd.read_csv(cell / "metrics.csv", dtype={"table": str})
    return m[~m["metric"].isin(TIMING)].sort_values(KEYS).reset_index(drop=True)


def _assert_same(ours: Path, theirs: Path):
    a, b = _metrics(ours), _metrics(theirs)
    assert a[KEYS].equals(b[KEYS]), (ours, theirs)
    np.testing.assert_allclose(a["value"].to_numpy(), b["value"].to_numpy(), rtol=1e-6, atol=1e-12,
                               equal_nan=True, err_msg=str(theirs / "metrics.csv"))


def _imported(cell: Path) -> dict:
    stages = json.loads((cell / "record.json").read_text())["stages"]
    return {s["stage"]: s.get("imported") for s in stages if s["stage"] in ("rwae", "mtl", "classifier")}


def test_the_committed_networks_cover_the_smoke_reference_and_are_intact():
    index = check_networks(NETWORKS)  # every file against its sha256
    for record in SMOKE.glob("*/record.json"):
        keys = [s["key"] for s in json.loads(record.read_text())["stages"]
                if s["stage"] in ("rwae", "mtl", "classifier")]
        assert keys and all(k in index["stages"] for k in keys), record
    total = sum(e["bytes"] for e in index["stages"].values())
    assert total < 100e6, total


@pytest.mark.parametrize("cell", ["rwae_cl-seg", "mtl_rwae-noseg"])
def test_the_committed_smoke_records_come_out_of_the_committed_networks(tmp_path, cell):
    model, seg = cell.split("-")
    proc = _run_cell(tmp_path, f"model={model}", f"segmentation={seg}", "networks=reference",
                     f"paths.networks={NETWORKS}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    ours = tmp_path / "results" / "synthetic-smoke" / cell
    assert set(_imported(ours).values()) == {"reference"}  # no network was trained
    _assert_same(ours, SMOKE / cell)


def test_a_bip_variant_on_exported_networks_equals_the_variant_trained(smoke_sweep, tmp_path):
    tmp, _ = smoke_sweep
    out = tmp_path / "networks"
    index = export_networks(tmp / "results", tmp / "sweeps" / "cache", out)
    assert all(json.loads((out / e["stage"] / k / "search.json").read_text())["search_history"] == []
               for k, e in index["stages"].items())  # the learning curves stay in the records
    variant = ["model=cl", "segmentation=noseg", "bip.filter=enkf", "sweep_name=enkf"]
    trained = _run_cell(tmp_path, *variant, results=tmp_path / "trained", sweeps=tmp / "sweeps")
    assert trained.returncode == 0, trained.stderr[-3000:]
    imported = _run_cell(tmp_path, *variant, "networks=reference", f"paths.networks={out}")
    assert imported.returncode == 0, imported.stderr[-3000:]
    ours = tmp_path / "results" / "enkf" / "cl-noseg"
    assert _imported(ours) == {"classifier": "reference"}
    _assert_same(ours, tmp_path / "trained" / "enkf" / "cl-noseg")


def test_a_configuration_no_reference_trained_fails_naming_the_key(tmp_path):
    proc = _run_cell(tmp_path, "model=cl", "segmentation=noseg", "model.input=displacement",
                     "networks=reference", f"paths.networks={NETWORKS}")
    assert proc.returncode != 0
    assert "networks=reference" in proc.stderr and "has no classifier networks for key classifier-" in proc.stderr
    assert not list((tmp_path / "sweeps" / "cache").glob("classifier/classifier-*/meta.json"))


def test_export_and_check_name_what_is_wrong(smoke_sweep, tmp_path):
    tmp, _ = smoke_sweep
    with pytest.raises(ValueError, match="has no complete artifact"):
        export_networks(tmp / "results", tmp_path / "empty-cache", tmp_path / "out")
    out = tmp_path / "copy"
    shutil.copytree(NETWORKS, out)
    victim = next(out.glob("classifier/*/model_s0.pt"))
    data = bytearray(victim.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte in the weights
    victim.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=str(victim.name)):
        check_networks(out)
    with pytest.raises(ValueError, match="index.json"):
        check_networks(tmp_path / "nowhere")
