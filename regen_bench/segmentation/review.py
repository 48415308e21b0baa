"""The review loop the thesis did by hand (3.2.1): ZCV segments -> label file + one figure per recording.

A person checks the figures, corrects the CSV (move a boundary, relabel,
merge) and reruns with ``segmentation.label_file=labels.csv``. The label
file is at the dataset's *source* rate, as ``read_label_file`` expects.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np

from .labels import write_label_file

__all__ = ["segments_at_source_rate", "write_review", "plot_recording"]

logger = logging.getLogger(__name__)


def segments_at_source_rate(prep, source_lengths, source_fps: float) -> tuple:
    """The prepared segments mapped back to the source rate (per recording, time-ordered)."""
    from regen_bench.data.preprocess import map_segments

    return tuple(map_segments(segs, int(prep.observed[i].shape[0]), int(source_lengths[i]), prep.fps, source_fps)
                 for i, segs in enumerate(prep.segments))


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)) or "recording"


def plot_recording(path, name: str, speed: np.ndarray, band, segments, class_names, fps: float) -> Path:
    """Figure of one recording: relative speed per agent ``(2, T - 1)``, the band, boundaries, labels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 2.8))
    t = np.arange(speed.shape[1]) / fps
    for row, label in zip(speed, ("observed", "controlled")):
        ax.plot(t, row, lw=1.2, label=f"{label} speed")
    if speed.shape[0] == 2:
        ax.plot(t, speed.mean(axis=0), lw=0.8, color="k", alpha=0.6, label="mean")
    ax.axhspan(0.0, band[0], color="0.85", label=f"band (< {band[0]:g}, leave > {band[1]:g})")
    ax.axhline(band[1], color="0.6", lw=0.8, ls="--")
    top = float(np.nanmax(speed)) if speed.size else 1.0
    colors = plt.get_cmap("tab10")
    for s in segments:
        ax.axvline(s.start / fps, color="r", lw=1.0)
        ax.text((s.start + s.stop) / 2 / fps, top * 1.02, class_names[s.label] + ("" if s.complete else "*"),
                ha="center", va="bottom", fontsize=8, color=colors(s.label % 10))
    ax.set(xlabel="time [s]", ylabel="speed / recording scale", title=name)
    ax.set_ylim(0, top * 1.15 + 1e-9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_review(prep, source_lengths, source_fps: float, out_csv, figures_dir=None) -> dict:
    """Write the label file (source rate) and, with ``figures_dir``, one PNG per recording.

    prep: a ``PreparedData`` with segments (Seg/SegW setting). Returns
    ``{"labels": path, "figures": n, "segmentation": prep.segmentation}``.
    """
    from .motion import segment_by_motion

    if prep.setting == "noseg":
        raise ValueError("setting: the review needs segments; use a seg or segw setting, not noseg")
    segs = segments_at_source_rate(prep, source_lengths, source_fps)
    path = write_label_file(out_csv, prep.recording_names, segs, prep.class_names, prep.class_cyclic)
    n_fig = 0
    if figures_dir is not None:
        out = Path(figures_dir)
        out.mkdir(parents=True, exist_ok=True)
        for i, name in enumerate(prep.recording_names):
            m = segment_by_motion(prep.raw_observed[i], prep.raw_controlled[i])
            plot_recording(out / f"{i:04d}_{_safe(name)}.png", name, m.speed, m.band, prep.segments[i],
                           prep.class_names, prep.fps)
            n_fig += 1
    logger.info("wrote %s and %d figures", path, n_fig)
    return {"labels": str(path), "figures": n_fig, "segmentation": prep.segmentation}
