"""The table model shared by every report table: values, formatting, summaries over seeds.

A :class:`Table` holds a numeric frame (written as CSV) and a display frame
of strings plus a bold mask (written as Markdown, booktabs LaTeX and HTML by
:mod:`regen_bench.reporting.render`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pandas as pd

from regen_bench.reporting.collect import config_key_columns, model_label, segmentation_label

__all__ = ["Table", "DECIMALS", "PM", "format_value", "is_lower_better", "summarise_metrics",
           "lookup_summary", "status_text", "best_mask", "table_suffix", "slug", "label_frame",
           "round_value"]

DECIMALS = 5
PM = " ± "

_HIGHER = {"accuracy", "balanced_accuracy", "f1_macro", "coverage", "realtime_margin", "precision",
           "recall", "f1"}
_LOWER = {"cel", "mse", "bip_mse", "bip_rmse_cm", "bip_rmse_deg", "bip_mse_over_hold", "bip_mse_inferred"}


def is_lower_better(metric: str) -> bool | None:
    """True (lower is better), False (higher is better) or None (no best)."""
    if metric in _LOWER or "time" in metric:
        return True
    if metric in _HIGHER:
        return False
    return None


def round_value(x: float) -> float:
    return round(float(x), DECIMALS) + 0.0  # + 0.0: no "-0.00000"


def format_value(mean: float, std: float = math.nan, n: int = 1) -> str:
    """``"0.12345"`` or ``"0.12345 ± 0.00100"`` (std over seeds when n > 1); NaN -> ``"-"``."""
    if mean is None or not math.isfinite(float(mean)):
        return "-"
    text = f"{round_value(mean):.{DECIMALS}f}"
    if n > 1 and std is not None and math.isfinite(float(std)):
        text += f"{PM}{round_value(std):.{DECIMALS}f}"
    return text


@dataclass
class Table:
    """One rendered table.

    ``data``: the numeric CSV frame. ``text``: display strings (columns are
    the Markdown headers), ``bold``: same shape, True where the value is the
    column's best. ``latex_columns``: LaTeX headers; ``groups``: optional
    ``[(label, n_columns)]`` spanning header over the display columns;
    ``spans``: row -> first column of a "failed: ..." note that spans the rest.
    """

    name: str
    title: str
    caption: str
    data: pd.DataFrame
    text: pd.DataFrame
    bold: pd.DataFrame
    latex_columns: list[str]
    n_label_columns: int
    groups: list[tuple[str, int]] | None = None
    spans: dict[int, int] = field(default_factory=dict)
    align: list[str] | None = None  # per display column "left"/"right"; default: labels left
    float_format: str = f"%.{DECIMALS}f"  # numbers of the CSV frame

    def alignment(self) -> list[str]:
        n = len(self.text.columns)
        return self.align or (["left"] * self.n_label_columns + ["right"] * (n - self.n_label_columns))



def summarise_metrics(metrics: pd.DataFrame) -> pd.DataFrame:
    """Mean, sample std and count over seeds per configuration, table, classification and metric.

    Rows of one seed are averaged first (a seed counts once). Adds the derived
    ``bip_mse_over_hold`` (Table 4.4 MSE over holding the start pose).
    """
    keys = config_key_columns + ["table", "classification", "metric"]
    if metrics.empty:
        return pd.DataFrame(columns=keys + ["mean", "std", "n"])
    from regen_bench.reporting.baseline_rows import add_hold_ratio

    metrics = add_hold_ratio(metrics)  # each seed's bip_mse / its cell's hold_mse
    per_seed = metrics.groupby(keys + ["seed"], sort=False, dropna=False)["value"].mean().reset_index()
    grouped = per_seed.groupby(keys, sort=False, dropna=False)["value"]
    out = pd.DataFrame({"mean": grouped.mean(), "std": grouped.std(ddof=1),
                        "n": grouped.count()}).reset_index()
    return out


def lookup_summary(summary: pd.DataFrame) -> dict[tuple, tuple[float, float, int]]:
    keys = config_key_columns + ["table", "classification", "metric"]
    return {tuple(str(v) for v in row[keys]): (row["mean"], row["std"], int(row["n"]))
            for _, row in summary.iterrows()}


def label_frame(configs: pd.DataFrame, with_variant: bool) -> tuple[pd.DataFrame, pd.DataFrame, list]:
    data = pd.DataFrame({"model": configs["model"].astype(str),
                         "segmentation": configs["segmentation"].astype(str)})
    text = pd.DataFrame({"Model": [model_label(m) for m in configs["model"]],
                         "Segmentation": [segmentation_label(s) for s in configs["segmentation"]]})
    tex = ["Model", "Segmentation"]
    if with_variant:
        data["variant"] = configs["variant"].astype(str).values
        text["Variant"] = configs["variant"].astype(str).values
        tex.append("Variant")
    return data, text, tex


def status_text(row) -> str:
    return "done" if row["status"] == "done" else f"failed: {row['reason'] or 'unknown reason'}"


def best_mask(values: list[float], lower: bool | None) -> list[bool]:
    finite = [v for v in values if isinstance(v, float) and math.isfinite(v)]
    if lower is None or not finite:
        return [False] * len(values)
    best = min(finite) if lower else max(finite)
    return [isinstance(v, float) and math.isfinite(v) and v == best for v in values]


def table_suffix(data: str | None, several: bool) -> str:
    return f"_{slug(data)}" if several and data is not None else ""


def slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in str(text))

