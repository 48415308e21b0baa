"""Baseline rows of Tables 4.3 and 4.4 and the MSE-to-hold-still ratio.

Baselines are computed once per dataset and segmentation setting and written
into every cell's ``metrics.csv`` (``evaluation/baselines.py``): Table 4.3
rows with ``classification`` = ``majority`` / ``linear``, Table 4.4 rows
``hold_mse``, ``hold_rmse_cm``, ``mean_mse``, ``mean_rmse_cm`` beside each
classification mode. Here they become pseudo-configurations (one per
variant and segmentation), so the tables show them as rows of their own,
formatted like every other row and never bold.
"""

from __future__ import annotations

import math

import pandas as pd

__all__ = ["BASELINE_MODELS", "add_hold_ratio", "baseline_configs"]

#: pseudo-model name -> (table, {metric shown: metric recorded}, classification recorded or None)
BASELINE_MODELS = {
    "linear": ("4.3", None, "linear"),
    "majority": ("4.3", None, "majority"),
    "hold": ("4.4", {"bip_mse": "hold_mse", "bip_rmse_cm": "hold_rmse_cm", "bip_rmse_deg": "hold_rmse_deg",
                     "bip_mse_median": "hold_mse_median"}, None),
    "class_mean": ("4.4", {"bip_mse": "mean_mse", "bip_rmse_cm": "mean_rmse_cm", "bip_rmse_deg": "mean_rmse_deg",
                           "bip_mse_median": "mean_mse_median"}, None),
}


def add_hold_ratio(metrics: pd.DataFrame) -> pd.DataFrame:
    """Append ``bip_mse_over_hold`` rows: each seed's ``bip_mse`` over its cell's ``hold_mse``.

    metrics: tidy rows (``cell_id, seed, table, classification, metric, value`` ...).
    Cells without baselines (records older than the baselines stage) get none.
    """
    if metrics.empty or "hold_mse" not in set(metrics["metric"]):
        return metrics
    hold = metrics[metrics["metric"] == "hold_mse"].groupby(["cell_id", "classification"])["value"].mean()
    bip = metrics[(metrics["table"].astype(str) == "4.4") & (metrics["metric"] == "bip_mse")].copy()
    keys = list(zip(bip["cell_id"], bip["classification"]))
    bip["value"] = [v / hold[k] if k in hold.index and hold[k] > 0 else math.nan
                    for v, k in zip(bip["value"], keys)]
    bip = bip[[k in hold.index for k in keys]]
    return pd.concat([metrics, bip.assign(metric="bip_mse_over_hold")], ignore_index=True)


def baseline_configs(summary: pd.DataFrame, configs: pd.DataFrame, table: str
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Pseudo-configurations and their summary rows for the baselines of ``table`` ("4.3"/"4.4").

    summary: :func:`~regen_bench.reporting.tablebase.summarise_metrics` output;
    configs: the configurations of one data set. Returns ``(configs, summary)``
    frames to append (empty when the records carry no baselines).
    """
    done = configs[configs["status"] == "done"]
    rows, found = [], []
    for (variant, seg), group in done.groupby(["variant", "segmentation"], sort=False):
        data = str(group["data"].iloc[0])
        here = summary[(summary["data"].astype(str) == data) & (summary["variant"].astype(str) == str(variant))
                       & (summary["segmentation"].astype(str) == str(seg))
                       & summary["model"].isin(list(group["model"]))]
        for name, (tab, rename, classification) in BASELINE_MODELS.items():
            if tab != table:
                continue
            picked = _pick(here, tab, rename, classification)
            if picked.empty:
                continue
            found.append(picked.assign(data=data, variant=variant, model=name, segmentation=seg))
            rows.append({"data": data, "variant": variant, "model": name, "segmentation": seg,
                         "status": "done", "reason": "", "n_cells": 1, "cell_ids": ()})
    cols = list(configs.columns)
    if not rows:
        return pd.DataFrame(columns=cols), summary.iloc[0:0]
    return pd.DataFrame(rows).reindex(columns=cols), pd.concat(found, ignore_index=True)


def _pick(here: pd.DataFrame, table: str, rename: dict | None, classification: str | None) -> pd.DataFrame:
    """The summary rows of one baseline, from the first model that has them, as the tables read them."""
    for model in here["model"].drop_duplicates():
        rows = here[(here["model"] == model) & (here["table"].astype(str) == table)]
        if classification is not None:  # Table 4.3: the baseline's own classification column
            got = rows[rows["classification"] == classification]
            if not got.empty:
                return got.assign(classification="nn")
            continue
        got = rows[rows["metric"].isin(list(rename.values()))]
        if got.empty:
            continue
        out = got.assign(metric=got["metric"].map({v: k for k, v in rename.items()}))
        ratio = _ratio_rows(rows, rename)
        return pd.concat([out, ratio], ignore_index=True)
    return here.iloc[0:0]


def _ratio_rows(rows: pd.DataFrame, rename: dict) -> pd.DataFrame:
    """``bip_mse_over_hold`` of a baseline: its MSE over hold_mse, per classification."""
    out = []
    for _, g in rows.groupby("classification", sort=False):
        mse, hold = g[g["metric"] == rename["bip_mse"]], g[g["metric"] == "hold_mse"]
        if mse.empty or hold.empty:
            continue
        row = mse.iloc[0].copy()
        row["mean"] = float(mse["mean"].iloc[0]) / float(hold["mean"].iloc[0])
        row["std"], row["n"], row["metric"] = math.nan, 1, "bip_mse_over_hold"
        out.append(row)
    return pd.DataFrame(out)
