"""regen-report's error messages: one line on stderr naming the problem and the file, exit 2."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from regen_bench.reporting.cli import main
from regen_bench.reporting.collect import ReportError, load_results

from _report_fixtures import write_fake_sweep


def _run(capsys, *args) -> str:
    assert main([*map(str, args), "--tables-only"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("regen-report: error: ")
    return err


@pytest.fixture
def sweep(tmp_path):
    write_fake_sweep(tmp_path / "results", models=("mtl_rwae", "cl"), segmentations=("seg",),
                     failed=False, bench=False)
    return tmp_path / "results"


def test_missing_folder(tmp_path, capsys):
    err = _run(capsys, tmp_path / "nope", "--out", tmp_path / "out")
    assert "nope" in err and "does not exist" in err


def test_empty_folder(tmp_path, capsys):
    (tmp_path / "results" / "sweep" / "cell").mkdir(parents=True)
    err = _run(capsys, tmp_path / "results", "--out", tmp_path / "out")
    assert "results" in err and "no cell records" in err and "status.json" in err


def test_older_record_format(sweep, tmp_path, capsys):
    status = sweep / "ablation" / "model=cl,segmentation=seg" / "status.json"
    data = json.loads(status.read_text())
    data["format_version"] = 0
    status.write_text(json.dumps(data))
    err = _run(capsys, sweep, "--out", tmp_path / "out")
    assert str(status) in err and "format version 0" in err


def test_malformed_status(sweep, tmp_path, capsys):
    status = sweep / "ablation" / "model=cl,segmentation=seg" / "status.json"
    status.write_text("{not json")
    err = _run(capsys, sweep, "--out", tmp_path / "out")
    assert str(status) in err and "not valid JSON" in err


def test_cell_missing_a_metric(sweep, tmp_path, capsys):
    path = sweep / "ablation" / "model=mtl_rwae,segmentation=seg" / "metrics.csv"
    frame = pd.read_csv(path)
    frame[frame["metric"] != "f1_macro"].to_csv(path, index=False)
    err = _run(capsys, sweep, "--out", tmp_path / "out")
    assert str(path) in err and "f1_macro" in err and "table 4.3" in err


def test_done_cell_without_metrics_file(sweep, tmp_path, capsys):
    path = sweep / "ablation" / "model=cl,segmentation=seg" / "metrics.csv"
    path.unlink()
    err = _run(capsys, sweep, "--out", tmp_path / "out")
    assert str(path) in err and "missing" in err


def test_metrics_file_missing_a_column(sweep, tmp_path):
    path = sweep / "ablation" / "model=cl,segmentation=seg" / "metrics.csv"
    pd.read_csv(path).drop(columns=["value"]).to_csv(path, index=False)
    with pytest.raises(ReportError, match=r"metrics\.csv: missing column\(s\) \['value'\]"):
        load_results(sweep)


def test_no_results_folder_given():
    with pytest.raises(ReportError, match="no results folder"):
        load_results([])
