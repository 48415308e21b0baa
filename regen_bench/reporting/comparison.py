"""The comparison with the values published in thesis Tables 4.3 and 4.4."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import pandas as pd

from regen_bench.reporting.collect import config_key_columns, model_label, segmentation_label
from regen_bench.reporting.render import tex_escape
from regen_bench.reporting.tablebase import (DECIMALS, Table, format_value, lookup_summary, round_value,
                                             status_text, table_suffix)

__all__ = ["load_thesis_values", "thesis_comparison"]


def load_thesis_values(path: str | Path | None = None) -> pd.DataFrame:
    """The thesis's published Table 4.3/4.4 values (``value`` kept as printed, a string)."""
    if path is None:
        text = resources.files("regen_bench.reporting").joinpath("thesis_values.csv").read_text("utf-8")
        from io import StringIO
        return pd.read_csv(StringIO(text), dtype=str, keep_default_na=False)
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def thesis_comparison(summary: pd.DataFrame, configs: pd.DataFrame, thesis: pd.DataFrame, *,
                      data: str | None = None, several: bool = False) -> Table:
    """Our mean ± std beside each published thesis value (thesis order), with the difference."""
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
        published = float(row["value"])
        diff = mean - published if math.isfinite(mean) else math.nan
        state = status.get((row["model"], row["segmentation"]), "not run")
        rows_data.append({"table": row["table"], "model": row["model"],
                          "segmentation": row["segmentation"],
                          "classification": row["classification"], "metric": row["metric"],
                          "thesis": row["value"],
                          "ours_mean": round_value(mean) if math.isfinite(mean) else math.nan,
                          "ours_std": round_value(std) if n > 1 and math.isfinite(std) else math.nan,
                          "n_seeds": n, "difference": round_value(diff) if math.isfinite(diff) else math.nan,
                          "status": state, "source": row["source"]})
        ours = format_value(mean, std, n) if n else (state if state != "done" else "-")
        rows_text.append([row["table"], model_label(row["model"]), segmentation_label(row["segmentation"]),
                          "NN" if row["classification"] == "nn" else row["classification"],
                          row["metric"], row["value"], ours,
                          f"{round_value(diff):+.{DECIMALS}f}" if math.isfinite(diff) else "-",
                          row["source"]])
    # configurations the thesis does not have: our numbers for the same metrics, no thesis value
    published = set(zip(thesis["model"], thesis["segmentation"]))
    metric_keys = list(dict.fromkeys(zip(thesis["table"], thesis["classification"], thesis["metric"])))
    for _, cfg in configs.iterrows():
        if (cfg["model"], cfg["segmentation"]) in published:
            continue
        label = [model_label(cfg["model"]), segmentation_label(cfg["segmentation"])]
        keys = metric_keys if cfg["status"] == "done" else [("", "", "")]
        for table, classification, metric in keys:
            key = tuple(str(cfg[k]) for k in config_key_columns) + (table, classification, metric)
            mean, std, n = lookup.get(key, (math.nan, math.nan, 0))
            state = status_text(cfg)
            rows_data.append({"table": table, "model": cfg["model"], "segmentation": cfg["segmentation"],
                              "classification": classification, "metric": metric, "thesis": "",
                              "ours_mean": round_value(mean) if math.isfinite(mean) else math.nan,
                              "ours_std": round_value(std) if n > 1 and math.isfinite(std) else math.nan,
                              "n_seeds": n, "difference": math.nan, "status": state,
                              "source": "not in the thesis"})
            ours = format_value(mean, std, n) if cfg["status"] == "done" else state
            rows_text.append([table, *label, "NN" if classification == "nn" else classification,
                              metric, "-", ours, "-", "not in the thesis"])
    cols = ["Table", "Model", "Segmentation", "Classification", "Metric", "Thesis", "Ours",
            "Ours − thesis", "Source"]
    text = pd.DataFrame(rows_text, columns=cols)
    where = f" on {data}" if several else ""
    return Table(name=f"thesis_comparison{table_suffix(data, several)}",
                 title=f"Comparison with the thesis{where}",
                 caption="Our values (mean ± std over seeds) beside the values published in thesis "
                         "Tables 4.3 and 4.4; thesis 'Non-MTL RWAE' is our rwae_cl and CL shares its "
                         "classifier.",
                 data=pd.DataFrame(rows_data), text=text,
                 bold=pd.DataFrame(False, index=text.index, columns=cols),
                 latex_columns=[tex_escape(c) for c in cols], n_label_columns=5,
                 align=["left"] * 5 + ["right"] * 3 + ["left"])

