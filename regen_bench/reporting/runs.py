"""Which run a record belongs to: its variant label, its BIP and network setting, its partners.

Pure functions over records (``record.json`` dicts) and the per-run frame of
:func:`run_settings`. A *run* is the set of cells of one data set with one ``variant`` label (the
rows of Tables 4.3/4.4); its *setting* is what the findings compare like with like on: the BIP
filter, library, anchoring and basis/noise selection, the network input and the profile.

- :func:`variant_label`: ``""`` for the thesis setting, else e.g. ``"bip=anchored"``,
  ``"filter=enkf"``, ``"library=single"``, ``"bip=tuned"`` (``bip.selection: cv``),
  ``"input=displacement"`` (``model.input``), ``"generator=promp"``.
- :func:`record_setting`: the setting of one record (older records: the thesis defaults).
- :func:`run_settings`: one row per run.
- :func:`partners`: the runs a run is compared with (same data, profile, anchoring, selection and
  input unless asked otherwise).
"""

from __future__ import annotations

import pandas as pd

__all__ = ["SETTING_DEFAULTS", "variant_label", "record_setting", "run_settings", "partners"]

#: the thesis value of every setting a run is told apart by (``profile`` has none)
SETTING_DEFAULTS = {"filter": "ekf", "library": "per_class", "anchored": "unanchored",
                    "selection": "intprim", "input": "absolute"}
_RUN_COLUMNS = ["data", "variant", "run", "sweeps", "profile", *SETTING_DEFAULTS]


def _sections(record: dict) -> tuple[dict, dict, dict]:
    """``(axes, bip config, model config)`` of a record, ``{}`` where absent."""
    record = record if isinstance(record, dict) else {}
    axes, cfg = record.get("axes") or {}, record.get("config") or {}
    bip = cfg.get("bip") if isinstance(cfg.get("bip"), dict) else {}
    model = cfg.get("model") if isinstance(cfg.get("model"), dict) else {}
    return axes, bip, model


def variant_label(record: dict) -> str:
    """The record's non-thesis settings, space-separated (``""``: the thesis setting)."""
    axes, bip, model = _sections(record)
    if axes.get("generator") not in (None, "bip"):  # another generator: the BIP settings do not apply
        return f"generator={axes['generator']}"
    parts = ["bip=anchored"] if bip.get("anchor") else []
    parts += [f"{k}={axes[k]}" for k in ("filter", "library") if axes.get(k) not in (None, SETTING_DEFAULTS[k])]
    parts += ["bip=tuned"] if bip.get("selection") == "cv" else \
        [f"bip.selection={bip['selection']}"] if bip.get("selection") not in (None, "intprim") else []
    parts += [f"input={model['input']}"] if model.get("input") not in (None, "absolute") else []
    return " ".join(parts)


def record_setting(record: dict) -> dict[str, str]:
    """filter, library, anchored, selection, input and profile of one record."""
    axes, bip, model = _sections(record)
    profile = (record.get("config") or {}).get("profile") if isinstance(record, dict) else None
    profile = profile.get("name") if isinstance(profile, dict) else profile
    return {"filter": str(axes.get("filter") or bip.get("filter") or "ekf"),
            "library": str(axes.get("library") or bip.get("library") or "per_class"),
            "anchored": "anchored" if bip.get("anchor") else "unanchored",
            "selection": str(bip.get("selection") or "intprim"),
            "input": str(model.get("input") or "absolute"),
            "profile": str(profile or "unknown")}


def run_settings(records: pd.DataFrame) -> pd.DataFrame:
    """One row per run (``data``, ``variant``): ``run`` label, ``sweeps``, ``profile`` and the
    setting columns of :data:`SETTING_DEFAULTS` (cells of one run that disagree: their values
    joined by "/")."""
    rows = []
    for (data, variant), group in records.groupby(["data", "variant"], sort=True):
        settings = [record_setting(r) for r in group["record"]] if "record" in group else [{}]
        row = {"data": str(data), "variant": str(variant),
               "sweeps": ", ".join(sorted(group["sweep"].astype(str).unique()))}
        for key in ("profile", *SETTING_DEFAULTS):
            row[key] = "/".join(sorted({s.get(key, SETTING_DEFAULTS.get(key, "unknown")) for s in settings}))
        row["run"] = row["variant"] or row["sweeps"]
        rows.append(row)
    return pd.DataFrame(rows, columns=_RUN_COLUMNS)


def partners(runs: pd.DataFrame, run: dict, **want) -> list[dict]:
    """The other runs of ``run``'s data and profile whose settings equal ``want`` and, for each
    setting ``want`` does not name among anchoring, selection and input, ``run``'s own."""
    same = runs[(runs["data"] == run["data"]) & (runs["profile"] == run["profile"])]
    for key in ("anchored", "selection", "input"):
        if key not in want:
            same = same[same[key] == run[key]]
    for key, value in want.items():
        same = same[same[key] == value]
    return [r for r in same.to_dict("records") if r["variant"] != run["variant"]]
