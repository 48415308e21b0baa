"""Run one cell under its locks and publish its record atomically (no Hydra here).

The steps around a cell's compute: skip a finished record, hold the cell lock
and one machine-wide slot, compute into a temporary folder next to the
record, write ``status.json`` last and swap the folder into place. A cell that
fails is recorded as failed (status + reason) instead of raising, so the rest
of a sweep still runs. The locks are ``flock`` locks (filelock with its
soft-lock fallback off, as in the stage cache): the kernel releases them when
their holder dies, so a crash never leaves a lock that blocks the next run.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import socket
import tempfile
import time
import traceback
from pathlib import Path
from typing import Callable

from regen_bench.tracking.cell_record import base_record, cell_axes
from regen_bench.tracking.records import FORMAT_VERSION, read_status, write_json, write_status

__all__ = ["execute_cell", "cell_slot", "finished_seconds", "publish_record", "remove_leftovers"]

log = logging.getLogger("regen_bench")


@contextlib.contextmanager
def cell_slot(root: Path, n_slots: int):
    """Hold one of ``n_slots`` machine-wide slots (a cap on concurrently computing cells)."""
    from filelock import FileLock, Timeout

    root.mkdir(parents=True, exist_ok=True)
    host = socket.gethostname()
    while True:
        for i in range(max(1, n_slots)):
            lock = FileLock(root / f"{host}-slot{i}.lock", fallback_to_soft=False)
            try:
                lock.acquire(timeout=0)
            except Timeout:
                continue
            try:
                yield i
            finally:
                lock.release()
            return
        time.sleep(0.5)


def finished_seconds(out_dir: Path) -> float | None:
    """Seconds of a finished (done, current format) record in ``out_dir``, else None."""
    path = out_dir / "status.json"
    if not path.is_file():
        return None
    status = json.loads(path.read_text())
    if status.get("status") == "done" and status.get("format_version") == FORMAT_VERSION:
        return float(status.get("seconds", 0.0))
    return None


def publish_record(tmp: Path, out_dir: Path) -> None:
    """Swap the finished temp dir into place (the old record, if any, is removed first)."""
    if out_dir.exists():
        old = out_dir.with_name(f".old-{out_dir.name}-{os.getpid()}")
        os.replace(out_dir, old)
        shutil.rmtree(old, ignore_errors=True)
    os.replace(tmp, out_dir)


def remove_leftovers(out_dir: Path) -> list[Path]:
    """Remove the ``.tmp-<cell>-*`` and ``.old-<cell>-*`` folders an interrupted run left beside ``out_dir``.

    Call it holding the cell lock: then nobody else owns them. A ``.tmp-`` folder
    is a record being written; an ``.old-`` one is a replaced record whose
    removal (:func:`publish_record`) was interrupted.
    """
    stale = []
    for prefix in (f".tmp-{out_dir.name}-", f".old-{out_dir.name}-"):
        # the suffix (mkdtemp's random letters, a pid) has no '-': cell 'a-b' never takes 'a-b-c''s folders
        stale += sorted(p for p in out_dir.parent.glob(prefix + "*") if "-" not in p.name[len(prefix):])
    for path in stale:
        log.info("removing %s left by an interrupted run", path)
        shutil.rmtree(path, ignore_errors=True)
    return stale


def _ensure(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def _compute_into(spec, tmp: Path, job_dir: Path, compute: Callable) -> float:
    """Run ``compute(spec, tmp, job_dir)``; write status.json (done or failed); returns seconds."""
    t0, started = time.perf_counter(), time.time()
    try:
        summary = compute(spec, tmp, job_dir)
        seconds = time.perf_counter() - t0
        write_status(tmp, status="done", reason="", cell=spec.cell, sweep=spec.sweep_name,
                     seconds=seconds, axes=cell_axes(spec), started=started, finished=time.time())
        log.info("cell %s done in %.1f s (%s)", spec.cell, seconds, summary)
    except Exception as exc:  # recorded, not fatal: the sweep goes on
        seconds = time.perf_counter() - t0
        reason = f"{type(exc).__name__}: {exc}"
        log.error("cell %s failed: %s\n%s", spec.cell, reason, traceback.format_exc())
        for p in tmp.iterdir():
            if p.name != "record.json":
                p.unlink()
        write_json(tmp / "record.json", base_record(spec, None))
        write_status(tmp, status="failed", reason=reason, cell=spec.cell, sweep=spec.sweep_name,
                     seconds=seconds, axes=cell_axes(spec), started=started, finished=time.time())
    return seconds


def execute_cell(spec, job_dir: Path, compute: Callable) -> dict:
    """Run (or skip) one cell and publish its record under ``results/<sweep>/<cell>``.

    Returns the cell's status (``status.json``: ``status`` done or failed, ``reason``, ``seconds``...).
    """
    out_dir = Path(spec.results) / spec.sweep_name / spec.cell
    force = bool(spec.extra.get("force", False))
    done = None if force else finished_seconds(out_dir)
    if done is not None:
        log.info("cell %s already done (%s); skipping. To recompute: +force=true (recomputes the record, "
                 "the stage cache still serves valid stages) or a new sweep_name=...", spec.cell,
                 out_dir / "status.json")
        return read_status(out_dir)
    from filelock import FileLock

    cell_lock = FileLock(_ensure(Path(spec.sweeps) / "locks") / f"{spec.sweep_name}--{spec.cell}.lock",
                         fallback_to_soft=False)
    with cell_lock, cell_slot(Path(spec.sweeps) / "slots", spec.extra["max_parallel_cells"]):
        done = None if force else finished_seconds(out_dir)  # another process may have finished it meanwhile
        if done is not None:
            log.info("cell %s was finished by another process; skipping", spec.cell)
            return read_status(out_dir)
        remove_leftovers(out_dir)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{spec.cell}-", dir=_ensure(out_dir.parent)))
        _compute_into(spec, tmp, job_dir, compute)
        publish_record(tmp, out_dir)
    return read_status(out_dir)
