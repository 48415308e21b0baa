"""Outer cross-validation (``evaluation.outer_folds`` / ``evaluation.outer_search``): the folds,
their validation, the pooled record, and a K = 3 smoke cell killed in a later fold and resumed."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from _data_helpers import synthetic
from regen_bench.data import prepare_dataset
from regen_bench.data.prepare import outer_split
from regen_bench.tracking.cell_record import pool_fold_metrics
from regen_bench.tracking.records import METRIC_COLUMNS
from regen_bench.validation import config_problems

ROOT = Path(__file__).resolve().parents[1]
TIMING = ("bip_time_mean_s", "bip_time_p50_s", "bip_time_p99_s", "step_time_mean_s", "step_time_p50_s",
          "step_time_p99_s", "realtime_margin")


def test_outer_folds_test_every_recording_once_and_keep_subject_pairs_together():
    labels = np.repeat(np.arange(4), 15)
    groups = np.tile(np.arange(12), 5)
    folds = outer_split(labels, groups, 3, seed=0)
    tested = np.concatenate([te for _, te in folds])
    assert sorted(tested.tolist()) == list(range(60))          # each recording tested exactly once
    for tr, te in folds:
        assert not set(groups[tr]) & set(groups[te])             # no subject pair on both sides
        assert sorted(np.concatenate([tr, te]).tolist()) == list(range(60))
    assert outer_split(labels, groups, 3, seed=0)[1][1].tolist() == folds[1][1].tolist()  # seeded
    # no groups (e.g. NuiSI): stratified by class, every class in every test part
    plain = outer_split(labels, None, 5, seed=1)
    assert sorted(np.concatenate([te for _, te in plain]).tolist()) == list(range(60))
    assert all(np.bincount(labels[te], minlength=4).tolist() == [3, 3, 3, 3] for _, te in plain)
    with pytest.raises(ValueError, match="evaluation.outer_folds"):
        outer_split(labels[:2], None, 3, seed=0)


def test_a_single_split_keeps_its_fingerprint_and_folds_move_it():
    ds = synthetic(n=48)
    base = prepare_dataset(ds, setting="noseg")
    assert prepare_dataset(ds, setting="noseg", outer_folds=1, outer_fold=2).fingerprint == base.fingerprint
    f0, f1 = (prepare_dataset(ds, setting="noseg", outer_folds=3, outer_fold=k) for k in (0, 1))
    assert len({base.fingerprint, f0.fingerprint, f1.fingerprint}) == 3
    assert not set(f0.test_idx) & set(f1.test_idx)
    for tr, va in f0.folds:                                      # inner folds from the training part only
        assert set(tr) | set(va) <= set(f0.train_idx)


@pytest.mark.parametrize("key,value,expected", [("outer_folds", 0, "an integer >= 1"),
                                                ("outer_folds", 2.5, "an integer >= 1"),
                                                ("outer_search", "all", "one of")])
def test_evaluation_options_are_validated(key, value, expected):
    ev = {"outer_folds": 1, "outer_search": "each", key: value}
    problems = [p for p in config_problems({"evaluation": ev}) if p.startswith("evaluation.")]
    assert len(problems) == 1 and f"evaluation.{key}: expected" in problems[0] and expected in problems[0]


def test_pooled_metrics_weight_the_folds_by_their_test_frames():
    rows = [{"cell": "c", "data": "d", "segmentation": "s", "model": "m", "seed": 0, "table": "4.3",
             "classification": "nn", "metric": "accuracy", "value": v, "fold": k}
            for k, v in enumerate([0.5, 1.0, float("nan")])]
    pooled = pool_fold_metrics(pd.DataFrame(rows), {0: 30, 1: 10, 2: 50})
    assert list(pooled.columns) == METRIC_COLUMNS and len(pooled) == 1
    assert pooled["value"].iloc[0] == pytest.approx((0.5 * 30 + 1.0 * 10) / 40)   # the NaN fold left out


# ---------------------------------------------------------------------------------- end to end

FAIL_ONCE = """
import sys
import regen_bench.cell as cell
real = cell._compute_fold
def failing(spec, fold, *args, **kwargs):
    if fold == 2:
        raise RuntimeError("simulated kill in outer fold 2")
    return real(spec, fold, *args, **kwargs)
cell._compute_fold = failing
sys.argv = ["regen_bench", *sys.argv[1:]]
from regen_bench.__main__ import main
main()
"""


def _run(tmp, *extra, script=None):
    args = ["profile=smoke", "model=cl", "segmentation=noseg", "evaluation.outer_folds=3",
            f"paths.results={tmp}/results", f"paths.sweeps={tmp}/sweeps", *extra]
    cmd = [sys.executable, "-c", script, *args] if script else [sys.executable, "-m", "regen_bench", *args]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})


def _record(tmp):
    (d,) = [p.parent for p in (tmp / "results").glob("*/*/status.json")]
    return d


def _files(d):
    out = {}
    for name in ("metrics.csv", "fold_metrics.csv", "per_recording.csv"):
        f = pd.read_csv(d / name, dtype={"table": str})
        out[name] = f[~f["metric"].isin(TIMING)].reset_index(drop=True)
    return out


@pytest.fixture(scope="module")
def kfold(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("kfold")
    proc = _run(tmp)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return _record(tmp)


def test_a_three_fold_cell_tests_every_recording_once(kfold):
    rec = json.loads((kfold / "record.json").read_text())
    outer = rec["outer_folds"]
    assert outer["k"] == 3 and outer["search"] == "each" and [f["fold"] for f in outer["folds"]] == [0, 1, 2]
    tested = [i for f in outer["folds"] for i in f["test_recordings"]]
    assert sorted(tested) == list(range(rec["dataset"]["recordings"]))
    per = pd.read_csv(kfold / "per_recording.csv")
    assert list(per.columns) == ["cell", "seed", "fold", "classification", "recording", "metric", "value"]
    nn = per[(per.classification == "nn") & (per.metric == "accuracy") & (per.seed == 0)]
    assert sorted(nn["recording"]) == sorted(tested)
    for f in outer["folds"]:
        assert sorted(nn[nn.fold == f["fold"]]["recording"]) == sorted(f["test_recordings"])
    # the pooled accuracy is the frame-weighted mean of the folds' (a mean over all test frames)
    folds = pd.read_csv(kfold / "fold_metrics.csv", dtype={"table": str})
    acc = folds[(folds.classification == "nn") & (folds.metric == "accuracy") & (folds.seed == 0)]
    w = {f["fold"]: f["test_frames"] for f in outer["folds"]}
    pooled = pd.read_csv(kfold / "metrics.csv", dtype={"table": str})
    got = pooled[(pooled.classification == "nn") & (pooled.metric == "accuracy") & (pooled.seed == 0)]["value"]
    assert got.iloc[0] == pytest.approx(sum(acc.value * acc.fold.map(w)) / sum(w.values()))
    assert {st["fold"] for st in rec["stages"]} == {0, 1, 2}


def test_the_history_keeps_the_inner_search_fold_beside_the_outer_fold(kfold):
    """history.csv under K outer folds: ``fold`` is the search's inner CV fold (profile=smoke: 2),
    ``outer_fold`` the outer one; each outer fold holds every trial x inner fold and the refits."""
    hist = pd.read_csv(kfold / "history.csv")
    assert list(hist.columns) == ["cell", "seed", "role", "epoch", "split", "loss", "recon", "mmd", "cel",
                                  "stage", "trial", "fold", "outer_fold"]
    search = hist[hist["stage"] == "search"]
    assert sorted(search["outer_fold"].unique()) == [0, 1, 2]
    for _, g in search.groupby("outer_fold"):
        assert sorted(g["fold"].unique()) == [0, 1]
    assert sorted(hist.loc[hist["stage"] == "refit", "outer_fold"].unique()) == [0, 1, 2]


def test_records_learning_curves_refit_keeps_the_refits_curves_only(kfold, tmp_path):
    proc = _run(tmp_path, "records.learning_curves=refit", f"paths.sweeps={kfold.parents[2] / 'sweeps'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    hist = pd.read_csv(_record(tmp_path) / "history.csv")
    assert set(hist["stage"]) == {"refit"} and sorted(hist["outer_fold"].unique()) == [0, 1, 2]
    full = pd.read_csv(kfold / "history.csv")
    assert len(hist) == (full["stage"] == "refit").sum()
    for metric_file in ("metrics.csv", "per_recording.csv"):  # the same numbers otherwise
        ours, theirs = _files(_record(tmp_path))[metric_file], _files(kfold)[metric_file]
        pd.testing.assert_frame_equal(ours, theirs)


def test_a_kill_in_a_later_fold_resumes_per_fold_to_the_uninterrupted_record(kfold, tmp_path):
    failed = _run(tmp_path, script=FAIL_ONCE)
    assert failed.returncode != 0 and "simulated kill in outer fold 2" in failed.stdout + failed.stderr
    resumed = _run(tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    d = _record(tmp_path)
    stages = json.loads((d / "record.json").read_text())["stages"]
    reused = {st["fold"] for st in stages if st["stage"] != "prep" and st["reused"]}
    computed = {st["fold"] for st in stages if st["stage"] != "prep" and not st["reused"]}
    assert reused == {0, 1} and computed == {2}       # folds 0 and 1 came from the stage cache
    ours, ref = _files(d), _files(kfold)
    for name in ours:
        pd.testing.assert_frame_equal(ours[name], ref[name], obj=name)


def test_outer_search_first_refits_fold_zeros_choice(kfold, tmp_path):
    proc = _run(tmp_path, "evaluation.outer_search=first")
    assert proc.returncode == 0, proc.stderr[-3000:]
    d = _record(tmp_path)
    outer = json.loads((d / "record.json").read_text())["outer_folds"]
    assert outer["search"] == "first"
    params = [f["best_params"] for f in outer["folds"]]
    assert params[1] == params[2] == params[0]
    trials = pd.read_csv(d / "trials.csv")
    assert set(trials["fold"]) == {0}                 # only fold 0 searched
    # fold 0 is the same computation as with outer_search=each (shared stages)
    a, b = (pd.read_csv(x / "fold_metrics.csv", dtype={"table": str}) for x in (d, kfold))
    a, b = (f[(f.fold == 0) & ~f.metric.isin(TIMING)].reset_index(drop=True) for f in (a, b))
    pd.testing.assert_frame_equal(a, b)


def test_regen_report_compare_prints_paired_differences(kfold, tmp_path, capsys):
    from regen_bench.reporting.cli import main as report_main

    other = tmp_path / "b" / kfold.name
    other.parent.mkdir()
    import shutil

    shutil.copytree(kfold, other)
    per = pd.read_csv(other / "per_recording.csv")
    per.loc[(per.classification == "nn") & (per.metric == "accuracy"), "value"] -= 0.25
    per.to_csv(other / "per_recording.csv", index=False)
    assert report_main(["--compare", str(kfold.parent), str(other.parent)]) == 0
    out = capsys.readouterr().out
    flat = " ".join(out.split())  # the header wraps with the length of the temporary paths
    n_rows = sum(1 for x in out.splitlines() if x.startswith(kfold.name + " "))  # one per shared metric
    assert n_rows >= 6 and "paired by test recording" in flat and f"Holm over the {n_rows} rows" in flat
    line = next(x for x in out.splitlines() if " nn " in x and "accuracy" in x)
    assert "0.25" in line and line.split()[3] == "24"            # 24 test recordings, A - B = 0.25
    same = next(x for x in out.splitlines() if " linear " in x and "cel" in x)
    assert same.split()[6] == "0" and same.split()[-2] == "1"    # identical: d = 0, p = 1
    assert report_main(["--compare", str(kfold.parent), str(tmp_path / "missing")]) == 2


def test_records_learning_curves_is_validated():
    problems = [p for p in config_problems({"records": {"learning_curves": "search"}}) if p.startswith("records.")]
    assert len(problems) == 1 and "records.learning_curves: expected one of" in problems[0], problems
    assert not [p for p in config_problems({"records": {"learning_curves": "refit"}}) if p.startswith("records.")]
