"""The method axes end to end: the docs' worked generator (docs/methods/adding.md), the regressor and the BIP library with the
linear recogniser, at the smoke profile through the CLI; records of one format; the leaderboard."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from regen_bench.methods.docs import extract_code_block

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "docs" / "methods" / "adding.md"  # the page that documents the worked example


@pytest.fixture(scope="module")
def methods_run(tmp_path_factory):
    """The docs page's example files, then ``-m recognizer=linear generator=elapsed_mean,regressor,bip``."""
    tmp = tmp_path_factory.mktemp("methods")
    (tmp / "my_methods").mkdir()
    (tmp / "my_methods" / "__init__.py").write_text("")
    (tmp / "my_methods" / "elapsed_mean.py").write_text(extract_code_block(README, "my_methods/elapsed_mean.py"))
    (tmp / "myconf" / "generator").mkdir(parents=True)
    (tmp / "myconf" / "generator" / "elapsed_mean.yaml").write_text(
        extract_code_block(README, "myconf/generator/elapsed_mean.yaml"))
    env = {**os.environ, "PYTHONPATH": f"{tmp}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "regen_bench", "-m", f"hydra.searchpath=[file://{tmp / 'myconf'}]",
           "recognizer=linear", "generator=elapsed_mean,regressor,bip", "segmentation=noseg", "profile=smoke",
           f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps", "progress=false"]
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return tmp


def _metrics(cell: Path) -> pd.DataFrame:
    return pd.read_csv(cell / "metrics.csv")


def test_every_generator_writes_the_same_table_rows(methods_run):
    sweep = methods_run / "results" / "synthetic-smoke"
    cells = {p.parent.name: p.parent for p in sweep.glob("*/status.json")}
    assert sorted(cells) == ["logreg+elapsed_mean-noseg", "logreg+regressor-noseg", "logreg-noseg"]
    keys = {name: set(zip(f["table"].astype(str), f["classification"], f["metric"]))
            for name, f in ((n, _metrics(c)) for n, c in cells.items())}
    assert keys["logreg+elapsed_mean-noseg"] == keys["logreg+regressor-noseg"] == keys["logreg-noseg"]
    for name, cell in cells.items():
        assert json.loads((cell / "status.json").read_text())["status"] == "done", name
        f = _metrics(cell)
        nn = f[(f["table"].astype(str) == "4.4") & (f["classification"] == "nn")].set_index("metric")["value"]
        assert nn["bip_mse"] > 0 and nn["step_time_mean_s"] > 0 and nn["coverage"] > 0.5, name
    axes = json.loads((cells["logreg+regressor-noseg"] / "record.json").read_text())["axes"]
    assert axes["generator"] == "regressor" and axes["model"] == "logreg"
    trials = pd.read_csv(cells["logreg+regressor-noseg"] / "trials.csv")
    assert set(trials["role"]) == {"regressor"} and len(trials) == 2  # the profile's Optuna trials


def test_the_linear_recognizer_scores_what_the_linear_baseline_scores(methods_run):
    f = _metrics(methods_run / "results" / "synthetic-smoke" / "logreg-noseg")
    t43 = f[f["table"].astype(str) == "4.3"]
    ours = t43[t43["classification"] == "nn"].set_index("metric")["value"]
    base = t43[t43["classification"] == "linear"].set_index("metric")["value"]
    for m in ("cel", "accuracy", "balanced_accuracy", "f1_macro"):
        assert ours[m] == pytest.approx(base[m], rel=1e-9), m


def test_the_report_ranks_every_pair_beside_the_baselines(methods_run):
    out = methods_run / "report"
    proc = subprocess.run([sys.executable, "-m", "regen_bench.reporting.cli", str(methods_run / "results"),
                           "--out", str(out), "--tables-only"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    board = pd.read_csv(out / "tables" / "leaderboard.csv")
    assert set(board["generator"]) == {"elapsed_mean", "regressor", "bip", "-"}
    assert {"Hold start pose (baseline)", "Class mean, oracle timing (baseline)"} <= set(board["recogniser"])
    ranked = board["mse_nn"].to_numpy()
    assert list(board["rank"]) == list(range(1, len(board) + 1)) and (ranked[1:] >= ranked[:-1]).all()
    hold = board[board["recogniser"] == "Hold start pose (baseline)"]
    assert hold["mse_over_hold"].iloc[0] == pytest.approx(1.0)
    md = (out / "tables" / "leaderboard.md").read_text()
    assert "elapsed_mean" in md and "Median rec. MSE (NN)" in md
    t44 = (out / "tables" / "table_4_4.md").read_text()
    assert "generator=elapsed_mean" in t44 and "generator=regressor" in t44


def test_leaderboard_reads_the_per_recording_median_and_names_generators(tmp_path):
    from regen_bench.reporting.leaderboard import _median_recording_mse, generator_of

    rows = [{"cell": "c", "seed": s, "fold": 0, "classification": mode, "recording": r, "metric": metric,
             "value": v} for s, vals in ((0, (1.0, 2.0, 9.0)), (1, (3.0, 4.0, 5.0)))
            for r, v in enumerate(vals) for mode in ("nn", "hold") for metric in ("bip_mse", "phase_mae")]
    pd.DataFrame(rows).to_csv(tmp_path / "per_recording.csv", index=False)
    assert _median_recording_mse([tmp_path], "nn") == pytest.approx((2.0 + 4.0) / 2)
    assert _median_recording_mse([tmp_path / "absent"], "nn") != _median_recording_mse([tmp_path / "absent"], "nn")
    assert generator_of("") == "bip" and generator_of("generator=promp") == "promp"
    assert generator_of("filter=enkf") == "bip [filter=enkf]"
