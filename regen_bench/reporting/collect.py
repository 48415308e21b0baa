"""Read the tidy per-cell records under one or several results folders.

A cell directory is any folder holding ``status.json`` (found recursively);
its other files follow :mod:`regen_bench.tracking.records`. Everything is
returned as plain DataFrames in one :class:`Results`, each row tagged with
the cell it came from (``cell_id``: the cell folder relative to its results
folder, prefixed by that folder's name when several are read) and the
configuration it belongs to (``data``, ``variant``, ``model``,
``segmentation``).

``variant`` names a non-thesis setting (``bip=anchored``, ``filter=enkf``,
``library=single``, ``bip=tuned``, ``input=displacement``:
:func:`~regen_bench.reporting.runs.variant_label`) and is otherwise empty, unless two cells of
the same (data, variant, model, segmentation) report overlapping seeds (two sweeps of the same
grid); then the sweep name is added, so both stay visible. Cells of the same configuration
with disjoint seeds are pooled, so several one-seed sweeps give mean +- std.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from regen_bench.reporting.files import ReportError
from regen_bench.reporting.files import read_bench as _read_bench
from regen_bench.reporting.files import read_csv as _read_csv
from regen_bench.reporting.files import read_examples as _read_examples
from regen_bench.reporting.runs import variant_label
from regen_bench.tracking.records import METRIC_COLUMNS, RecordError, read_json, read_status

__all__ = ["ReportError", "Results", "load_results", "find_cell_dirs", "config_key_columns",
           "MODEL_ORDER", "SEGMENTATION_ORDER", "sort_configurations", "model_label",
           "segmentation_label", "config_label"]

log = logging.getLogger(__name__)


#: Thesis row order; other names follow alphabetically.
MODEL_ORDER = ("mtl_rwae", "rwae_cl", "cl")
SEGMENTATION_ORDER = ("seg", "segw", "noseg")
_MODEL_LABELS = {"mtl_rwae": "MTL RWAE", "rwae_cl": "RWAE + CL", "cl": "CL", "logreg": "Logistic regression",
                 "majority": "Majority (baseline)",
                 "linear": "Linear (baseline)", "hold": "Hold start pose (baseline)",
                 "class_mean": "Class mean, oracle timing (baseline)"}
#: metrics.csv rows of the baselines stage (evaluation/baselines.py)
BASELINE_CLASSIFICATIONS = ("majority", "linear")
BASELINE_METRICS = ("hold_mse", "hold_rmse_cm", "hold_rmse_deg", "mean_mse", "mean_rmse_cm", "mean_rmse_deg")
_SEGMENTATION_LABELS = {"seg": "Seg", "segw": "SegW", "noseg": "No Seg"}

#: Columns naming one configuration (one table row).
config_key_columns = ["data", "variant", "model", "segmentation"]


def model_label(name: str) -> str:
    """Thesis name of a model (``"mtl_rwae"`` -> ``"MTL RWAE"``); unknown names as they are."""
    return _MODEL_LABELS.get(str(name), str(name))


def segmentation_label(name: str) -> str:
    return _SEGMENTATION_LABELS.get(str(name), str(name))


def config_label(model: str, segmentation: str, variant: str = "") -> str:
    """``"MTL RWAE (Seg)"``, with ``" [variant]"`` when a variant is set."""
    label = f"{model_label(model)} ({segmentation_label(segmentation)})"
    return f"{label} [{variant}]" if variant else label


def _rank(value: str, order: tuple[str, ...]) -> tuple[int, str]:
    value = str(value)
    return (order.index(value), "") if value in order else (len(order), value)


def sort_configurations(frame: pd.DataFrame) -> pd.DataFrame:
    """Order rows like the thesis: data, variant, then model and segmentation order."""
    if frame.empty:
        return frame.reset_index(drop=True)
    keys = pd.DataFrame({
        "_d": frame["data"].astype(str) if "data" in frame else "",
        "_v": frame["variant"].astype(str) if "variant" in frame else "",
        "_m": [_rank(m, MODEL_ORDER) for m in frame["model"]],
        "_s": [_rank(s, SEGMENTATION_ORDER) for s in frame["segmentation"]],
    }, index=frame.index)
    order = sorted(frame.index, key=lambda i: (keys.at[i, "_d"], keys.at[i, "_v"],
                                               keys.at[i, "_m"], keys.at[i, "_s"]))
    return frame.loc[order].reset_index(drop=True)


@dataclass
class Results:
    """Everything a report needs, as DataFrames (one row per record line).

    ``records``: one row per cell: ``cell_id, cell_dir, sweep, cell, data,
    variant, model, segmentation, status, reason, seconds, target_fps,
    class_names, best_params, search_space, record`` (the last four are
    Python objects). ``status`` repeats ``records``' status columns for the
    cells as read from status.json. ``examples``: one row per example with
    array-valued columns ``observed, recorded, generated, labels`` and per-file
    ``fps, dof_names_observed, dof_names_controlled, skeleton_edges``.
    ``bench``: rows of every ``bench/bip*.csv`` found, with a ``source`` column.
    """

    metrics: pd.DataFrame
    status: pd.DataFrame
    records: pd.DataFrame
    trials: pd.DataFrame
    confusion: pd.DataFrame
    history: pd.DataFrame
    class_distribution: pd.DataFrame
    zcv: pd.DataFrame
    examples: pd.DataFrame
    per_class: pd.DataFrame = field(default_factory=pd.DataFrame)
    bench: pd.DataFrame = field(default_factory=pd.DataFrame)
    basis: pd.DataFrame = field(default_factory=pd.DataFrame)  # bip_basis.csv rows, if recorded
    per_recording: pd.DataFrame = field(default_factory=pd.DataFrame)  # per_recording.csv rows, if recorded
    phase_trace: pd.DataFrame = field(default_factory=pd.DataFrame)  # phase_trace.csv rows, if recorded

    @property
    def datasets(self) -> list[str]:
        return sorted(self.records["data"].astype(str).unique())

    def configurations(self, data: str | None = None) -> pd.DataFrame:
        """One row per configuration (``config_key_columns`` + status, reason, n_cells), thesis order."""
        rec = self.records if data is None else self.records[self.records["data"] == data]
        rows = []
        for key, group in rec.groupby(config_key_columns, sort=False):
            done = group[group["status"] == "done"]
            reasons = sorted(set(group.loc[group["status"] != "done", "reason"].astype(str)))
            rows.append(dict(zip(config_key_columns, key),
                             status="done" if len(done) else "failed",
                             reason="; ".join(r for r in reasons if r) if not len(done) else "",
                             n_cells=len(group), cell_ids=tuple(sorted(group["cell_id"]))))
        frame = pd.DataFrame(rows, columns=config_key_columns + ["status", "reason", "n_cells",
                                                                 "cell_ids"])
        return sort_configurations(frame)


def find_cell_dirs(root: str | Path) -> list[Path]:
    """Every folder under ``root`` (itself included) holding ``status.json``, sorted.

    Hidden folders (``.tmp-*`` of a cell still being written, ``.old-*``) are skipped.
    """
    root = Path(root)
    return sorted({p.parent for p in root.rglob("status.json")
                   if not any(part.startswith(".") for part in p.parent.relative_to(root).parts)})


def _parse_cell_name(name: str) -> dict[str, str]:
    """``"model=cl,segmentation=seg"`` (Hydra override_dirname) -> dict."""
    out = {}
    for part in name.split(","):
        if "=" in part:
            key, value = part.split("=", 1)
            out[key.strip().split(".")[-1].lstrip("+")] = value.strip()
    return out


def _axis(record: dict, name: str) -> Any:
    axes = record.get("axes") or {}
    if name in axes and axes[name] is not None:
        return axes[name]
    cfg = record.get("config") or {}
    value = cfg.get(name)
    if isinstance(value, dict):
        return value.get("name")
    return value


def _target_fps(record: dict) -> float:
    cfg = record.get("config") or {}
    data = cfg.get("data") if isinstance(cfg.get("data"), dict) else {}
    fps = data.get("target_fps")
    try:
        return float(fps) if fps is not None else 5.0
    except (TypeError, ValueError):
        return 5.0


def _class_names(record: dict) -> list[str] | None:
    for key in ("class_names", "classes"):
        names = record.get(key)
        if isinstance(names, dict):  # e.g. {"interaction": [...], "segment": [...]}
            names = names.get("target") or names.get("classes")
        if isinstance(names, (list, tuple)) and names:
            return [str(n) for n in names]
    return None


def _tag(frame: pd.DataFrame, info: dict) -> pd.DataFrame:
    frame = frame.copy()
    for key in ("cell_id", "sweep"):
        frame[key] = info[key]
    for key in ("data", "model", "segmentation"):
        if key not in frame.columns:
            frame[key] = info[key]
        else:
            frame[key] = frame[key].astype(object).where(frame[key].notna(), info[key]).astype(str)
    frame["variant"] = ""
    return frame


def _concat(frames: list[pd.DataFrame], columns: list[str]) -> pd.DataFrame:
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame(columns=columns)
    return pd.concat(frames, ignore_index=True, sort=False)


def _cell_dirs(dirs: list[Path]) -> list[tuple[Path, Path]]:
    """``(results root, cell folder)`` of every cell under ``dirs``; ReportError for a missing/empty root."""
    if not dirs:
        raise ReportError("no results folder given")
    cells: list[tuple[Path, Path]] = []
    for root in dirs:
        if not root.exists():
            raise ReportError(f"{root}: results folder does not exist")
        if not root.is_dir():
            raise ReportError(f"{root}: not a folder")
        found = find_cell_dirs(root)
        if not found:
            raise ReportError(f"{root}: no cell records (no status.json below it); "
                              "run a sweep first or point regen-report at its results folder")
        cells.extend((root, c) for c in found)
    return cells


def _cell_info(root: Path, cell_dir: Path, multi_root: bool) -> dict:
    """One row of ``Results.records`` from a cell's status.json and record.json."""
    try:
        status = read_status(cell_dir)
    except RecordError as exc:
        raise ReportError(str(exc)) from None
    rel = cell_dir.relative_to(root).as_posix()
    cell_id = f"{root.name}/{rel}" if multi_root else rel
    if cell_id == ".":
        cell_id = cell_dir.name
    record_path = cell_dir / "record.json"
    record = read_json(record_path) if record_path.exists() else {}
    if not isinstance(record, dict):
        raise ReportError(f"{record_path}: expected a JSON object")
    parsed = _parse_cell_name(str(status.get("cell") or cell_dir.name))
    sweep = str(status.get("sweep") or (cell_dir.parent.name if cell_dir != root else root.name))
    return {
        "cell_id": cell_id, "cell_dir": str(cell_dir), "sweep": sweep,
        "cell": str(status.get("cell") or cell_dir.name),
        "data": str(_axis(record, "data") or parsed.get("data") or "unknown"),
        "model": str(_axis(record, "model") or parsed.get("model") or status.get("cell")),
        "segmentation": str(_axis(record, "segmentation") or parsed.get("segmentation") or "-"),
        "status": str(status["status"]), "reason": str(status.get("reason") or ""),
        "seconds": float(status.get("seconds") or 0.0),
        "target_fps": _target_fps(record), "class_names": _class_names(record),
        "best_params": record.get("best_params"), "search_space": record.get("search_space"),
        "record": record, "bip_variant": variant_label(record),
    }


#: per-cell CSV files read into Results (file, Results field, required columns)
_CELL_FILES = (("trials.csv", "trials", ["role", "trial", "value"]),
               ("confusion.csv", "confusion", ["true", "pred", "value"]),
               ("history.csv", "history", ["role", "epoch", "split", "loss"]),
               ("class_distribution.csv", "class_distribution", ["level", "class", "timesteps"]),
               ("zcv_example.csv", "zcv", ["t", "position", "velocity", "threshold"]),
               ("per_class.csv", "per_class", None),
               ("bip_basis.csv", "basis", ["seed", "class", "basis"]),
               ("per_recording.csv", "per_recording", ["seed", "classification", "recording", "metric", "value"]),
               ("phase_trace.csv", "phase_trace", ["seed", "classification", "recording", "t", "phase", "truth"]))


def _read_cell_files(cell_dir: Path, info: dict, buckets: dict) -> None:
    """Append a done cell's metrics, tidy CSVs and examples to ``buckets`` (tagged with ``info``)."""
    path = cell_dir / "metrics.csv"
    if not path.exists():
        raise ReportError(f"{path}: file is missing for a cell marked done")
    frame = _read_csv(path, ["seed", "table", "classification", "metric", "value"])
    frame["table"] = frame["table"].astype(str)
    frame["value"] = pd.to_numeric(frame["value"], errors="coerce")
    buckets["metrics"].append(_tag(frame, info).assign(source=str(path)))
    # data/model/segmentation of the metrics rows win over the folder name
    if "data" in frame.columns and frame["data"].notna().any() and info["data"] == "unknown":
        info["data"] = str(frame["data"].dropna().iloc[0])
    for name, bucket, required in _CELL_FILES:
        path = cell_dir / name
        if path.exists():
            frame = _read_csv(path, required)
            if "seed" not in frame.columns and name in ("confusion.csv", "history.csv"):
                frame["seed"] = 0
            buckets[bucket].append(_tag(frame, info))
    path = cell_dir / "examples.npz"
    if path.exists():
        for row in _read_examples(path, info["cell_id"]):
            row.update({k: info[k] for k in ("sweep", "data", "model", "segmentation")})
            row["variant"] = ""
            buckets["examples"].append(row)


def load_results(dirs: list[str | Path] | str | Path) -> Results:
    """Read every cell under ``dirs`` (results folders, one or several sweeps).

    Raises :class:`ReportError` (a ``ValueError``) naming the folder or file
    when a folder is missing or empty, a record is of another format version,
    or a file is malformed.
    """
    if isinstance(dirs, (str, Path)):
        dirs = [dirs]
    dirs = [Path(d) for d in dirs]
    cells = _cell_dirs(dirs)
    multi_root = len({r.resolve() for r in dirs}) > 1
    infos = []
    buckets: dict[str, list] = {name: [] for name in ("metrics", "examples", *(f for _, f, _ in _CELL_FILES))}
    for root, cell_dir in cells:
        info = _cell_info(root, cell_dir, multi_root)
        if info["status"] == "done":
            _read_cell_files(cell_dir, info, buckets)
        infos.append(info)

    records = pd.DataFrame(infos)
    records["variant"] = ""
    known = sorted(set(records["data"]) - {"unknown"})
    if len(known) == 1:  # a failed cell without record.json belongs to the only data set
        records.loc[records["data"] == "unknown", "data"] = known[0]
    metrics_frame = _concat(buckets["metrics"], METRIC_COLUMNS + ["cell_id", "sweep", "variant", "source"])
    records = _assign_variants(records, metrics_frame)
    variants = dict(zip(records["cell_id"], records["variant"]))
    # the axes of a cell come from its record; make every frame agree with it
    axes = records.set_index("cell_id")[["data", "model", "segmentation"]]

    def finish(frame: pd.DataFrame) -> pd.DataFrame:
        if frame.empty:
            return frame
        frame = frame.copy()
        frame["variant"] = frame["cell_id"].map(variants).fillna("")
        for col in ("data", "model", "segmentation"):
            frame[col] = frame["cell_id"].map(axes[col])
        return frame

    def tidy(name: str, columns: list[str]) -> pd.DataFrame:
        return finish(_concat(buckets[name], columns))

    examples = buckets["examples"]
    return Results(
        metrics=finish(metrics_frame),
        status=records[["cell_id", "sweep", "cell", "status", "reason", "seconds"]].copy(),
        records=records,
        trials=tidy("trials", ["cell_id", "role", "trial", "value"]),
        confusion=tidy("confusion", ["cell_id", "seed", "true", "pred", "value"]),
        history=tidy("history", ["cell_id", "seed", "role", "epoch", "split", "loss"]),
        class_distribution=tidy("class_distribution", ["cell_id", "level", "class", "timesteps"]),
        zcv=tidy("zcv", ["cell_id", "t", "position", "velocity", "threshold", "event"]),
        examples=finish(pd.DataFrame(examples)) if examples else pd.DataFrame(
            columns=["cell_id", "index", "name", "class", "observed", "recorded", "generated"]),
        per_class=tidy("per_class", ["cell_id"]),
        basis=tidy("basis", ["cell_id", "seed", "class", "basis"]),
        per_recording=tidy("per_recording", ["cell_id", "seed", "fold", "classification", "recording", "metric",
                                             "value"]),
        phase_trace=tidy("phase_trace", ["cell_id", "seed", "classification", "recording", "t", "phase", "truth"]),
        bench=_read_bench(dirs),
    )


def _assign_variants(records: pd.DataFrame, metrics: pd.DataFrame) -> pd.DataFrame:
    """Tell apart cells of one configuration whose seeds overlap (see module doc); a cell with a
    non-thesis BIP filter or library is a variant of its own, labelled by it."""
    records = records.copy()
    if "bip_variant" not in records:
        records["bip_variant"] = ""
    records["variant"] = records["bip_variant"].fillna("").astype(str)
    if not metrics.empty:  # baselines carry seed 0 whatever the run: they do not tell runs apart
        metrics = metrics[~metrics["classification"].isin(BASELINE_CLASSIFICATIONS)
                          & ~metrics["metric"].isin(BASELINE_METRICS)]
    seeds = {cid: set(g["seed"].tolist()) for cid, g in metrics.groupby("cell_id")} \
        if not metrics.empty else {}
    for _, group in records.groupby(["data", "model", "segmentation", "variant"], sort=False):
        if len(group) < 2:
            continue
        sets = [seeds.get(cid, set()) for cid in group["cell_id"]]
        overlap = any(sets[i] & sets[j] for i in range(len(sets)) for j in range(i + 1, len(sets)))
        if overlap:
            sweeps = group["sweep"]
            labels = (sweeps if sweeps.nunique() == len(group) else group["cell_id"]).astype(str)
            records.loc[group.index, "variant"] = [" ".join(p for p in (v, lab) if p)
                                                   for v, lab in zip(group["variant"], labels)]
    return records


