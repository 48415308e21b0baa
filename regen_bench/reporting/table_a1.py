"""Thesis Table A.1: the search domains and the hyper-parameters the search chose."""

from __future__ import annotations

import math
from typing import Any, Iterable

import numpy as np
import pandas as pd

from regen_bench.reporting.collect import model_label, segmentation_label
from regen_bench.reporting.render import tex_escape
from regen_bench.reporting.tablebase import DECIMALS, Table, round_value, status_text, table_suffix

__all__ = ["table_a1"]

_PARAM_ORDER = ("latent_dim", "lam", "lambda", "lr", "dropout", "refit_epochs")
_PARAM_LABELS = {"latent_dim": ("D_z", r"$D_z$"), "lam": ("λ", r"$\lambda$"),
                 "lambda": ("λ", r"$\lambda$"), "lr": ("α", r"$\alpha$"),
                 "dropout": ("p_dropout", r"$p_{dropout}$"), "refit_epochs": ("epochs", "epochs")}
_ROLE_ORDER = ("", "mtl", "rwae", "classifier")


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


def _refit_epochs(record: Any, role: str) -> str | None:
    """The epochs the refit of ``role`` trained (record.json ``refit_epochs``, issue 24), e.g. ``"7 (search)"``."""
    per_role = (record or {}).get("refit_epochs") if isinstance(record, dict) else None
    if not isinstance(per_role, dict):
        return None
    info = per_role.get(role) or (per_role.get("mtl") if role == "rwae" else None)
    if not isinstance(info, dict) or info.get("epochs") is None:
        return None
    return f"{int(info['epochs'])} ({info.get('mode', 'search')})"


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
        return f"{round_value(v):.{DECIMALS}f}".rstrip("0").rstrip(".")
    return str(value)


def _param_value(value: Any) -> str:
    if isinstance(value, (float, np.floating)) and float(value).is_integer() is False:
        return f"{round_value(value):.{DECIMALS}f}"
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
                epochs = _refit_epochs(rec["record"], role)
                if epochs is not None:
                    names.add("refit_epochs")
                    shown = roles.setdefault(role, {}).setdefault("refit_epochs", [])
                    if epochs not in shown:
                        shown.append(epochs)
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
            note = status_text(cfg) if cfg["status"] != "done" else "no parameters recorded"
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
    tex_cols = label_cols + [f"{_PARAM_LABELS[p][1]} ({tex_escape(p)})" if p in _PARAM_LABELS
                             else tex_escape(p) for p in pnames]
    bold = pd.DataFrame(False, index=text.index, columns=md_cols)
    where = f" on {data}" if several else ""
    return Table(name=f"table_A_1{table_suffix(data, several)}", title=f"Table A.1: hyper-parameters{where}",
                 caption="Hyper-parameters chosen by the random search per configuration and role "
                         "(cf. thesis Table A.1), below their search domains; D_z latent size, λ "
                         "regularisation weight, α learning rate, p_dropout dropout probability"
                         + ("; epochs: how long the refit trained (tuning.refit_epochs: search = the "
                            "chosen trial's median validation-best epoch, full = every epoch)."
                            if "refit_epochs" in pnames else "."),
                 data=pd.DataFrame(rows_data), text=text, bold=bold, latex_columns=tex_cols,
                 n_label_columns=len(label_cols), spans=spans)

