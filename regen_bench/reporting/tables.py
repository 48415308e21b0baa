"""Tables 4.3, 4.4, A.1 and the thesis comparison, from tidy DataFrames.

Every table is built from the concatenated ``metrics.csv`` rows (one
DataFrame) and the configuration list, so a new model or segmentation name
becomes a new row without code changes. A :class:`Table` holds a numeric
frame (written as CSV) and a display frame of strings plus a bold mask
(written as Markdown and booktabs LaTeX). All output is deterministic: the
same records give the same bytes.
"""

from __future__ import annotations

import html
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd
from tabulate import tabulate

from regen_bench.reporting.collect import (ReportError, config_key_columns, config_label,
                                           model_label, segmentation_label)
from regen_bench.tracking.records import atomic_write_text

__all__ = ["Table", "TABLE_43_COLUMNS", "TABLE_44_COLUMNS", "summarise_metrics", "check_metrics",
           "table_43", "table_44", "table_a1", "thesis_comparison", "load_thesis_values",
           "write_table", "to_markdown", "to_latex", "to_html", "format_value", "is_lower_better",
           "DECIMALS"]

DECIMALS = 5
PM = " ± "

#: (metric, header) shown in Table 4.3 (classification "nn").
TABLE_43_COLUMNS = (("cel", "CEL"), ("accuracy", "Accuracy"), ("mse", "MSE"),
                    ("balanced_accuracy", "Balanced acc."), ("f1_macro", "Macro F1"))
#: (metric, header) shown in Table 4.4 for each classification.
TABLE_44_COLUMNS = (("bip_time_mean_s", "Avg. time [s]"), ("bip_mse", "MSE"),
                    ("coverage", "Coverage"), ("bip_time_p99_s", "p99 time [s]"),
                    ("bip_rmse_cm", "RMSE [cm]"))
TABLE_44_CLASSIFICATIONS = (("optimal", "optimal classification"), ("nn", "NN classification"))

_HIGHER = {"accuracy", "balanced_accuracy", "f1_macro", "coverage", "realtime_margin", "precision",
           "recall", "f1"}
_LOWER = {"cel", "mse", "bip_mse", "bip_rmse_cm"}

_PARAM_ORDER = ("latent_dim", "lam", "lambda", "lr", "dropout")
_PARAM_LABELS = {"latent_dim": ("D_z", r"$D_z$"), "lam": ("λ", r"$\lambda$"),
                 "lambda": ("λ", r"$\lambda$"), "lr": ("α", r"$\alpha$"),
                 "dropout": ("p_dropout", r"$p_{dropout}$")}
_ROLE_ORDER = ("", "mtl", "rwae", "classifier")


def is_lower_better(metric: str) -> bool | None:
    """True (lower is better), False (higher is better) or None (no best)."""
    if metric in _LOWER or "time" in metric:
        return True
    if metric in _HIGHER:
        return False
    return None


def _round(x: float) -> float:
    return round(float(x), DECIMALS) + 0.0  # + 0.0: no "-0.00000"


def format_value(mean: float, std: float = math.nan, n: int = 1) -> str:
    """``"0.12345"`` or ``"0.12345 ± 0.00100"`` (std over seeds when n > 1); NaN -> ``"-"``."""
    if mean is None or not math.isfinite(float(mean)):
        return "-"
    text = f"{_round(mean):.{DECIMALS}f}"
    if n > 1 and std is not None and math.isfinite(float(std)):
        text += f"{PM}{_round(std):.{DECIMALS}f}"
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

    def alignment(self) -> list[str]:
        n = len(self.text.columns)
        return self.align or (["left"] * self.n_label_columns + ["right"] * (n - self.n_label_columns))


# --------------------------------------------------------------------------- summaries

def summarise_metrics(metrics: pd.DataFrame) -> pd.DataFrame:
    """Mean, sample std and count over seeds per configuration, table, classification and metric.

    Rows of one seed are averaged first (a seed counts once).
    """
    keys = config_key_columns + ["table", "classification", "metric"]
    if metrics.empty:
        return pd.DataFrame(columns=keys + ["mean", "std", "n"])
    per_seed = metrics.groupby(keys + ["seed"], sort=False, dropna=False)["value"].mean().reset_index()
    grouped = per_seed.groupby(keys, sort=False, dropna=False)["value"]
    out = pd.DataFrame({"mean": grouped.mean(), "std": grouped.std(ddof=1),
                        "n": grouped.count()}).reset_index()
    return out


def check_metrics(metrics: pd.DataFrame, records: pd.DataFrame,
                  required: Iterable[tuple[str, str, str]] | None = None) -> None:
    """Raise :class:`ReportError` naming ``metrics.csv`` when a done cell lacks a needed metric.

    ``required``: ``(table, classification, metric)``; defaults to every
    metric the tables show. A present row whose value is NaN is allowed
    (shown as "-"); a missing row is not.
    """
    if required is None:
        required = [("4.3", "nn", m) for m, _ in TABLE_43_COLUMNS]
        required += [("4.4", c, m) for c, _ in TABLE_44_CLASSIFICATIONS for m, _ in TABLE_44_COLUMNS]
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


def _lookup(summary: pd.DataFrame) -> dict[tuple, tuple[float, float, int]]:
    keys = config_key_columns + ["table", "classification", "metric"]
    return {tuple(str(v) for v in row[keys]): (row["mean"], row["std"], int(row["n"]))
            for _, row in summary.iterrows()}


def _label_frame(configs: pd.DataFrame, with_variant: bool) -> tuple[pd.DataFrame, pd.DataFrame, list]:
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


def _status_text(row) -> str:
    return "done" if row["status"] == "done" else f"failed: {row['reason'] or 'unknown reason'}"


def _metric_table(name: str, title: str, caption: str, configs: pd.DataFrame,
                  summary: pd.DataFrame, columns: list[tuple[str, str, str, str]],
                  groups: list[tuple[str, int]] | None) -> Table:
    """columns: ``(table, classification, metric, header)``."""
    configs = configs.reset_index(drop=True)
    lookup = _lookup(summary)
    with_variant = bool((configs["variant"].astype(str) != "").any())
    data, text, tex = _label_frame(configs, with_variant)
    n_label = len(text.columns)
    data["status"] = [_status_text(r) for _, r in configs.iterrows()]
    n_seeds, spans = [], {}
    bold = pd.DataFrame(False, index=text.index, columns=list(text.columns))
    means = {}
    for table, classification, metric, header in columns:
        prefix = f"{classification}_{metric}" if groups else metric
        col_mean, col_std, col_text = [], [], []
        for i, cfg in configs.iterrows():
            key = tuple(str(cfg[k]) for k in config_key_columns) + (table, classification, metric)
            if cfg["status"] != "done":
                mean, std, n = math.nan, math.nan, 0
                cell = ""
            elif key not in lookup:
                raise ReportError(f"no metric {metric!r} (table {table}, classification "
                                  f"{classification}) for {config_label(cfg['model'], cfg['segmentation'], cfg['variant'])}; "
                                  f"cells: {', '.join(cfg['cell_ids'])}")
            else:
                mean, std, n = lookup[key]
                cell = format_value(mean, std, n)
            col_mean.append(_round(mean) if math.isfinite(mean) else math.nan)
            col_std.append(_round(std) if n > 1 and math.isfinite(std) else math.nan)
            col_text.append(cell)
        data[f"{prefix}_mean"] = col_mean
        data[f"{prefix}_std"] = col_std
        header_md = f"{header} ({'optimal' if classification == 'optimal' else 'NN'})" if groups else header
        text[header_md] = col_text
        bold[header_md] = _best_mask(col_mean, is_lower_better(metric))
        means[header_md] = col_mean
        tex.append(_tex_escape(header))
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


def _best_mask(values: list[float], lower: bool | None) -> list[bool]:
    finite = [v for v in values if isinstance(v, float) and math.isfinite(v)]
    if lower is None or not finite:
        return [False] * len(values)
    best = min(finite) if lower else max(finite)
    return [isinstance(v, float) and math.isfinite(v) and v == best for v in values]


def _suffix(data: str | None, several: bool) -> str:
    return f"_{_slug(data)}" if several and data is not None else ""


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in str(text))


def table_43(summary: pd.DataFrame, configs: pd.DataFrame, *, data: str | None = None,
             several: bool = False) -> Table:
    """Thesis Table 4.3: NN metrics per configuration (classification "nn")."""
    cols = [("4.3", "nn", m, h) for m, h in TABLE_43_COLUMNS]
    where = f" on {data}" if several else ""
    return _metric_table(
        f"table_4_3{_suffix(data, several)}", f"Table 4.3: network metrics{where}",
        "Network metrics per configuration (cf. thesis Table 4.3): CEL (non-weighted, per "
        "timestep), accuracy, reconstruction MSE, balanced accuracy and macro F1 of the NN "
        "classification on the test split; mean ± sample std over seeds, best per column in bold.",
        configs, summary, cols, None)


def table_44(summary: pd.DataFrame, configs: pd.DataFrame, *, data: str | None = None,
             several: bool = False) -> Table:
    """Thesis Table 4.4: BIP conditioning time and MSE, optimal vs NN classification."""
    cols = [("4.4", c, m, h) for c, _ in TABLE_44_CLASSIFICATIONS for m, h in TABLE_44_COLUMNS]
    groups = [(label, len(TABLE_44_COLUMNS)) for _, label in TABLE_44_CLASSIFICATIONS]
    where = f" on {data}" if several else ""
    return _metric_table(
        f"table_4_4{_suffix(data, several)}", f"Table 4.4: BIP inference{where}",
        "BIP inference per configuration (cf. thesis Table 4.4) with the target (optimal) and the "
        "NN classification: average and p99 conditioning time in seconds, MSE of the controlled "
        "agent (normalised units), coverage (share of steps with an inferred primitive) and RMSE "
        "in cm; mean ± sample std over seeds, best per column in bold.",
        configs, summary, cols, groups)


# --------------------------------------------------------------------------- Table A.1

def _roles(params: Any) -> dict[str, dict[str, Any]]:
    """``{param: v}`` -> ``{"": {...}}``; ``{role: {param: v}}`` kept; dotted keys split."""
    if not isinstance(params, dict):
        return {}
    out: dict[str, dict[str, Any]] = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.setdefault(str(key), {}).update({str(k): v for k, v in value.items()
                                                 if not isinstance(v, dict)})
        elif "." in str(key):
            role, name = str(key).rsplit(".", 1)
            out.setdefault(role, {})[name] = value
        else:
            out.setdefault("", {})[str(key)] = value
    return out


def _params_from_trials(trials: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """Best (lowest value) complete trial per role, as a fallback for record.json best_params."""
    out = {}
    if trials.empty:
        return out
    ok = trials if "state" not in trials else trials[trials["state"].astype(str).str.upper()
                                                     .isin(["COMPLETE", "TRIALSTATE.COMPLETE"])]
    for role, group in ok.dropna(subset=["value"]).groupby("role", sort=True):
        best = group.sort_values(["value", "trial"], kind="stable").iloc[0]
        out[str(role)] = {c[len("param_"):]: best[c] for c in group.columns
                          if c.startswith("param_") and pd.notna(best[c])}
    return out


def _domain_text(spec: Any) -> str:
    """Render one search-space entry like the thesis: ``[0, 10]``, ``{5, ..., 20}``."""
    if isinstance(spec, dict) and "attributes" in spec:  # optuna distribution json
        kind = str(spec.get("name", ""))
        spec = dict(spec["attributes"], type="int" if "Int" in kind else
                    ("categorical" if "Categorical" in kind else "float"))
    if isinstance(spec, dict):
        if "choices" in spec:
            return "{" + ", ".join(_num(c) for c in spec["choices"]) + "}"
        if "low" in spec and "high" in spec:
            low, high = spec["low"], spec["high"]
            if str(spec.get("type", "float")) == "int":
                lo, hi = int(low), int(high)
                inner = ", ".join(str(v) for v in range(lo, hi + 1)) if hi - lo < 4 else f"{lo}, ..., {hi}"
                text = "{" + inner + "}"
            else:
                text = f"[{_num(low)}, {_num(high)}]"
            return text + (" (log)" if spec.get("log") else "")
    if isinstance(spec, (list, tuple)):
        return "{" + ", ".join(_num(c) for c in spec) + "}"
    return str(spec)


def _num(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            return "-"
        if v.is_integer() and abs(v) < 1e6:
            return str(int(v))
        if abs(v) < 10 ** -(DECIMALS - 1):
            return f"{v:.0e}"
        return f"{_round(v):.{DECIMALS}f}".rstrip("0").rstrip(".")
    return str(value)


def _param_value(value: Any) -> str:
    if isinstance(value, (float, np.floating)) and float(value).is_integer() is False:
        return f"{_round(value):.{DECIMALS}f}"
    return _num(value)


def _space_lookup(space: Any, role: str, name: str) -> Any:
    if not isinstance(space, dict):
        return None
    for key in (f"{role}.{name}" if role else None, name):
        if key and key in space and not (isinstance(space[key], dict) and "low" not in space[key]
                                         and "choices" not in space[key] and "attributes" not in space[key]):
            return space[key]
    if role and isinstance(space.get(role), dict):
        return space[role].get(name)
    for value in space.values():  # nested by another role
        if isinstance(value, dict) and name in value and isinstance(value[name], dict):
            return value[name]
    return None


def _order(values: Iterable[str], order: tuple[str, ...]) -> list[str]:
    values = set(values)
    return [v for v in order if v in values] + sorted(v for v in values if v not in order)


def table_a1(records: pd.DataFrame, trials: pd.DataFrame, configs: pd.DataFrame, *,
             data: str | None = None, several: bool = False) -> Table:
    """Thesis Table A.1: the search domain and the chosen hyper-parameters per configuration.

    One row per (configuration, role), one column per hyper-parameter, with a
    first "search domain" row. Parameters come from record.json
    ``best_params`` (flat or ``{role: {...}}``), else from the best trial in
    trials.csv.
    """
    configs = configs.reset_index(drop=True)
    per_config: list[tuple[pd.Series, dict[str, dict[str, list[str]]]]] = []
    domains: dict[str, list[str]] = {}
    names: set[str] = set()
    for _, cfg in configs.iterrows():
        roles: dict[str, dict[str, list[str]]] = {}
        for cid in cfg["cell_ids"]:
            rec = records[records["cell_id"] == cid].iloc[0]
            if rec["status"] != "done":
                continue
            params = _roles(rec["best_params"]) or _params_from_trials(
                trials[trials["cell_id"] == cid] if not trials.empty else trials)
            for role, values in params.items():
                for pname, value in values.items():
                    names.add(pname)
                    shown = roles.setdefault(role, {}).setdefault(pname, [])
                    if _param_value(value) not in shown:
                        shown.append(_param_value(value))
                    dom = _space_lookup(rec["search_space"], role, pname)
                    if dom is None:
                        dom = _space_lookup(((rec["record"] or {}).get("config") or {})
                                            .get("tuning", {}).get("space"), role, pname)
                    if dom is not None:
                        text = _domain_text(dom)
                        if text not in domains.setdefault(pname, []):
                            domains[pname].append(text)
        per_config.append((cfg, roles))
    pnames = _order(names, _PARAM_ORDER)
    with_variant = bool((configs["variant"].astype(str) != "").any())

    rows_data, rows_text, spans = [], [], {}
    domain_row = {p: " / ".join(domains.get(p, [])) or "-" for p in pnames}
    rows_data.append({"model": "search domain", "segmentation": "", **({"variant": ""} if with_variant else {}),
                      "role": "", "status": "", **domain_row})
    rows_text.append(["Search domain", ""] + ([""] if with_variant else []) + [""] + list(domain_row.values()))
    for cfg, roles in per_config:
        label = [model_label(cfg["model"]), segmentation_label(cfg["segmentation"])] + \
                ([str(cfg["variant"])] if with_variant else [])
        base = {"model": str(cfg["model"]), "segmentation": str(cfg["segmentation"]),
                **({"variant": str(cfg["variant"])} if with_variant else {})}
        if cfg["status"] != "done" or not roles:
            note = _status_text(cfg) if cfg["status"] != "done" else "no parameters recorded"
            rows_data.append({**base, "role": "", "status": note, **{p: "" for p in pnames}})
            spans[len(rows_text)] = len(label)
            rows_text.append(label + [note] + [""] * len(pnames))
            continue
        for role in _order(roles, _ROLE_ORDER):
            values = {p: " / ".join(roles[role].get(p, [])) or "-" for p in pnames}
            rows_data.append({**base, "role": role, "status": "done", **values})
            rows_text.append(label + [role or "all"] + list(values.values()))
    label_cols = ["Model", "Segmentation"] + (["Variant"] if with_variant else []) + ["Role"]
    md_cols = label_cols + [f"{_PARAM_LABELS[p][0]} ({p})" if p in _PARAM_LABELS else p for p in pnames]
    text = pd.DataFrame(rows_text, columns=md_cols)
    tex_cols = label_cols + [f"{_PARAM_LABELS[p][1]} ({_tex_escape(p)})" if p in _PARAM_LABELS
                             else _tex_escape(p) for p in pnames]
    bold = pd.DataFrame(False, index=text.index, columns=md_cols)
    where = f" on {data}" if several else ""
    return Table(name=f"table_A_1{_suffix(data, several)}", title=f"Table A.1: hyper-parameters{where}",
                 caption="Hyper-parameters chosen by the random search per configuration and role "
                         "(cf. thesis Table A.1), below their search domains; D_z latent size, λ "
                         "regularisation weight, α learning rate, p_dropout dropout probability.",
                 data=pd.DataFrame(rows_data), text=text, bold=bold, latex_columns=tex_cols,
                 n_label_columns=len(label_cols), spans=spans)


# --------------------------------------------------------------------------- thesis comparison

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
    lookup = _lookup(summary)
    done = configs[configs["status"] == "done"]
    status = {(str(r["model"]), str(r["segmentation"])): _status_text(r) for _, r in configs.iterrows()}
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
                          "ours_mean": _round(mean) if math.isfinite(mean) else math.nan,
                          "ours_std": _round(std) if n > 1 and math.isfinite(std) else math.nan,
                          "n_seeds": n, "difference": _round(diff) if math.isfinite(diff) else math.nan,
                          "status": state, "source": row["source"]})
        ours = format_value(mean, std, n) if n else (state if state != "done" else "-")
        rows_text.append([row["table"], model_label(row["model"]), segmentation_label(row["segmentation"]),
                          "NN" if row["classification"] == "nn" else row["classification"],
                          row["metric"], row["value"], ours,
                          f"{_round(diff):+.{DECIMALS}f}" if math.isfinite(diff) else "-",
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
            state = _status_text(cfg)
            rows_data.append({"table": table, "model": cfg["model"], "segmentation": cfg["segmentation"],
                              "classification": classification, "metric": metric, "thesis": "",
                              "ours_mean": _round(mean) if math.isfinite(mean) else math.nan,
                              "ours_std": _round(std) if n > 1 and math.isfinite(std) else math.nan,
                              "n_seeds": n, "difference": math.nan, "status": state,
                              "source": "not in the thesis"})
            ours = format_value(mean, std, n) if cfg["status"] == "done" else state
            rows_text.append([table, *label, "NN" if classification == "nn" else classification,
                              metric, "-", ours, "-", "not in the thesis"])
    cols = ["Table", "Model", "Segmentation", "Classification", "Metric", "Thesis", "Ours",
            "Ours − thesis", "Source"]
    text = pd.DataFrame(rows_text, columns=cols)
    where = f" on {data}" if several else ""
    return Table(name=f"thesis_comparison{_suffix(data, several)}",
                 title=f"Comparison with the thesis{where}",
                 caption="Our values (mean ± std over seeds) beside the values published in thesis "
                         "Tables 4.3 and 4.4; thesis 'Non-MTL RWAE' is our rwae_cl and CL shares its "
                         "classifier.",
                 data=pd.DataFrame(rows_data), text=text,
                 bold=pd.DataFrame(False, index=text.index, columns=cols),
                 latex_columns=[_tex_escape(c) for c in cols], n_label_columns=5,
                 align=["left"] * 5 + ["right"] * 3 + ["left"])


# --------------------------------------------------------------------------- rendering

_TEX_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}"}
_TEX_UNICODE = {"±": r"$\pm$", "λ": r"$\lambda$", "α": r"$\alpha$", "−": "$-$", "Δ": r"$\Delta$"}


def _tex_escape(text: str) -> str:
    out = "".join(_TEX_ESCAPES.get(c, c) for c in str(text))
    for char, tex in _TEX_UNICODE.items():
        out = out.replace(char, tex)
    return out


def to_markdown(table: Table) -> str:
    rows = []
    for i in range(len(table.text)):
        row = []
        for j, col in enumerate(table.text.columns):
            value = str(table.text.iat[i, j]).replace("|", "\\|")
            row.append(f"**{value}**" if table.bold.iat[i, j] and value not in ("", "-") else value)
        rows.append(row)
    body = tabulate(rows, headers=list(table.text.columns), tablefmt="pipe", disable_numparse=True,
                    colalign=table.alignment())
    return f"**{table.title}.** {table.caption}\n\n{body}\n"


def to_latex(table: Table) -> str:
    ncol = len(table.text.columns)
    spec = "".join("l" if a == "left" else "r" for a in table.alignment())
    lines = [r"% generated by regen-report; needs \usepackage{booktabs}",
             r"\begin{table}[htbp]", r"\centering", r"\small",
             rf"\caption{{{_tex_escape(table.title)}. {_tex_escape(table.caption)}}}",
             rf"\label{{tab:{table.name.replace('_', '-')}}}",
             rf"\begin{{tabular}}{{{spec}}}", r"\toprule"]
    if table.groups:
        cells, rules, start = [""] * table.n_label_columns, [], table.n_label_columns + 1
        for label, width in table.groups:
            cells.append(rf"\multicolumn{{{width}}}{{c}}{{{_tex_escape(label)}}}")
            rules.append(rf"\cmidrule(lr){{{start}-{start + width - 1}}}")
            start += width
        lines.append(" & ".join(cells) + r" \\")
        lines.append("".join(rules))
    lines.append(" & ".join(table.latex_columns) + r" \\")
    lines.append(r"\midrule")
    for i in range(len(table.text)):
        cells = []
        for j in range(ncol):
            value = _tex_escape(str(table.text.iat[i, j]))
            if i in table.spans and j == table.spans[i]:
                cells.append(rf"\multicolumn{{{ncol - j}}}{{l}}{{\emph{{{value}}}}}")
                break
            cells.append(rf"\textbf{{{value}}}" if table.bold.iat[i, j] and value not in ("", "-") else value)
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def to_html(table: Table) -> str:
    head = ""
    if table.groups:
        head += "<tr>" + "<th></th>" * table.n_label_columns + "".join(
            f'<th colspan="{w}">{html.escape(label)}</th>' for label, w in table.groups) + "</tr>"
    head += "<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in table.text.columns) + "</tr>"
    body = []
    for i in range(len(table.text)):
        cells = []
        for j in range(len(table.text.columns)):
            value = html.escape(str(table.text.iat[i, j]))
            if i in table.spans and j == table.spans[i]:
                cells.append(f'<td class="failed" colspan="{len(table.text.columns) - j}">{value}</td>')
                break
            cells.append(f"<td><b>{value}</b></td>" if table.bold.iat[i, j] and value not in ("", "-")
                         else f"<td>{value}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table>\n<thead>{head}</thead>\n<tbody>\n" + "\n".join(body) + "\n</tbody>\n</table>"


def write_text(path: str | Path, text: str) -> Path:
    """Atomic write (never torn), then world-readable like any other report file."""
    path = atomic_write_text(path, text)
    os.chmod(path, 0o644)
    return path


def write_table(table: Table, out_dir: str | Path) -> list[Path]:
    """Write ``<name>.csv``, ``.md`` and ``.tex`` (deterministic bytes); return the paths."""
    out_dir = Path(out_dir)
    csv = table.data.to_csv(index=False, lineterminator="\n", float_format=f"%.{DECIMALS}f")
    return [write_text(out_dir / f"{table.name}.csv", csv),
            write_text(out_dir / f"{table.name}.md", to_markdown(table)),
            write_text(out_dir / f"{table.name}.tex", to_latex(table))]
