"""Tables 4.3, 4.4, A.1 and the thesis comparison, from tidy DataFrames.

Every table is built from the concatenated ``metrics.csv`` rows (one
DataFrame) and the configuration list, so a new model or segmentation name
becomes a new row without code changes. A :class:`Table` holds a numeric
frame (written as CSV) and a display frame of strings plus a bold mask
(written as Markdown and booktabs LaTeX). All output is deterministic: the
same records give the same bytes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable

import pandas as pd

from regen_bench.reporting.baseline_rows import BASELINE_MODELS, baseline_configs
from regen_bench.reporting.collect import ReportError, config_key_columns, config_label, sort_configurations
from regen_bench.reporting.comparison import load_thesis_values, thesis_comparison
from regen_bench.reporting.provenance import basis_table, revision_note
from regen_bench.reporting.render import tex_escape, to_html, to_latex, to_markdown, write_table, write_text
from regen_bench.reporting.table_a1 import table_a1
from regen_bench.reporting.tablebase import (DECIMALS, Table, best_mask, format_value, is_lower_better,
                                             label_frame, lookup_summary, round_value, status_text,
                                             summarise_metrics, table_suffix)

__all__ = ["Table", "TABLE_43_COLUMNS", "TABLE_44_COLUMNS", "summarise_metrics", "check_metrics",
           "table_43", "table_44", "table_a1", "thesis_comparison", "load_thesis_values",
           "write_table", "to_markdown", "to_latex", "to_html", "format_value", "is_lower_better",
           "DECIMALS", "write_text", "tex_escape", "basis_table", "revision_note"]



#: (metric, header) shown in Table 4.3 (classification "nn").
TABLE_43_COLUMNS = (("cel", "CEL"), ("accuracy", "Accuracy"), ("mse", "MSE"),
                    ("balanced_accuracy", "Balanced acc."), ("f1_macro", "Macro F1"))
#: (metric, header) shown in Table 4.4 for each classification.
TABLE_44_COLUMNS = (("bip_time_mean_s", "Avg. time [s]"), ("bip_mse", "MSE"),
                    ("bip_mse_over_hold", "MSE / hold"), ("bip_mse_inferred", "MSE inferred"),
                    ("coverage", "Coverage"), ("bip_time_p99_s", "p99 time [s]"),
                    ("bip_rmse_cm", "RMSE [cm]"), ("bip_mse_median", "Median MSE over recordings"),
                    ("phase_mae", "Phase MAE"), ("locked", "Locked"))
#: Table 4.4 metrics that older records lack (before the baselines stage; before the phase
#: diagnostics and per-recording values of optimal stage 4): shown as "-".
_OPTIONAL_44 = frozenset({"bip_mse_over_hold", "bip_mse_inferred", "bip_mse_median", "phase_mae", "locked"})
TABLE_44_CLASSIFICATIONS = (("optimal", "optimal classification"), ("nn", "NN classification"))


def check_metrics(metrics: pd.DataFrame, records: pd.DataFrame,
                  required: Iterable[tuple[str, str, str]] | None = None) -> None:
    """Raise :class:`ReportError` naming ``metrics.csv`` when a done cell lacks a needed metric.

    ``required``: ``(table, classification, metric)``; defaults to every
    metric the tables show. A present row whose value is NaN is allowed
    (shown as "-"); a missing row is not.
    """
    if required is None:
        required = [("4.3", "nn", m) for m, _ in TABLE_43_COLUMNS]
        required += [("4.4", c, m) for c, _ in TABLE_44_CLASSIFICATIONS for m, _ in TABLE_44_COLUMNS
                     if m not in _OPTIONAL_44]
    required = list(required)
    for _, rec in records[records["status"] == "done"].iterrows():
        rows = metrics[metrics["cell_id"] == rec["cell_id"]]
        have = set(zip(rows["table"].astype(str), rows["classification"].astype(str),
                       rows["metric"].astype(str)))
        missing = [r for r in required if r not in have]
        if missing:
            path = Path(rec["cell_dir"]) / "metrics.csv"
            listed = ", ".join(f"{m} (table {t}, classification {c})" for t, c, m in missing[:4])
            more = f" and {len(missing) - 4} more" if len(missing) > 4 else ""
            raise ReportError(f"{path}: missing metric {listed}{more}; a done cell needs rows for "
                              f"every metric of Tables 4.3 and 4.4")



def _metric_table(name: str, title: str, caption: str, configs: pd.DataFrame,
                  summary: pd.DataFrame, columns: list[tuple[str, str, str, str]],
                  groups: list[tuple[str, int]] | None, optional: frozenset = frozenset()) -> Table:
    """columns: ``(table, classification, metric, header)``; ``optional`` metrics may be
    missing (records older than the baselines stage: shown as "-"). Baseline rows
    (``BASELINE_MODELS``) are never bold; the best is chosen per variant (one run)."""
    configs = configs.reset_index(drop=True)
    lookup = lookup_summary(summary)
    with_variant = bool((configs["variant"].astype(str) != "").any())
    data, text, tex = label_frame(configs, with_variant)
    n_label = len(text.columns)
    data["status"] = [status_text(r) for _, r in configs.iterrows()]
    n_seeds, spans = [], {}
    bold = pd.DataFrame(False, index=text.index, columns=list(text.columns))
    is_base = configs["model"].isin(list(BASELINE_MODELS)).to_numpy()
    for table, classification, metric, header in columns:
        prefix = f"{classification}_{metric}" if groups else metric
        col_mean, col_std, col_text = [], [], []
        for i, cfg in configs.iterrows():
            key = tuple(str(cfg[k]) for k in config_key_columns) + (table, classification, metric)
            if cfg["status"] != "done":
                mean, std, n, cell = math.nan, math.nan, 0, ""
            elif key not in lookup:
                if not (metric in optional or is_base[i]):
                    raise ReportError(f"no metric {metric!r} (table {table}, classification "
                                      f"{classification}) for {config_label(cfg['model'], cfg['segmentation'], cfg['variant'])}; "
                                      f"cells: {', '.join(cfg['cell_ids'])}")
                mean, std, n, cell = math.nan, math.nan, 0, "-"
            else:
                mean, std, n = lookup[key]
                cell = format_value(mean, std, n)
            col_mean.append(round_value(mean) if math.isfinite(mean) else math.nan)
            col_std.append(round_value(std) if n > 1 and math.isfinite(std) else math.nan)
            col_text.append(cell)
        data[f"{prefix}_mean"] = col_mean
        data[f"{prefix}_std"] = col_std
        header_md = f"{header} ({'optimal' if classification == 'optimal' else 'NN'})" if groups else header
        text[header_md] = col_text
        bold[header_md] = _best_per_variant(col_mean, configs["variant"].astype(str).tolist(), is_base,
                                            is_lower_better(metric))
        tex.append(tex_escape(header))
    for i, cfg in configs.iterrows():
        counts = {lookup.get(tuple(str(cfg[k]) for k in config_key_columns) + c[:3], (0, 0, 0))[2]
                  for c in columns}
        n_seeds.append(max(counts) if counts else 0)
        if cfg["status"] != "done":
            text.iat[i, n_label] = data.at[i, "status"]
            spans[i] = n_label
    data.insert(n_label, "n_seeds", n_seeds)
    return Table(name=name, title=title, caption=caption, data=data, text=text, bold=bold,
                 latex_columns=tex, n_label_columns=n_label, groups=groups, spans=spans)


def _best_per_variant(values: list[float], variants: list[str], skip, lower: bool | None) -> list[bool]:
    """Bold mask: the best value among the non-baseline rows of each variant."""
    out = [False] * len(values)
    for v in dict.fromkeys(variants):
        idx = [i for i, w in enumerate(variants) if w == v and not skip[i]]
        for i, b in zip(idx, best_mask([values[i] for i in idx], lower)):
            out[i] = b
    return out


def _with_baselines(summary: pd.DataFrame, configs: pd.DataFrame, table: str):
    extra, rows = baseline_configs(summary, configs, table)
    if extra.empty:
        return configs, summary
    # baselines below the configurations of their run, in BASELINE_MODELS order, then segmentation
    rank = {m: i for i, m in enumerate(BASELINE_MODELS)}
    extra = sort_configurations(extra)
    extra = extra.iloc[sorted(range(len(extra)), key=lambda i: (str(extra["variant"].iat[i]),
                                                                rank[extra["model"].iat[i]]))]
    parts = []
    for v in dict.fromkeys(list(configs["variant"].astype(str)) + list(extra["variant"].astype(str))):
        parts += [configs[configs["variant"].astype(str) == v], extra[extra["variant"].astype(str) == v]]
    return (pd.concat(parts, ignore_index=True), pd.concat([summary, rows], ignore_index=True))


def table_43(summary: pd.DataFrame, configs: pd.DataFrame, *, data: str | None = None,
             several: bool = False, note: str = "") -> Table:
    """Thesis Table 4.3: NN metrics per configuration (classification "nn"), baselines below."""
    cols = [("4.3", "nn", m, h) for m, h in TABLE_43_COLUMNS]
    where = f" on {data}" if several else ""
    configs, summary = _with_baselines(summary, configs, "4.3")
    return _metric_table(
        f"table_4_3{table_suffix(data, several)}", f"Table 4.3: network metrics{where}",
        "Network metrics per configuration (cf. thesis Table 4.3): CEL (non-weighted, per "
        "timestep), accuracy, reconstruction MSE (per DOF), balanced accuracy and macro F1 (over the "
        "classes that occur as target or prediction) of the NN classification on the test split; "
        "mean ± sample std over seeds, best per column and run in bold. Baselines (not in the "
        "thesis): majority = the training split's most frequent class at every step, linear = "
        "causal logistic regression on the current frame and running statistics of the observed "
        "agent." + note,
        configs, summary, cols, None)


def _table_44_columns(summary: pd.DataFrame, data: str | None) -> tuple[tuple[str, str], ...]:
    """:data:`TABLE_44_COLUMNS`, with RMSE in degrees where ``data``'s records carry ``bip_rmse_deg``
    (a joint-angle controlled agent, e.g. the YuMi of buetepage_hr)."""
    rows = summary if data is None or "data" not in summary else summary[summary["data"].astype(str) == str(data)]
    if "metric" not in rows or not (rows["metric"] == "bip_rmse_deg").any():
        return TABLE_44_COLUMNS
    return tuple(("bip_rmse_deg", "RMSE [deg]") if m == "bip_rmse_cm" else (m, h) for m, h in TABLE_44_COLUMNS)


def table_44(summary: pd.DataFrame, configs: pd.DataFrame, *, data: str | None = None,
             several: bool = False, note: str = "") -> Table:
    """Thesis Table 4.4: BIP conditioning time and MSE, optimal vs NN classification, baselines below."""
    shown = _table_44_columns(summary, data)
    cols = [("4.4", c, m, h) for c, _ in TABLE_44_CLASSIFICATIONS for m, h in shown]
    groups = [(label, len(shown)) for _, label in TABLE_44_CLASSIFICATIONS]
    where = f" on {data}" if several else ""
    configs, summary = _with_baselines(summary, configs, "4.4")
    return _metric_table(
        f"table_4_4{table_suffix(data, several)}", f"Table 4.4: BIP inference{where}",
        "BIP inference per configuration (cf. thesis Table 4.4) with the target (optimal) and the "
        "NN classification: average and p99 conditioning time in seconds, MSE of the controlled "
        "agent (normalised units) over all steps, that MSE over holding the start pose (< 1: "
        "better than doing nothing), the MSE over the steps with an inferred primitive, coverage "
        "(share of steps with an inferred primitive) and RMSE in cm (in degrees where the controlled "
        "agent is joint angles), the median over test recordings of each recording's MSE, the phase MAE "
        "against the true phase (No Seg: t / (T - 1); Seg: the elapsed fraction of the true segment, on "
        "its phase span; circular for cyclic classes) and the number of locked test recordings (final "
        "estimated phase < 0.5 in a segment whose true phase reaches 1, without wrapping); mean ± sample std over "
        "seeds, best per column, group and run in bold. Baselines (not in the thesis), same steps "
        "and units: hold = the robot holds its start pose; class mean = with the true class, the "
        "training demos' mean trajectory at the elapsed fraction of the true segment, an oracle "
        "for timing." + note,
        configs, summary, cols, groups, optional=_OPTIONAL_44)
