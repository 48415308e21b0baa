import json
import subprocess
import sys
from pathlib import Path

import pytest

from regen_bench.bench import bip as bench_bip
from regen_bench.bench.__main__ import main as dispatch

from _shared import require_shared

REF = Path(__file__).resolve().parents[1] / ".." / "shared" / "reference" / "intprim"
ARGS = ["--dofs", "4", "8", "--bases", "8", "--demos", "6", "--steps", "3", "--warmup", "1", "--trials", "1",
        "--threads", "0", "--no-plot", "--json"]


def test_bench_json(tmp_path, capsys):
    assert bench_bip.main(ARGS + ["--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["timings"]
    assert {(r["impl"], r["dofs"]) for r in rows} == {(i, d) for i in ("regen", "dense", "enkf", "pf")
                                                      for d in (4, 8)}
    # same DOFs and bases as the EKF rows, one row per member count
    assert {(r["impl"], r["members"]) for r in rows} == {("regen", 0), ("dense", 0), ("enkf", 25), ("enkf", 200),
                                                         ("pf", 25), ("pf", 200)}
    for r in rows:
        assert {"impl", "members", "dofs", "observed_dofs", "basis", "median_s", "p99_s"} <= set(r)
        assert r["observed_dofs"] == r["dofs"] // 2 and 0 < r["median_s"] <= r["p99_s"] * (1 + 1e-12)
    assert (tmp_path / "bip_timings.csv").is_file()
    assert "reference" not in out


def test_bench_reference(tmp_path, capsys):
    require_shared("reference", "intprim", "outputs_small.npz")
    assert bench_bip.main(ARGS[:2] + ["4"] + ARGS[3:] + ["--impls", "regen", "--out", str(tmp_path),
                                                        "--reference", str(REF)]) == 0
    out = json.loads(capsys.readouterr().out)
    cases = out["reference_cases"]
    assert {(r["case"], r["variant"], r["mode"]) for r in cases} == {
        (c, v, m) for c in ("small", "latent", "cyclic") for v in ("enkf_demos", "enkf_prior200", "pf_demos",
                                                                   "pf_prior200") for m in ("robust", "reference")}
    assert all(r["reference_s"] > 0 and r["speedup"] > 0 for r in cases)
    recs = out["reference"]
    assert {r["case"] for r in recs} == {"small", "cyclic", "latent", "full"}
    assert {r["mode"] for r in recs} >= {"train", "reference", "robust"}
    assert all({"case", "mode", "quantity", "max_rel_error", "tolerance", "ok"} <= set(r) for r in recs)
    assert all(r["ok"] for r in recs)


def test_dispatcher(tmp_path):
    assert dispatch(["no_such_bench"]) == 2
    r = subprocess.run([sys.executable, "-m", "regen_bench.bench", "bip", *ARGS[:-1], "--out", str(tmp_path),
                        "--dofs", "4", "--impls", "regen", "--threads", "1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "bip_timings.csv").is_file()
