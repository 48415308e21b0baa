"""Reading a cell's ``examples.npz`` (one test interaction per class) into report rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["read_examples"]


def read_examples(path: Path, cell_id: str) -> list[dict]:
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError) as exc:
        raise _error(f"{path}: not a readable examples archive ({exc})") from None
    if "names" not in arrays or "classes" not in arrays:
        raise _error(f"{path}: missing key 'names' or 'classes'; found {sorted(arrays)}")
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
            raise _error(f"{path}: example {i} lacks array {exc.args[0]!r}") from None
    return rows


def _error(message: str):
    from regen_bench.reporting.collect import ReportError

    return ReportError(message)
