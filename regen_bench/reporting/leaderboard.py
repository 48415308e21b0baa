"""The leaderboard: every recogniser x generator pair of a data set, ranked by NN-classification MSE.

One row per configuration (``model`` = the recogniser; the generator from the
variant ``generator=<name>``, ``bip`` otherwise, other BIP variants kept in
brackets) with Table 4.3's accuracy, Table 4.4's MSE under optimal and NN
classification, MSE / hold, the median over test recordings of the per-
recording MSE (``per_recording.csv`` rows ``classification=nn,
metric=bip_mse`` when the records have them, else ``-``) and the streaming
time per step (mean, p99). The baselines hold (the robot holds its start
pose) and class mean (oracle class and timing) are rows of their own, ranked
with the rest and never bold. Built from the same summary as Tables 4.3/4.4.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from regen_bench.reporting.collect import config_key_columns, model_label, segmentation_label
from regen_bench.reporting.tablebase import (Table, format_value, is_lower_better, lookup_summary, round_value,
                                             table_suffix, best_mask)

__all__ = ["leaderboard", "LEADERBOARD_COLUMNS", "generator_of"]

#: (key, header, (table, classification, metric) or None for the per-recording median)
LEADERBOARD_COLUMNS = (
    ("accuracy", "Accuracy", ("4.3", "nn", "accuracy")),
    ("mse_optimal", "MSE (optimal)", ("4.4", "optimal", "bip_mse")),
    ("mse_nn", "MSE (NN)", ("4.4", "nn", "bip_mse")),
    ("mse_over_hold", "MSE / hold (NN)", ("4.4", "nn", "bip_mse_over_hold")),
    ("median_recording_mse", "Median rec. MSE (NN)", None),
    ("step_time_mean_s", "Time / step [s]", ("4.4", "nn", "step_time_mean_s")),
    ("step_time_p99_s", "p99 / step [s]", ("4.4", "nn", "step_time_p99_s")),
)
_LABELS = ["Rank", "Recogniser", "Generator", "Segmentation"]
_BASELINES = (("hold", "Hold start pose (baseline)", "hold_mse"),
              ("class_mean", "Class mean, oracle timing (baseline)", "mean_mse"))


def generator_of(variant: str) -> str:
    """``"generator=promp"`` -> ``"promp"``; ``""`` -> ``"bip"``; other variants -> ``"bip [<variant>]"``."""
    parts = str(variant).split()
    gen = next((p.split("=", 1)[1] for p in parts if p.startswith("generator=")), "bip")
    rest = " ".join(p for p in parts if not p.startswith("generator="))
    return f"{gen} [{rest}]" if rest else gen


def _median_recording_mse(cell_dirs, classification: str) -> float:
    """Mean over refit seeds of the median per-recording ``bip_mse`` (NaN without per_recording.csv)."""
    frames = [pd.read_csv(p) for p in (Path(d) / "per_recording.csv" for d in cell_dirs) if p.is_file()]
    if not frames:
        return math.nan
    rows = pd.concat(frames, ignore_index=True)
    rows = rows[(rows["classification"].astype(str) == classification) & (rows["metric"] == "bip_mse")]
    if rows.empty:
        return math.nan
    return float(rows.groupby("seed")["value"].median().mean())


def _baseline_rows(summary: pd.DataFrame, data: str, segmentations, cell_dirs: dict) -> list[dict]:
    """Hold and class-mean rows per segmentation (hold: one row when the settings share its value)."""
    here = summary[(summary["data"].astype(str) == data) & (summary["table"].astype(str) == "4.4")
                   & (summary["classification"] == "nn")]
    rows = []
    for name, label, metric in _BASELINES:
        per_seg = {}
        for seg in segmentations:
            at = here[here["segmentation"].astype(str) == seg]
            part, hold = at[at["metric"] == metric], at[at["metric"] == "hold_mse"]
            if len(part):
                per_seg[seg] = (float(part["mean"].iloc[0]), float(hold["mean"].iloc[0]) if len(hold) else math.nan)
        if name == "hold" and len({v for v, _ in per_seg.values()}) == 1:  # one test split: one row
            per_seg = {"-": next(iter(per_seg.values()))}
        for seg, (value, h) in per_seg.items():
            dirs = [d for s in segmentations for d in cell_dirs.get(s, [])] if seg == "-" else cell_dirs.get(seg, [])
            rows.append({"recogniser": label, "generator": "-", "segmentation": seg, "baseline": True,
                         "mse_optimal": value, "mse_nn": value, "mse_over_hold": value / h if h > 0 else math.nan,
                         "median_recording_mse": _median_recording_mse(dirs, name)})
    return rows


def _config_rows(summary: pd.DataFrame, configs: pd.DataFrame, cell_dirs: dict) -> list[dict]:
    lookup = lookup_summary(summary)
    rows = []
    for _, cfg in configs[configs["status"] == "done"].iterrows():
        key = tuple(str(cfg[k]) for k in config_key_columns)
        row = {"recogniser": model_label(cfg["model"]), "generator": generator_of(cfg["variant"]),
               "segmentation": str(cfg["segmentation"]), "baseline": False}
        for name, _, where in LEADERBOARD_COLUMNS:
            if where is not None:
                row[name] = lookup.get(key + where, (math.nan, math.nan, 0))[0]
        row["median_recording_mse"] = _median_recording_mse([cell_dirs["cell"][c] for c in cfg["cell_ids"]], "nn")
        rows.append(row)
    return rows


def leaderboard(results, summary: pd.DataFrame, *, data: str, several: bool = False) -> Table | None:
    """The leaderboard of data set ``data`` (None when it has no finished configuration)."""
    configs = results.configurations(data)
    rec = results.records[results.records["data"].astype(str) == data]
    dirs = {"cell": dict(zip(rec["cell_id"], rec["cell_dir"]))}
    for seg, group in rec[rec["status"] == "done"].groupby("segmentation"):
        dirs[str(seg)] = list(group["cell_dir"])
    rows = _config_rows(summary, configs, dirs)
    if not rows:
        return None
    segs = list(dict.fromkeys(r["segmentation"] for r in rows))
    rows += _baseline_rows(summary, data, segs, dirs)
    frame = pd.DataFrame(rows)
    frame["_key"] = [v if math.isfinite(v) else math.inf for v in frame["mse_nn"]]
    frame = frame.sort_values(["_key", "baseline"], kind="stable").drop(columns="_key").reset_index(drop=True)
    frame.insert(0, "rank", range(1, len(frame) + 1))
    return _as_table(frame, data, several)


def _as_table(frame: pd.DataFrame, data: str, several: bool) -> Table:
    names = [c[0] for c in LEADERBOARD_COLUMNS]
    out = frame[["rank", "recogniser", "generator", "segmentation"]].copy()
    text = pd.DataFrame({"Rank": frame["rank"].astype(str), "Recogniser": frame["recogniser"],
                         "Generator": frame["generator"],
                         "Segmentation": [segmentation_label(s) for s in frame["segmentation"]]})
    bold = pd.DataFrame(False, index=text.index, columns=_LABELS + [c[1] for c in LEADERBOARD_COLUMNS])
    skip = frame["baseline"].to_numpy()
    for name, header, where in LEADERBOARD_COLUMNS:
        values = [float(v) if v is not None and not pd.isna(v) else math.nan for v in frame.get(name, [math.nan] * len(frame))]
        out[name] = [round_value(v) if math.isfinite(v) else math.nan for v in values]
        text[header] = [format_value(v) for v in values]
        metric = "bip_mse" if where is None else where[2]
        idx = [i for i in range(len(values)) if not skip[i]]
        for i, b in zip(idx, best_mask([values[i] for i in idx], is_lower_better(metric))):
            bold.at[i, header] = b
    where = f" on {data}" if several else ""
    caption = ("Every recogniser x generator configuration ranked by the MSE of the controlled agent under NN "
               "classification (Table 4.4, normalised units): Table 4.3 accuracy, MSE under optimal and NN "
               "classification, MSE / hold (< 1: better than holding the start pose), the median over test "
               "recordings of the per-recording MSE (per_recording.csv; - without it), and the streaming "
               "time per step (recogniser + generator, mean and p99, seconds, one run). Generator bip = the "
               "gated BIP library (bracketed: its variant), promp = interaction ProMP with maximum-likelihood "
               "time-scaling, regressor = causal LSTM. Baselines ranked with the rest, never bold; mean over "
               "seeds; best per column in bold.")
    return Table(name=f"leaderboard{table_suffix(data, several)}", title=f"Leaderboard{where}", caption=caption,
                 data=out, text=text, bold=bold, latex_columns=_LABELS + [h for _, h, _ in LEADERBOARD_COLUMNS],
                 n_label_columns=len(_LABELS))
