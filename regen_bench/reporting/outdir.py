"""The report folder regen-report owns: a marker file proves ownership, stale files go.

A folder regen-report writes holds a marker file ``.regen-report``. Before a
build, :func:`claim_out_dir` refuses a non-empty folder without the marker
(regen-report never deletes what it did not write); after a build,
:func:`remove_stale_files` deletes every file of the owned folder that this
build did not write, so a report never mixes runs.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Iterable, Sequence

__all__ = ["MARKER", "OutDirError", "default_out_dir", "claim_out_dir", "remove_stale_files"]

log = logging.getLogger("regen_bench.reporting")

MARKER = ".regen-report"


class OutDirError(ValueError):
    """The output folder is not one regen-report may write into."""


def default_out_dir(dirs: Sequence[str | os.PathLike], base: str | os.PathLike = "sweeps/report") -> Path:
    """``sweeps/report/<names of the results folders>`` (git-ignored), e.g. ``sweeps/report/synthetic-quick``."""
    names = [Path(d).resolve().name or "results" for d in dirs] or ["results"]
    return Path(base) / "+".join(names)


def claim_out_dir(out: str | os.PathLike) -> Path:
    """Create ``out`` (or accept it when empty or marked as a report folder) and mark it.

    Raises :class:`OutDirError` when ``out`` is a file, or a non-empty folder
    without the marker.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutDirError(f"--out {out}: is a file; expected a folder for the report")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise OutDirError(f"--out {out}: a non-empty folder that regen-report did not write (no {MARKER} "
                          "marker); choose another --out or an empty folder, regen-report never "
                          "deletes files it does not own")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("This folder is written by regen-report; files it did not write are "
                              "removed on the next build.\n")
    return out


def remove_stale_files(out: str | os.PathLike, written: Iterable[str | os.PathLike]) -> list[Path]:
    """Delete the files under the owned folder ``out`` that are not in ``written``; returns them.

    Emptied sub-folders go too; a sub-folder with a marker of its own is another report's (e.g.
    ``report/methods``) and is left alone. Does nothing (returns ``[]``) without the marker.
    """
    out = Path(out)
    if not (out / MARKER).is_file():
        return []
    keep = {os.path.abspath(p) for p in written} | {os.path.abspath(out / MARKER)}
    nested = [p.parent for p in out.rglob(MARKER) if p.parent != out]
    removed = []
    for path in sorted(out.rglob("*")):
        if any(n in path.parents for n in nested):
            continue
        if (path.is_file() or path.is_symlink()) and os.path.abspath(path) not in keep:
            path.unlink()
            removed.append(path)
    for folder in sorted((p for p in out.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        if not any(folder.iterdir()):
            folder.rmdir()
    if removed:
        log.info("report: removed %d stale file(s) under %s", len(removed), out)
    return removed
