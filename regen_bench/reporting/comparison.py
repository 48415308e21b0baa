"""The comparison with the values published in thesis Tables 4.3 and 4.4.

Only a thesis-profile run (``profile.name == "thesis"``: 750 epochs, 5 trials x
3 folds, several refit seeds) is compared; the caption names the run and the
differences in data and method. Without one the table says so instead of
comparing a shorter run. Conditioning times are compared as a ratio (our CPU
and our incremental factored EKF vs the thesis's CPU and full reconditioning);
the thesis's values are single runs.
"""

from __future__ import annotations

import logging
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from regen_bench.reporting.collect import config_key_columns, model_label, segmentation_label
from regen_bench.reporting.render import tex_escape
from regen_bench.reporting.tablebase import (DECIMALS, Table, format_value, lookup_summary, round_value,
                                             status_text, summarise_metrics, table_suffix)

__all__ = ["load_thesis_values", "thesis_comparison", "thesis_run_cells", "THESIS_PROFILE", "run_recordings",
           "compare_runs", "format_run_comparison"]

log = logging.getLogger(__name__)

THESIS_PROFILE = "thesis"


def load_thesis_values(path: str | Path | None = None) -> pd.DataFrame:
    """The thesis's published Table 4.3/4.4 values (``value`` kept as printed, a string)."""
    if path is None:
        text = resources.files("regen_bench.reporting").joinpath("thesis_values.csv").read_text("utf-8")
        from io import StringIO
        return pd.read_csv(StringIO(text), dtype=str, keep_default_na=False)
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def _profile(record) -> str:
    cfg = (record or {}).get("config") or {}
    prof = cfg.get("profile")
    return str(prof.get("name")) if isinstance(prof, dict) and prof.get("name") is not None else ""


def thesis_run_cells(records: pd.DataFrame, data: str) -> tuple[list[str], str]:
    """Cell ids of the thesis-profile run of ``data`` and that run's sweep name.

    records: :class:`~regen_bench.reporting.collect.Results` ``records``. With
    several thesis-profile sweeps, one with the thesis BIP setting (unanchored
    EKF, gated library: no ``bip_variant``) wins over the BIP variants, then the
    one with the most finished cells, then the last name. Returns ``([], "")``
    when there is none.
    """
    rec = records[(records["data"].astype(str) == str(data))]
    rec = rec[[_profile(r) == THESIS_PROFILE for r in rec["record"]]]
    if rec.empty:
        return [], ""
    variant = rec["bip_variant"].fillna("").astype(str) if "bip_variant" in rec else pd.Series("", index=rec.index)
    rec = rec.assign(_done=(rec["status"] == "done").astype(int), _thesis=(variant == "").astype(int))
    done = rec.groupby("sweep")["_done"].sum()
    thesis = rec.groupby("sweep")["_thesis"].min()
    sweep = sorted(done.index, key=lambda s: (int(thesis[s]), int(done[s]), str(s)))[-1]
    return sorted(rec.loc[rec["sweep"] == sweep, "cell_id"]), str(sweep)


def _differences(records: pd.DataFrame, cells: list[str], examples: pd.DataFrame) -> str:
    """Caption text: data set, DOFs, labels and segment source, anchoring of the compared run."""
    rec = records[records["cell_id"].isin(cells)]
    first = next((r for r in rec["record"] if isinstance(r, dict) and r.get("config")), {}) or {}
    cfg = first.get("config") or {}
    data = cfg.get("data") or {}
    seg = cfg.get("segmentation") or {}
    anchor = (cfg.get("bip") or {}).get("anchor")
    dofs = "unknown"
    ex = examples[examples["cell_id"].isin(cells)] if not examples.empty else examples
    if not ex.empty:
        row = ex.iloc[0]
        dofs = f"{np.shape(row['observed'])[-1]} observed + {np.shape(row['recorded'])[-1]} controlled"
    return (f"Data differences: ours = {data.get('name', 'unknown')} ({data.get('loader', '?')} loader), "
            f"{dofs} DOFs, segment labels from {seg.get('segment_source', 'auto')} "
            f"(automatic ZCV boundaries unless annotated), BIP "
            f"{'anchored on the robot pose' if anchor else 'unanchored (thesis setting)'}"
            f"{'' if anchor is not None else ' (not recorded)'}; thesis = NuiSI human-human "
            "recordings, unanchored BIPs.")


def _refusal(data: str | None, several: bool, where: str) -> Table:
    message = (f"no thesis-profile run of {data} among the records (profile.name == 'thesis'); "
               "the published values are compared with thesis-profile runs only")
    log.warning("thesis comparison for %s: %s", data, message)
    cols = ["Comparison"]
    text = pd.DataFrame([[message]], columns=cols)
    return Table(name=f"thesis_comparison{table_suffix(data, several)}",
                 title=f"Comparison with the thesis{where}",
                 caption="Not made: " + message + ". Run python -m regen_bench +sweep=ablation "
                         "profile=thesis to produce one.",
                 data=pd.DataFrame({"status": ["refused"], "reason": [message]}), text=text,
                 bold=pd.DataFrame(False, index=text.index, columns=cols), latex_columns=cols,
                 n_label_columns=1)


def _versus(metric: str, mean: float, published: float) -> tuple[float, float, str]:
    """(difference, ratio, display): times as ours / thesis, everything else as ours - thesis."""
    if not math.isfinite(mean):
        return math.nan, math.nan, "-"
    if "time" in metric:
        ratio = mean / published if published else math.nan
        return math.nan, ratio, f"x {ratio:.3g}" if math.isfinite(ratio) else "-"
    diff = mean - published
    return diff, math.nan, f"{round_value(diff):+.{DECIMALS}f}"


def thesis_comparison(results, thesis: pd.DataFrame, *, data: str | None = None,
                      several: bool = False) -> Table:
    """Our mean ± std (thesis-profile run only) beside each published value, thesis order.

    results: :class:`~regen_bench.reporting.collect.Results`; thesis: :func:`load_thesis_values`.
    """
    where = f" on {data}" if several else ""
    cells, sweep = thesis_run_cells(results.records, data)
    if not cells:
        return _refusal(data, several, where)
    summary = summarise_metrics(results.metrics[results.metrics["cell_id"].isin(cells)])
    configs = results.configurations(data)
    configs = configs[[bool(set(c) & set(cells)) for c in configs["cell_ids"]]]
    rows_data, rows_text = _compare_rows(summary, configs, thesis)
    cols = ["Table", "Model", "Segmentation", "Classification", "Metric", "Thesis (single run)", "Ours",
            "Ours vs thesis", "Source"]
    text = pd.DataFrame(rows_text, columns=cols)
    return Table(name=f"thesis_comparison{table_suffix(data, several)}",
                 title=f"Comparison with the thesis{where}",
                 caption=f"Run compared: {sweep} (thesis profile). Our values (mean ± std over "
                         "seeds) beside the values published in thesis Tables 4.3 and 4.4, which are "
                         "single runs; thesis 'Non-MTL RWAE' is our rwae_cl and CL shares its "
                         "classifier. 'Ours vs thesis' is ours − thesis, except for times: ours / "
                         "thesis (x), since the CPUs differ and so does the algorithm (our "
                         "incremental factored EKF vs the thesis's full reconditioning). "
                         + _differences(results.records, cells, results.examples),
                 data=pd.DataFrame(rows_data), text=text,
                 bold=pd.DataFrame(False, index=text.index, columns=cols),
                 latex_columns=[tex_escape(c) for c in cols], n_label_columns=5,
                 align=["left"] * 5 + ["right"] * 3 + ["left"])


def _compare_rows(summary: pd.DataFrame, configs: pd.DataFrame, thesis: pd.DataFrame):
    lookup = lookup_summary(summary)
    done = configs[configs["status"] == "done"]
    status = {(str(r["model"]), str(r["segmentation"])): status_text(r) for _, r in configs.iterrows()}
    rows_data, rows_text = [], []
    for _, row in thesis.iterrows():
        match = done[(done["model"] == row["model"]) & (done["segmentation"] == row["segmentation"])]
        mean, std, n = math.nan, math.nan, 0
        if len(match):
            cfg = match.sort_values("variant").iloc[0]
            key = tuple(str(cfg[k]) for k in config_key_columns) + (
                str(row["table"]), str(row["classification"]), str(row["metric"]))
            mean, std, n = lookup.get(key, (math.nan, math.nan, 0))
        diff, ratio, shown = _versus(str(row["metric"]), mean, float(row["value"]))
        state = status.get((row["model"], row["segmentation"]), "not run")
        rows_data.append(_data_row(row, row["value"], mean, std, n, diff, ratio, state, row["source"]))
        ours = format_value(mean, std, n) if n else (state if state != "done" else "-")
        rows_text.append([row["table"], model_label(row["model"]), segmentation_label(row["segmentation"]),
                          "NN" if row["classification"] == "nn" else row["classification"],
                          row["metric"], row["value"], ours, shown, row["source"]])
    # configurations the thesis does not have: our numbers for the same metrics, no thesis value
    published = set(zip(thesis["model"], thesis["segmentation"]))
    metric_keys = list(dict.fromkeys(zip(thesis["table"], thesis["classification"], thesis["metric"])))
    for _, cfg in configs.iterrows():
        if (cfg["model"], cfg["segmentation"]) in published:
            continue
        label = [model_label(cfg["model"]), segmentation_label(cfg["segmentation"])]
        for table, classification, metric in (metric_keys if cfg["status"] == "done" else [("", "", "")]):
            key = tuple(str(cfg[k]) for k in config_key_columns) + (table, classification, metric)
            mean, std, n = lookup.get(key, (math.nan, math.nan, 0))
            row = {"table": table, "model": cfg["model"], "segmentation": cfg["segmentation"],
                   "classification": classification, "metric": metric}
            rows_data.append(_data_row(row, "", mean, std, n, math.nan, math.nan, status_text(cfg),
                                       "not in the thesis"))
            ours = format_value(mean, std, n) if cfg["status"] == "done" else status_text(cfg)
            rows_text.append([table, *label, "NN" if classification == "nn" else classification,
                              metric, "-", ours, "-", "not in the thesis"])
    return rows_data, rows_text


def _data_row(row, published, mean, std, n, diff, ratio, state, source) -> dict:
    fin = math.isfinite
    return {"table": row["table"], "model": row["model"], "segmentation": row["segmentation"],
            "classification": row["classification"], "metric": row["metric"], "thesis": published,
            "ours_mean": round_value(mean) if fin(mean) else math.nan,
            "ours_std": round_value(std) if n > 1 and fin(std) else math.nan, "n_seeds": n,
            "difference": round_value(diff) if fin(diff) else math.nan,
            "ratio": float(f"{ratio:.6g}") if fin(ratio) else math.nan, "status": state, "source": source}


# ---------------------------------------------------------------- regen-report --compare RUN_A RUN_B


def run_recordings(root: str | Path) -> pd.DataFrame:
    """The per_recording.csv rows of every finished cell under ``root`` (a results or sweep folder).

    Raises :class:`~regen_bench.reporting.collect.ReportError` when no cell there has any."""
    from regen_bench.reporting.collect import ReportError, find_cell_dirs
    from regen_bench.tracking.records import read_status

    frames = []
    for cell_dir in find_cell_dirs(root):
        path = cell_dir / "per_recording.csv"
        if read_status(cell_dir).get("status") == "done" and path.is_file():
            frames.append(pd.read_csv(path))
    if not frames:
        raise ReportError(f"{root}: no finished cell with per_recording.csv (records written before "
                          "per-recording values existed cannot be paired by recording)")
    return pd.concat(frames, ignore_index=True)


def compare_runs(root_a: str | Path, root_b: str | Path) -> pd.DataFrame:
    """Paired differences A - B for every cell, classification and metric both runs have
    (:func:`~regen_bench.reporting.statistics.compare_records`: by test recording, fold and seed
    means; bootstrap CI over recordings, sign-flip p, Holm over all rows)."""
    from regen_bench.reporting.collect import ReportError
    from regen_bench.reporting.statistics import compare_records

    out = compare_records(run_recordings(root_a), run_recordings(root_b))
    if out.empty:
        raise ReportError(f"{root_a} and {root_b} share no cell, classification and metric with "
                          "per-recording values on the same test recordings")
    return out


def format_run_comparison(frame: pd.DataFrame, root_a, root_b) -> str:
    """A plain-text table of :func:`compare_runs`, with a line saying what it is."""
    shown = frame.assign(ci=[f"[{lo:.4g}, {hi:.4g}]" for lo, hi in zip(frame["ci_low"], frame["ci_high"])])
    shown = shown[["cell", "classification", "metric", "n", "a_mean", "b_mean", "difference", "ci", "p", "p_holm"]]
    shown.columns = ["cell", "classification", "metric", "n rec.", "A mean", "B mean", "A - B", "95 % CI",
                     "p", "p (Holm)"]
    head = (f"A = {root_a}, B = {root_b}: paired by test recording (means over refit seeds; by fold under "
            "outer K-fold); 95 % CI: percentile bootstrap over test recordings; p: two-sided sign-flip "
            f"test, Holm over the {len(frame)} rows.")
    return head + "\n" + shown.to_string(index=False, float_format=lambda x: f"{x:.4g}")
