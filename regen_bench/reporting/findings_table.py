"""Render the findings frame (:func:`~regen_bench.reporting.findings.findings_frame`) as a report table.

``report/tables/findings.{md,csv,tex}``: one row per comparison, findings in thesis order, then
data set and run. ``report/tables/findings_summary.{md,csv,tex}``: one row per run (data set and
BIP setting), one column per finding, each cell the tally of that finding's verdicts in the run.
The CSV keeps every number of the frame (6 significant digits); the display
shows 4 significant digits, the verdict and, in the caption, the findings, the rule and the git
revision(s) of the records.
"""

from __future__ import annotations

import math

import pandas as pd

from regen_bench.reporting.collect import config_label, model_label, segmentation_label
from regen_bench.reporting.findings import FINDINGS, VERDICT_RULE, findings_frame
from regen_bench.reporting.runs import SETTING_DEFAULTS
from regen_bench.reporting.render import tex_escape
from regen_bench.reporting.tablebase import PM, Table

__all__ = ["findings_tables", "findings_table", "findings_summary_table", "quantity_label", "format_quantity",
           "DISPLAY_COLUMNS"]

DISPLAY_COLUMNS = ("Finding", "Data", "Run", "BIP", "A", "A: mean ± std (n)", "B", "B: mean ± std (n)",
                   "A − B", "95 % CI", "p (Holm)", "Unit (n)", "Verdict")
_METRICS = {"bip_mse": "BIP MSE", "bip_time_mean_s": "avg. time [s]", "mse": "reconstruction MSE",
            "accuracy": "accuracy", "hold_mse": "MSE"}
_CLASSIFICATIONS = {"optimal": "optimal", "nn": "NN"}
_LIBRARIES = {"per_class": "gated", "single": "single"}


def _num(x: float) -> str:
    return f"{x:.4g}" if isinstance(x, (int, float)) and math.isfinite(x) else "-"


def quantity_label(row: dict, side: str, *, show_variant: bool = False, dofs: bool = False) -> str:
    """``"CL (Seg): BIP MSE (optimal)"``; a baseline as ``"Hold start pose (baseline) (Seg): MSE"``."""
    get = lambda k: row[f"{side}_{k}"]  # noqa: E731
    metric = _METRICS.get(get("metric"), get("metric"))
    if get("baseline"):
        return f"{model_label(get('baseline'))} ({segmentation_label(get('segmentation'))}): {metric}"
    label = config_label(get("model"), get("segmentation"), get("variant") if show_variant else "")
    text = f"{label}: {metric} ({_CLASSIFICATIONS.get(get('classification'), get('classification'))})"
    if dofs and math.isfinite(get("dofs")):
        text += f", {get('dofs'):g} DOFs"
    return text


def format_quantity(row: dict, side: str) -> str:
    """``"1.475 ± 0.01 (3)"``, ``"1.628 (baseline)"``, ``"0.7721 (1)"``, ``"failed"`` or ``"-"``."""
    mean, std, n = row[f"{side}_mean"], row[f"{side}_std"], row[f"{side}_n"]
    if row[f"{side}_failed"]:
        return "failed"
    if not n:
        return "-"
    if row[f"{side}_baseline"]:
        return f"{_num(mean)} (baseline)"
    return f"{_num(mean)}{PM}{_num(std)} ({n})" if n > 1 else f"{_num(mean)} (1)"


def _ci(row: dict) -> str:
    """``"[-0.12, 0.03]"`` (seed rows: d ± 2 SE), ``"-"`` when not computed."""
    lo, hi = row.get("ci_low", math.nan), row.get("ci_high", math.nan)
    return f"[{_num(lo)}, {_num(hi)}]" if math.isfinite(lo) and math.isfinite(hi) else "-"


def _bip_text(row: dict) -> str:
    """``"ekf, gated, unanchored"``, then the selection and network input where not the thesis's."""
    extra = [f"{row[k]} {k}" for k in ("selection", "input") if row.get(k, SETTING_DEFAULTS[k]) != SETTING_DEFAULTS[k]]
    return ", ".join([row["filter"], _LIBRARIES.get(row["library"], row["library"]), row["anchored"], *extra])


def _text_rows(frame: pd.DataFrame) -> list[list[str]]:
    out = []
    for row in frame.to_dict("records"):
        cross = row["finding"].startswith("6")
        finding = row["finding"]
        out.append([f"{finding}. {FINDINGS[finding][0]}", row["data"], row["run"], _bip_text(row),
                    quantity_label(row, "a", show_variant=cross, dofs=finding == "2"), format_quantity(row, "a"),
                    quantity_label(row, "b", show_variant=cross, dofs=finding == "2"), format_quantity(row, "b"),
                    _num(row["difference"]), _ci(row), _num(row.get("p_holm", math.nan)),
                    f"{row['unit']} ({row['n_units']})", row["verdict"]])
    return out


def _caption(frame: pd.DataFrame, revision: str) -> str:
    claims = " ".join(f"{f}. {claim[0].upper()}{claim[1:]}." for f, (_, claim) in FINDINGS.items())
    missing = [f for f in FINDINGS if frame.empty or not (frame["finding"] == f).any()]
    absent = (f" No rows here for finding(s) {', '.join(missing)}: the records lack the configurations "
              "or variants they compare (not measured)." if missing else "")
    counts = frame["verdict"].value_counts() if not frame.empty else pd.Series(dtype=int)
    tally = ", ".join(f"{counts[v]} {v}" for v in counts.index) if len(counts) else "no comparisons"
    units = frame["unit"].value_counts().to_dict() if not frame.empty and "unit" in frame else {}
    unit_text = (f" Unit of resampling: the test recording ({units.get('recordings', 0)} rows); "
                 f"{units.get('seeds', 0)} rows of records without per-recording values fall back to the "
                 "refit seeds (unit 'seeds', the seed rule, CI column d ± 2 SE, no p)." if units else "")
    return ("Which results of the thesis hold in these records: each row compares quantity A with "
            "quantity B of one run (data set and its BIP setting: filter, gated per-class library or "
            "one single BIP, anchored or not), as mean ± sample std over the refit seeds (number of "
            "seeds in brackets), 4 significant digits; std 0 where the number does not depend on the "
            "refit seed (e.g. CL's optimal-classification BIPs: raw joints, one library), so that any "
            "difference decides." + unit_text + " " + VERDICT_RULE + " Findings: " + claims
            + " Rows of finding 6 appear only where the records hold both variants for the same data, "
            "profile and anchoring (otherwise omitted); a row is omitted where its run lacks one of the "
            f"compared configurations.{absent} Verdicts: {tally}. " + revision).strip()


def findings_table(summary: pd.DataFrame, records: pd.DataFrame, *, revision: str = "",
                   frame: pd.DataFrame | None = None) -> Table:
    """The findings :class:`Table` of the records (``revision``: the sentence naming their git revision;
    ``frame``: their :func:`~regen_bench.reporting.findings.findings_frame` when already computed)."""
    frame = findings_frame(summary, records) if frame is None else frame
    text = pd.DataFrame(_text_rows(frame), columns=list(DISPLAY_COLUMNS))
    data = frame.copy()
    if not data.empty:
        data.insert(1, "claim", [FINDINGS[f][0] for f in data["finding"]])
        for side in ("a", "b"):
            data[f"{side}_label"] = [quantity_label(r, side, show_variant=True) for r in frame.to_dict("records")]
    return Table(name="findings", title="Findings: which thesis results hold", caption=_caption(frame, revision),
                 data=data, text=text, bold=pd.DataFrame(False, index=text.index, columns=text.columns),
                 latex_columns=[tex_escape(c) for c in DISPLAY_COLUMNS], n_label_columns=4,
                 align=["left"] * 8 + ["right", "right", "right", "left", "left"], float_format="%.6g")


#: verdict -> its word in the summary's tallies, in the order the tallies list them
_TALLY_WORDS = {"holds": "holds", "equivalent": "equivalent", "contradicted": "contradicted",
                "inconclusive": "inconclusive",
                "inconclusive (single run)": "single run", "not measured": "not measured"}


def _tally(counts: dict[str, int]) -> str:
    """``"2 holds, 1 inconclusive"`` from ``{verdict: count}`` (in :data:`_TALLY_WORDS` order); ``"-"``
    when every count is 0."""
    return ", ".join(f"{counts[v]} {w}" for v, w in _TALLY_WORDS.items() if counts[v]) or "-"


def findings_summary_table(frame: pd.DataFrame, *, revision: str = "") -> Table:
    """Per run (rows: data, run, BIP setting; per data set the thesis setting first, then runs with
    another network input, the tuned BIP, anchored, the single library, another filter) the tally
    of each finding's verdicts (columns).

    ``frame``: :func:`~regen_bench.reporting.findings.findings_frame`. The CSV has the same rows,
    with one count column per finding and verdict (``<finding>_<verdict>``, e.g. ``1_holds``,
    ``B1_single_run``)."""
    findings = list(FINDINGS)
    headers = ["Data", "Run", "BIP"] + [f"{f}. {FINDINGS[f][0]}" for f in findings]
    counts = [f"{f}_{w.replace(' ', '_')}" for f in findings for w in _TALLY_WORDS.values()]
    rows, numbers = [], []
    if not frame.empty:
        order = frame.assign(_k=[(r["data"], *(r[k] != v for k, v in SETTING_DEFAULTS.items()), r["run"])
                                 for r in frame.to_dict("records")])
        order = order.sort_values("_k", kind="stable")  # per data set: the thesis BIP setting first
        for (data, run), group in order.groupby(["data", "run"], sort=False):
            first = group.iloc[0].to_dict()
            per = {f: {v: int(((group["finding"] == f) & (group["verdict"] == v)).sum()) for v in _TALLY_WORDS}
                   for f in findings}
            rows.append([data, run, _bip_text(first)] + [_tally(per[f]) for f in findings])
            row = {"data": data, "run": run, **{k: first[k] for k in SETTING_DEFAULTS}}
            row.update({f"{f}_{w.replace(' ', '_')}": per[f][v] for f in findings for v, w in _TALLY_WORDS.items()})
            numbers.append(row)
    text = pd.DataFrame(rows, columns=headers)
    data = pd.DataFrame(numbers, columns=["data", "run", *SETTING_DEFAULTS] + counts)
    caption = ("The verdicts of the findings table tallied per run and finding (number of comparisons with "
               "each verdict; '-': the run has none of that finding's comparisons). Same rule and records as "
               "report/tables/findings.md. " + revision).strip()
    return Table(name="findings_summary", title="Findings per run: verdict tallies", caption=caption,
                 data=data, text=text, bold=pd.DataFrame(False, index=text.index, columns=text.columns),
                 latex_columns=[tex_escape(c) for c in headers], n_label_columns=3,
                 align=["left"] * len(headers), float_format="%.6g")


def findings_tables(summary: pd.DataFrame, records: pd.DataFrame, *, revision: str = "") -> list[Table]:
    """The findings table and its per-run summary (:func:`findings_table`, :func:`findings_summary_table`)."""
    frame = findings_frame(summary, records)
    return [findings_table(summary, records, revision=revision, frame=frame),
            findings_summary_table(frame, revision=revision)]
