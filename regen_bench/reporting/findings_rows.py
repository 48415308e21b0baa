"""The per-recording part of the findings table (:mod:`regen_bench.reporting.findings`).

A comparison's quantities (``findings.Quantity``: data, variant, model, segmentation, table,
classification, metric, baseline) are looked up in the records' ``per_recording.csv`` rows;
:func:`recording_stats` pairs them by test recording
(:func:`~regen_bench.reporting.statistics.compare_paired`), :func:`decide_rows` adjusts the
table's p-values (Holm) and gives each row its verdict.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

__all__ = ["load_per_recording", "recording_stats", "decide_rows"]


def load_per_recording(records: pd.DataFrame) -> pd.DataFrame:
    """Every done cell's per_recording.csv (``cell_dir`` of ``records``), tagged with ``data,
    variant, model, segmentation`` of its configuration; empty where no cell has one."""
    from regen_bench.evaluation.recording_metrics import PER_RECORDING_COLUMNS

    tags = ["data", "variant", "model", "segmentation"]
    frames = []
    for row in records.to_dict("records"):
        path = Path(str(row.get("cell_dir") or "")) / "per_recording.csv"
        if row.get("status") == "done" and row.get("cell_dir") and path.is_file():
            frames.append(pd.read_csv(path).assign(**{k: str(row[k]) for k in tags}))
    return (pd.concat(frames, ignore_index=True) if frames
            else pd.DataFrame(columns=PER_RECORDING_COLUMNS + tags))


#: per-recording metric names a baseline's quantity may be recorded under (first found wins)
_RECORDING_METRICS = {"hold_mse": ("bip_mse", "hold_mse", "mse")}


def _recording_values(values: dict, data: str, q) -> pd.DataFrame | None:
    """The per-recording rows of a quantity (None: none recorded)."""
    group = values.get((str(data), q.variant, q.model, q.segmentation))
    if group is None:
        return None
    cls = q.baseline or q.classification
    for metric in (_RECORDING_METRICS.get(q.metric, ()) if q.baseline else ()) or (q.metric,):
        rows = group[(group["classification"] == cls) & (group["metric"] == metric)]
        if len(rows):
            return rows
    return None


def recording_stats(values: dict, data: str, c, margin: float) -> dict | None:
    """Paired per-recording statistics of a comparison (None: a side has no per-recording values).
    Finding 4: the closest of ``others`` (IUT: its difference, CI and the largest p)."""
    from regen_bench.reporting.statistics import compare_paired

    a = _recording_values(values, data, c.a)
    if a is None:
        return None
    results = []
    for b_q in c.others or (c.b,):
        b = _recording_values(values, data, b_q)
        if b is None:
            return None
        res = compare_paired(a, b, margin=margin if c.expected == 0 else None)
        if res["n"] < 2:
            return None
        results.append((b_q, res))
    if c.others:
        closest_q, closest = min(results, key=lambda r: r[1]["difference"] * c.expected)
        return {**closest, "b_quantity": closest_q, "p": max(r["p"] for _, r in results),
                "differences": [r["difference"] for _, r in results], "ps": [r["p"] for _, r in results]}
    return {**results[0][1], "b_quantity": c.b}


def decide_rows(rows: list[dict]) -> None:
    """Holm over the rows' p (per-recording rows; the seed rows have none) and their verdicts."""
    from regen_bench.reporting.statistics import decide_all_better, decide_difference, decide_equivalence, holm

    adjusted = holm([r["p"] for r in rows]) if rows else []
    for r, p_adj in zip(rows, adjusted):
        r["p_holm"] = float(p_adj)
        rec = r.pop("_rec", None)
        expected = r.pop("_expected", None)
        if rec is None:
            continue
        if expected == 0:
            r["verdict"] = decide_equivalence(p_adj, (r["ci_low"], r["ci_high"]), r["margin"])
        elif "differences" in rec:
            r["verdict"] = decide_all_better(rec["differences"], rec["ps"], expected, p_adj)
        else:
            r["verdict"] = decide_difference(r["difference"], p_adj, expected)
