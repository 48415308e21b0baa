"""Readers of a cell's files for the report: CSVs, the examples archive, benchmark tables.

Each raises :class:`~regen_bench.reporting.collect.ReportError` naming the
file when it is malformed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["ReportError", "read_csv", "read_examples", "read_bench"]


class ReportError(ValueError):
    """The results cannot be turned into a report; the message names the file."""


def _concat(frames: list[pd.DataFrame], columns: list[str]) -> pd.DataFrame:
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame(columns=columns)
    return pd.concat(frames, ignore_index=True, sort=False)


def read_csv(path: Path, required: list[str] | None = None) -> pd.DataFrame:
    try:
        frame = pd.read_csv(path, keep_default_na=True)
    except pd.errors.EmptyDataError:
        return pd.DataFrame(columns=required or [])
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ReportError(f"{path}: not a readable CSV ({exc})") from None
    if required:
        missing = [c for c in required if c not in frame.columns]
        if missing:
            raise ReportError(f"{path}: missing column(s) {missing}; found {list(frame.columns)}")
    return frame


def read_examples(path: Path, cell_id: str) -> list[dict]:
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: not a readable examples archive ({exc})") from None
    if "names" not in arrays or "classes" not in arrays:
        raise ReportError(f"{path}: missing key 'names' or 'classes'; found {sorted(arrays)}")
    fps = float(arrays["fps"]) if "fps" in arrays else np.nan
    common = {
        "fps": fps,
        "dof_names_observed": [str(s) for s in arrays.get("dof_names_observed", [])] or None,
        "dof_names_controlled": [str(s) for s in arrays.get("dof_names_controlled", [])] or None,
        "skeleton_edges": arrays.get("skeleton_edges"),
    }
    rows = []
    for i, (name, cls) in enumerate(zip(arrays["names"], arrays["classes"])):
        try:
            rows.append(dict(cell_id=cell_id, index=i, name=str(name), **{"class": str(cls)},
                             observed=arrays[f"observed_{i}"], recorded=arrays[f"recorded_{i}"],
                             generated=arrays[f"generated_{i}"],
                             labels=arrays.get(f"labels_{i}", np.array([], dtype=str)), **common))
        except KeyError as exc:
            raise ReportError(f"{path}: example {i} lacks array {exc.args[0]!r}") from None
    return rows


def read_bench(dirs: list[Path]) -> pd.DataFrame:
    frames = []
    for root in dirs:
        for path in sorted(root.rglob("bip*.csv")):
            if path.parent.name != "bench":
                continue
            frame = read_csv(path)
            if not frame.empty:
                frames.append(frame.assign(source=str(path)))
    return _concat(frames, ["source"])
