"""MLflow export round trip against a real local SQLite store, read back with MlflowClient."""

import json
import shutil
import socket
from pathlib import Path

import pandas as pd
import pytest

from _report_fixtures import write_fake_sweep
from _shared import in_ci
from regen_bench.reporting.cli import main as report_main
from regen_bench.reporting.mlflow_export import MlflowExportError, export_records

if in_ci():  # in [test]: CI must cover it
    import mlflow  # noqa: F401
else:
    pytest.importorskip("mlflow", reason="pip install -e '.[test]' (or '.[mlflow]')")

from mlflow import MlflowClient  # noqa: E402
from mlflow.entities import ViewType  # noqa: E402

CELLS = {f"{m}-{s}" for m in ("mtl_rwae", "rwae_cl", "cl") for s in ("seg", "segw", "noseg")}


def _uri(path: Path) -> str:
    return f"sqlite:///{path}"


@pytest.fixture(scope="module")
def empty_store(tmp_path_factory):
    """An empty, migrated SQLite store; tests copy it (the schema migration takes seconds)."""
    path = tmp_path_factory.mktemp("mlflow_template") / "mlflow.db"
    MlflowClient(_uri(path)).search_experiments(max_results=1)
    return path


@pytest.fixture
def store(empty_store, tmp_path):
    """``sqlite:///`` URI of a fresh store of this test."""
    path = tmp_path / "store" / "mlflow.db"
    path.parent.mkdir()
    shutil.copy(empty_store, path)
    return _uri(path)


def _runs(client, sweep, view=ViewType.ACTIVE_ONLY):
    exp = client.get_experiment_by_name(sweep)
    assert exp is not None, f"no experiment {sweep!r}"
    return {r.info.run_name: r for r in client.search_runs([exp.experiment_id], run_view_type=view)}


def _expected_metrics(cell_dir: Path) -> dict[str, float]:
    """Mean (and sample std with several seeds) per table/classification/metric, NaN rows left out."""
    m = pd.read_csv(cell_dir / "metrics.csv", dtype={"table": str}).dropna(subset=["value"])
    out = {}
    for (table, mode, metric), g in m.groupby(["table", "classification", "metric"]):
        out[f"{table}/{mode}/{metric}"] = g["value"].mean()
        if len(g) > 1:
            out[f"{table}/{mode}/{metric}_std"] = g["value"].std(ddof=1)
    return out


def test_smoke_sweep_round_trip(smoke_sweep, smoke_report, tmp_path, store):
    results = smoke_sweep[0] / "results"
    sweep = next(results.iterdir()).name
    uri = store
    # the CLI flag: tables only, so no figures yet
    assert report_main([str(results), "--out", str(tmp_path / "report"), "--tables-only",
                        "--mlflow", uri]) == 0
    client = MlflowClient(uri)
    runs = _runs(client, sweep)
    assert set(runs) == CELLS
    for name, run in runs.items():
        cell_dir = results / sweep / name
        record = json.loads((cell_dir / "record.json").read_text())
        model, segmentation = name.split("-")
        assert run.info.status == "FINISHED"
        params, tags, metrics = run.data.params, run.data.tags, run.data.metrics
        assert params["profile.name"] == "smoke" and params["model.name"] == model
        assert params["segmentation.name"] == segmentation
        for role, best in record["best_params"].items():
            for key, value in best.items():
                assert float(params[f"best.{role}.{key}"]) == pytest.approx(value), (name, role, key)
        expected = _expected_metrics(cell_dir)
        assert set(metrics) == set(expected), name
        for key, value in expected.items():
            assert metrics[key] == pytest.approx(value, rel=1e-12), (name, key)
        assert tags["regen.status"] == "done" and tags["regen.reason"] == ""
        assert tags["regen.profile"] == "smoke" and tags["regen.sweep"] == sweep
        assert tags["regen.dataset_fingerprint"] == record["dataset"]["fingerprint"]
        assert tags["mlflow.source.git.commit"] == record["environment"]["git_revision"]
        assert tags["regen.version.torch"] == record["environment"]["versions"]["torch"]
        studies = {s["stage"]: s["key"] for s in record["stages"] if s["stage"] in ("mtl", "rwae",
                                                                                    "classifier")}
        assert studies and all(tags[f"regen.optuna_study.{k}"] == v for k, v in studies.items())
        artifacts = {a.path for a in client.list_artifacts(run.info.run_id, "records")}
        assert {"records/confusion.csv", "records/per_class.csv", "records/trials.csv"} <= artifacts
        assert not client.list_artifacts(run.info.run_id, "figures")
    first_ids = {n: r.info.run_id for n, r in runs.items()}

    # the same records again: nothing changes
    summary = export_records([results], uri)
    assert summary.unchanged and not summary.created and not summary.updated
    assert {n: r.info.run_id for n, r in _runs(client, sweep).items()} == first_ids

    # now with a report: the runs gain the cell's figures and are replaced, still one per cell
    summary = export_records([results], uri, report=smoke_report)
    assert len(summary.updated) == 9 and not summary.created
    runs = _runs(client, sweep)
    assert set(runs) == CELLS and not set(first_ids.values()) & {r.info.run_id for r in runs.values()}
    for name, run in runs.items():
        figures = {a.path for a in client.list_artifacts(run.info.run_id, "figures")}
        stem = name.replace("-", "_")
        assert {f"figures/examples_{stem}.png", f"figures/{stem}.gif"} <= figures, (name, figures)
    assert len(client.search_runs([client.get_experiment_by_name(sweep).experiment_id],
                                  run_view_type=ViewType.DELETED_ONLY)) == 9


def test_a_changed_record_replaces_only_its_run(smoke_sweep, tmp_path, store):
    results = tmp_path / "results"
    shutil.copytree(smoke_sweep[0] / "results", results)
    sweep = next(results.iterdir()).name
    uri = store
    export_records([results], uri)
    client = MlflowClient(uri)
    before = {n: r.info.run_id for n, r in _runs(client, sweep).items()}

    path = results / sweep / "cl-seg" / "metrics.csv"
    m = pd.read_csv(path, dtype={"table": str})
    m.loc[m.metric == "accuracy", "value"] = 0.125
    m.to_csv(path, index=False)
    summary = export_records([results], uri)
    assert summary.updated == [f"{sweep}/cl-seg"] and len(summary.unchanged) == 8
    runs = _runs(client, sweep)
    assert set(runs) == CELLS
    assert runs["cl-seg"].data.metrics["4.3/nn/accuracy"] == 0.125
    assert runs["cl-seg"].info.run_id != before["cl-seg"]
    assert all(runs[n].info.run_id == before[n] for n in CELLS - {"cl-seg"})


def test_failed_cells_and_several_seeds(tmp_path, store):
    sweep_dir = write_fake_sweep(tmp_path / "results", seeds=(0, 1, 2), failed=True, bench=False)
    uri = store
    summary = export_records([tmp_path / "results"], uri)
    assert len(summary.created) == 10
    runs = _runs(MlflowClient(uri), sweep_dir.name)
    failed = runs.pop("model=transformer_cl,segmentation=seg")
    assert failed.info.status == "FAILED" and not failed.data.metrics
    assert failed.data.tags["regen.status"] == "failed"
    assert failed.data.tags["regen.reason"] == "RuntimeError: loss became NaN at epoch 12"
    assert "loss became NaN" in failed.data.tags["mlflow.note.content"]
    for name, run in runs.items():
        assert run.info.status == "FINISHED"
        expected = _expected_metrics(sweep_dir / name)
        assert any(k.endswith("_std") for k in expected)
        assert run.data.metrics == pytest.approx(expected, rel=1e-12)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("uri, expected", [
    ("nosuchscheme://somewhere", "nosuchscheme://somewhere: cannot use this MLflow tracking URI"),
    (None, "cannot use this MLflow tracking URI"),  # an HTTP server nobody listens on
])
def test_bad_tracking_uri_is_one_line(tmp_path, capsys, uri, expected):
    write_fake_sweep(tmp_path / "results", seeds=(0,), failed=False, bench=False)
    uri = uri or f"http://127.0.0.1:{_free_port()}"
    with pytest.raises(MlflowExportError, match="cannot use this MLflow tracking URI"):
        export_records([tmp_path / "results"], uri)
    code = report_main([str(tmp_path / "results"), "--out", str(tmp_path / "report"),
                        "--tables-only", f"--mlflow={uri}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and expected in err, err


def test_bad_records_export_nothing(tmp_path, empty_store):
    store = tmp_path / "store" / "mlflow.db"
    (tmp_path / "empty").mkdir()
    with pytest.raises(MlflowExportError, match="no cell records"):
        export_records([tmp_path / "empty"], _uri(store))
    sweep_dir = write_fake_sweep(tmp_path / "results", seeds=(0,), failed=False, bench=False)
    old = sweep_dir / "model=cl,segmentation=seg" / "status.json"
    status = json.loads(old.read_text())
    old.write_text(json.dumps({**status, "format_version": 0}))
    with pytest.raises(MlflowExportError, match="record format version 0"):
        export_records([tmp_path / "results"], _uri(store))
    assert not store.exists(), "the store was opened before the records were checked"

    # a store holding a good export keeps it, run for run, when a later export is refused
    store.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(empty_store, store)
    old.write_text(json.dumps(status))
    export_records([tmp_path / "results"], _uri(store))
    client = MlflowClient(_uri(store))
    before = {n: r.info.run_id for n, r in _runs(client, sweep_dir.name).items()}
    metrics = sweep_dir / "model=mtl_rwae,segmentation=seg" / "metrics.csv"
    metrics.write_text(metrics.read_text().replace("value", "score"))  # changed and malformed
    old.write_text(json.dumps({**status, "format_version": 2}))
    with pytest.raises(MlflowExportError):
        export_records([tmp_path / "results"], _uri(store))
    assert {n: r.info.run_id for n, r in _runs(client, sweep_dir.name).items()} == before


def test_reference_and_user_runs_of_one_sweep_stay_apart(tmp_path, store):
    results = tmp_path / "results"
    for root in (results / "reference", results):
        write_fake_sweep(root, sweep="synthetic-quick", data="synthetic", models=("cl",),
                         segmentations=("seg", "noseg"), failed=False, bench=False)
    summary = export_records([results], store)
    assert sorted(summary.experiments) == ["reference/synthetic-quick", "synthetic-quick"]
    client = MlflowClient(store)
    for name in summary.experiments:
        assert set(_runs(client, name)) == {"model=cl,segmentation=seg", "model=cl,segmentation=noseg"}
    # the reference alone, named directly, lands in the same experiment: nothing new
    again = export_records([results / "reference"], store)
    assert len(again.unchanged) == 2 and not again.created and not again.updated
