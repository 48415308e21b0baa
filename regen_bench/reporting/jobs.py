"""The report's figure jobs: a process pool (or none) and the example / animation renderers it runs."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

__all__ = ["Done", "make_pool", "submit_job", "render_examples", "render_gif"]


class Done:
    """A finished job when no pool is used (same ``result()`` as a Future)."""

    def __init__(self, value):
        self._value = value

    def result(self):
        return self._value


def make_pool(jobs: int | None):
    """A fork-based process pool of ``jobs`` workers (None: min(2, cores)); None for one job."""
    if jobs is None:
        jobs = min(2, os.cpu_count() or 1)
    if jobs <= 1:
        return None
    try:
        ctx = multiprocessing.get_context("fork")  # workers inherit the imported modules
    except ValueError:
        return None
    return ProcessPoolExecutor(max_workers=jobs, mp_context=ctx)


def submit_job(pool, fn, *args):
    """``fn(*args)`` on the pool, or at once without one; either way an object with ``result()``."""
    return pool.submit(fn, *args) if pool is not None else Done(fn(*args))


def render_examples(ex: pd.DataFrame, label: str, figures_dir: Path, stem: str) -> list[Path]:
    from regen_bench.reporting import figures as F

    with F.figure_style():
        fig = F.examples_figure(ex, label)
        return F.save_figure(fig, figures_dir, stem) if fig is not None else []


def render_gif(example: pd.Series, path: Path, title: str, max_frames: int) -> Path:
    from regen_bench.reporting.animation import animate_example

    return animate_example(example, path, title=title, max_frames=max_frames)
