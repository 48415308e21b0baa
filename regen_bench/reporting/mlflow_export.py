"""Export the tidy cell records to an MLflow tracking store (``regen-report ... --mlflow [URI]``).

One MLflow experiment per sweep, one run per cell (run name = cell name). The committed
reference records (``results/reference/<sweep>/``) go to experiment ``reference/<sweep>``, so a
user's rerun of the same sweep (``results/<sweep>/``) stays apart:

- params: the resolved config flattened (``bip.mode``, ``profile.epochs``, ...), the best
  hyper-parameters per network (``best.rwae.lr``, ...) and the refit seeds;
- metrics: every ``metrics.csv`` row under ``<table>/<classification>/<metric>``
  (e.g. ``4.4/optimal/bip_mse``): the mean over refit seeds, plus ``<key>_std`` (sample std)
  when there are several; rows that are NaN for every seed (not applicable) are left out;
- tags: ``regen.status``, ``regen.reason``, ``regen.profile``, ``regen.dataset_fingerprint``,
  ``regen.git_revision`` (also ``mlflow.source.git.commit``), ``regen.version.<package>``,
  ``regen.optuna_study.<role>`` (the Optuna study name of each network search) and
  ``regen.record_hash``;
- artifacts: the cell's record files (``records/``) and, when a report folder is given, the
  cell's configuration figures and animation (``figures/``).

Idempotent: runs are keyed by experiment (sweep) + ``regen.cell`` and carry a hash of the
cell's files; exporting unchanged records touches nothing, a changed record replaces its run
(the old one is deleted), so each cell has exactly one active run. Failed cells become
FAILED runs whose note is the reason. Every record is read and checked, and the store is
opened, before anything is written; a bad input raises :class:`MlflowExportError` (one line).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence

import pandas as pd

from regen_bench.reporting.collect import ReportError, find_cell_dirs
from regen_bench.tracking.records import FORMAT_VERSION, RecordError, read_json, read_status

__all__ = ["DEFAULT_TRACKING_URI", "MlflowExportError", "CellExport", "ExportSummary",
           "collect_exports", "flatten_params", "summarise_metrics", "open_tracking_store",
           "export_records"]

log = logging.getLogger(__name__)

#: Local store used when ``--mlflow`` is given without a URI (MLflow's file store is legacy).
DEFAULT_TRACKING_URI = "sqlite:///sweeps/mlflow.db"

#: Bumped when the mapping records -> MLflow changes, so an export re-creates the runs.
EXPORT_VERSION = 1

#: Record files logged as artifacts under ``records/`` (those present).
RECORD_ARTIFACTS = ("status.json", "record.json", "metrics.csv", "per_class.csv",
                    "confusion.csv", "trials.csv")

_SEARCH_STAGES = ("mtl", "rwae", "classifier")
_REFERENCE_FOLDER = "reference"  # results/reference/<sweep>/: the committed reference runs
_MAX_PARAM_CHARS = 6000  # MLflow's limit on a parameter value


class MlflowExportError(ReportError):
    """The records cannot be exported; the message names the folder, file or URI."""


@dataclass
class CellExport:
    """Everything one MLflow run gets, read from one cell folder (nothing of MLflow here)."""

    experiment: str
    sweep: str
    cell: str
    cell_dir: Path
    status: str
    reason: str
    start_ms: int | None
    end_ms: int | None
    params: dict[str, str]
    metrics: dict[str, float]
    tags: dict[str, str]
    artifacts: list[tuple[Path, str]] = field(default_factory=list)  # (file, artifact folder)


@dataclass
class ExportSummary:
    """What an export did: the store, experiment ids by name and the cells per outcome."""

    uri: str
    experiments: dict[str, str] = field(default_factory=dict)
    created: list[str] = field(default_factory=list)
    updated: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)


def flatten_params(obj: Any, prefix: str = "") -> dict[str, str]:
    """Nested dicts -> ``{"a.b.c": "value"}``; lists become JSON text, None becomes ``"null"``."""
    if isinstance(obj, dict):
        out: dict[str, str] = {}
        for key in sorted(obj, key=str):
            out.update(flatten_params(obj[key], f"{prefix}.{key}" if prefix else str(key)))
        return out
    if isinstance(obj, str):
        text = obj
    elif isinstance(obj, (bool, int, float)) or obj is None:
        text = json.dumps(obj)
    else:
        text = json.dumps(obj, sort_keys=True, default=str)
    return {prefix or "value": text[:_MAX_PARAM_CHARS]}


def summarise_metrics(frame: pd.DataFrame) -> dict[str, float]:
    """``metrics.csv`` rows (one per seed) -> ``{"4.4/optimal/bip_mse": mean, ..._std: std}``."""
    out: dict[str, float] = {}
    values = pd.to_numeric(frame["value"], errors="coerce")
    for (table, mode, metric), group in values.groupby(
            [frame["table"].astype(str), frame["classification"].astype(str),
             frame["metric"].astype(str)], sort=True):
        finite = [float(v) for v in group if math.isfinite(float(v))]
        if not finite:
            continue
        key = f"{table}/{mode}/{metric}"
        out[key] = float(pd.Series(finite).mean())
        if len(finite) > 1:
            out[f"{key}_std"] = float(pd.Series(finite).std(ddof=1))
    return out


def _hash_files(paths: Sequence[Path]) -> str:
    digest = hashlib.sha256(f"regen-mlflow-export-{EXPORT_VERSION}".encode())
    for path in paths:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in str(text)).strip("-") or "x"


def _report_figures(report: Path | None, axes: dict[str, str], sweep: str) -> list[Path]:
    """The report's per-configuration example figure (png, pdf) and animation (gif) of a cell."""
    if report is None or not report.is_dir():
        return []
    stem = "_".join(_slug(axes.get(k, "")) for k in ("model", "segmentation"))
    stems = [stem] + [f"{stem}_{_slug(s)}" for s in (axes.get("data", ""), sweep) if s]
    found = [report / "figures" / f"examples_{s}{ext}" for s in stems for ext in (".png", ".pdf")]
    found += [report / "animations" / f"{s}.gif" for s in stems]
    return [p for p in found if p.is_file()]


def _ms(seconds: Any) -> int | None:
    try:
        return int(float(seconds) * 1000) if seconds is not None else None
    except (TypeError, ValueError):
        return None


def _tags(status: dict, record: dict, record_hash: str) -> dict[str, str]:
    cfg = record.get("config") if isinstance(record.get("config"), dict) else {}
    env = record.get("environment") if isinstance(record.get("environment"), dict) else {}
    dataset = record.get("dataset") if isinstance(record.get("dataset"), dict) else {}
    profile = cfg.get("profile")
    tags = {"regen.sweep": str(status.get("sweep") or ""), "regen.cell": str(status["cell"]),
            "regen.status": str(status["status"]), "regen.reason": str(status.get("reason") or ""),
            "regen.record_hash": record_hash, "regen.format_version": str(FORMAT_VERSION),
            "regen.profile": str(profile.get("name", "")) if isinstance(profile, dict)
            else str(profile or ""),
            "regen.dataset_fingerprint": str(dataset.get("fingerprint") or ""),
            "regen.git_revision": str(env.get("git_revision") or "")}
    for axis, value in (status.get("axes") or record.get("axes") or {}).items():
        tags[f"regen.{axis}"] = str(value)
    if tags["regen.git_revision"]:
        tags["mlflow.source.git.commit"] = tags["regen.git_revision"]
    for name, version in sorted((env.get("versions") or {}).items()):
        tags[f"regen.version.{name}"] = str(version)
    if env.get("python"):
        tags["regen.version.python"] = str(env["python"])
    for stage in record.get("stages") or []:
        if isinstance(stage, dict) and stage.get("stage") in _SEARCH_STAGES and stage.get("key"):
            tags[f"regen.optuna_study.{stage['stage']}"] = str(stage["key"])
    if tags["regen.status"] != "done":
        tags["mlflow.note.content"] = f"Failed: {tags['regen.reason'] or 'no reason recorded'}"
    return tags


def _read_cell(root: Path, cell_dir: Path, report: Path | None) -> CellExport:
    try:
        status = read_status(cell_dir)
        record_path = cell_dir / "record.json"
        record = read_json(record_path) if record_path.exists() else {}
    except RecordError as exc:
        raise MlflowExportError(str(exc)) from None
    if not isinstance(record, dict):
        raise MlflowExportError(f"{cell_dir / 'record.json'}: expected a JSON object, found "
                                f"{type(record).__name__}")
    if record.get("format_version", FORMAT_VERSION) != FORMAT_VERSION:
        raise MlflowExportError(f"{cell_dir / 'record.json'}: record format version "
                                f"{record.get('format_version')!r}, this regen_bench exports version "
                                f"{FORMAT_VERSION}; rerun the sweep or use a matching version")
    sweep = str(status.get("sweep") or (cell_dir.parent.name if cell_dir != root else root.name))
    status = {**status, "sweep": sweep}
    metrics: dict[str, float] = {}
    if status["status"] == "done":
        path = cell_dir / "metrics.csv"
        if not path.exists():
            raise MlflowExportError(f"{path}: file is missing for a cell marked done")
        try:
            frame = pd.read_csv(path, dtype={"table": str})
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise MlflowExportError(f"{path}: not a readable CSV ({exc})") from None
        missing = [c for c in ("table", "classification", "metric", "value") if c not in frame]
        if missing:
            raise MlflowExportError(f"{path}: missing column(s) {missing}; found {list(frame.columns)}")
        metrics = summarise_metrics(frame)
    axes = {k: str(v) for k, v in (status.get("axes") or record.get("axes") or {}).items()}
    figures = _report_figures(report, axes, sweep) if status["status"] == "done" else []
    files = [cell_dir / n for n in RECORD_ARTIFACTS if (cell_dir / n).is_file()]
    hashed = sorted(p for p in cell_dir.iterdir() if p.is_file() and not p.name.startswith("."))
    params = flatten_params(record.get("config") or {})
    best = record.get("best_params")  # {role: {param: value}}, or one network's {param: value}
    if isinstance(best, dict) and best:
        params.update(flatten_params(best, "best"))
    for key in ("seeds", "refit_seeds"):
        if record.get(key) is not None:
            params.update(flatten_params(record[key], key))
    sweep_dir = cell_dir.parent
    reference = sweep_dir.name == sweep and sweep_dir.parent.name == _REFERENCE_FOLDER
    return CellExport(
        experiment=f"{_REFERENCE_FOLDER}/{sweep}" if reference else sweep, sweep=sweep, cell=str(status["cell"]), cell_dir=cell_dir, status=str(status["status"]),
        reason=str(status.get("reason") or ""), start_ms=_ms(status.get("started")),
        end_ms=_ms(status.get("finished")), params=params, metrics=metrics,
        tags=_tags(status, record, _hash_files(hashed + figures)),
        artifacts=[(p, "records") for p in files] + [(p, "figures") for p in figures])


def collect_exports(dirs: Sequence[str | os.PathLike], report: str | os.PathLike | None = None
                    ) -> list[CellExport]:
    """Read and check every cell under ``dirs`` (no MLflow involved); sorted by sweep and cell.

    Raises :class:`MlflowExportError` for a missing folder, a folder without records, a record
    of another format version, a malformed file, or two records of the same sweep and cell.
    """
    roots = [Path(d) for d in dirs]
    if not roots:
        raise MlflowExportError("no results folder given")
    report_dir = Path(report) if report is not None else None
    cells: list[CellExport] = []
    for root in roots:
        if not root.is_dir():
            raise MlflowExportError(f"{root}: results folder does not exist or is not a folder")
        found = find_cell_dirs(root)
        if not found:
            raise MlflowExportError(f"{root}: no cell records (no status.json below it); run a sweep "
                                    "first or name its results folder")
        cells.extend(_read_cell(root, d, report_dir) for d in found)
    seen: dict[tuple[str, str], Path] = {}
    for c in cells:
        other = seen.setdefault((c.experiment, c.cell), c.cell_dir)
        if other != c.cell_dir:
            raise MlflowExportError(f"{c.cell_dir}: sweep {c.sweep!r} cell {c.cell!r} is also in "
                                    f"{other}; export these results folders to separate stores")
    return sorted(cells, key=lambda c: (c.experiment, c.cell))


@contextmanager
def _quick_http_failure() -> Iterator[None]:
    """An unreachable server fails in seconds, not after MLflow's minutes of retries."""
    defaults = {"MLFLOW_HTTP_REQUEST_MAX_RETRIES": "0", "MLFLOW_HTTP_REQUEST_TIMEOUT": "15"}
    added = [k for k in defaults if k not in os.environ]
    os.environ.update({k: defaults[k] for k in added})
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"[:400]


def open_tracking_store(uri: str):
    """An ``MlflowClient`` on ``uri`` after one read that proves the store answers.

    A ``sqlite:///`` file's folder is created. Raises :class:`MlflowExportError` when
    mlflow is not installed or the store is invalid or unreachable.
    """
    try:
        from mlflow import MlflowClient
    except ImportError:
        raise MlflowExportError("--mlflow needs the mlflow package: pip install -e '.[mlflow]'") from None
    uri = str(uri)
    if "://" not in uri and Path(uri).is_dir() and find_cell_dirs(uri):
        raise MlflowExportError(f"{uri}: a results folder, not a tracking URI; name the results "
                                "folders before --mlflow, or write --mlflow=URI")
    if uri.startswith("sqlite:///") and not uri.endswith(":memory:"):
        Path(uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    try:
        with _quick_http_failure():
            client = MlflowClient(tracking_uri=uri)
            client.search_experiments(max_results=1)
    except Exception as exc:  # any failure to open the store is one error line for the user
        raise MlflowExportError(f"{uri}: cannot use this MLflow tracking URI ({_first_line(exc)})") from None
    return client


def _artifact_location(uri: str, name: str) -> str | None:
    """Artifacts next to a local SQLite store (MLflow's client default is ./mlruns of the cwd)."""
    if not uri.startswith("sqlite:///") or uri.endswith(":memory:"):
        return None
    return (Path(uri[len("sqlite:///"):]).resolve().parent / "mlflow-artifacts" / _slug(name)).as_uri()


def _experiment_id(client, uri: str, name: str) -> str:
    exp = client.get_experiment_by_name(name)
    if exp is None:
        return client.create_experiment(name, artifact_location=_artifact_location(uri, name),
                                        tags={"mlflow.note.content": f"regen_bench sweep {name}"})
    if exp.lifecycle_stage == "deleted":
        client.restore_experiment(exp.experiment_id)
    return exp.experiment_id


def _active_runs(client, experiment_id: str) -> dict[str, list]:
    """Active runs of an experiment by their ``regen.cell`` tag."""
    from mlflow.entities import ViewType

    runs: dict[str, list] = {}
    token = None
    while True:
        page = client.search_runs([experiment_id], run_view_type=ViewType.ACTIVE_ONLY,
                                  max_results=500, page_token=token)
        for run in page:
            cell = run.data.tags.get("regen.cell")
            if cell is not None:
                runs.setdefault(cell, []).append(run)
        token = page.token
        if not token:
            return runs


def _log_run(client, experiment_id: str, cell: CellExport) -> str:
    """Create one complete run; a run that fails half-way is deleted again."""
    from mlflow.entities import Metric, Param, RunTag

    run = client.create_run(experiment_id, start_time=cell.start_ms, run_name=cell.cell,
                            tags={"regen.cell": cell.cell})
    run_id = run.info.run_id
    try:
        stamp = cell.end_ms or run.info.start_time
        client.log_batch(run_id,
                         metrics=[Metric(k, v, stamp, 0) for k, v in sorted(cell.metrics.items())],
                         params=[Param(k, v) for k, v in sorted(cell.params.items())],
                         tags=[RunTag(k, v) for k, v in sorted(cell.tags.items())])
        for path, folder in cell.artifacts:
            client.log_artifact(run_id, str(path), artifact_path=folder)
        client.set_terminated(run_id, status="FINISHED" if cell.status == "done" else "FAILED",
                              end_time=cell.end_ms)
    except BaseException:
        client.delete_run(run_id)
        raise
    return run_id


def export_records(dirs: Sequence[str | os.PathLike], uri: str | None = DEFAULT_TRACKING_URI, *,
                   report: str | os.PathLike | None = None) -> ExportSummary:
    """Export every cell under ``dirs`` to the MLflow store at ``uri``; see the module docstring.

    ``report``: a report folder whose per-configuration figures are attached (when present).
    Raises :class:`MlflowExportError` (before writing anything) for bad records or a bad URI.
    """
    uri = str(uri or DEFAULT_TRACKING_URI)
    cells = collect_exports(dirs, report)
    client = open_tracking_store(uri)
    summary = ExportSummary(uri=uri)
    for name in sorted({c.experiment for c in cells}):
        summary.experiments[name] = _experiment_id(client, uri, name)
    existing = {name: _active_runs(client, exp) for name, exp in summary.experiments.items()}
    for cell in cells:
        old = existing[cell.experiment].get(cell.cell, [])
        label = f"{cell.experiment}/{cell.cell}"
        if len(old) == 1 and old[0].data.tags.get("regen.record_hash") == cell.tags["regen.record_hash"]:
            summary.unchanged.append(label)
            continue
        run_id = _log_run(client, summary.experiments[cell.experiment], cell)
        for run in old:
            client.delete_run(run.info.run_id)
        (summary.updated if old else summary.created).append(label)
        log.info("mlflow: %s -> run %s (%s)", label, run_id, cell.status)
    log.info("mlflow: %d created, %d updated, %d unchanged in %s", len(summary.created),
             len(summary.updated), len(summary.unchanged), uri)
    return summary
