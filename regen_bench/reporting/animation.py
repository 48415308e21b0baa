"""Animated GIF of one test interaction: both skeletons in 3D, recorded vs generated.

Uses matplotlib.animation with PillowWriter (no external encoder). Frames
are subsampled to at most ``max_frames`` and drawn at a small dpi with the
3D axes hidden, which keeps a GIF around a second to render and small.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection  # noqa: E402

__all__ = ["joints", "frame_indices", "animate_example"]


def joints(trajectory: np.ndarray) -> np.ndarray:
    """``(T, 3 J)`` joint triplets -> ``(T, J, 3)``; DOFs beyond the last full triplet are dropped."""
    trajectory = np.asarray(trajectory, dtype=float)
    n = trajectory.shape[1] // 3
    if n == 0:
        raise ValueError(f"need at least 3 DOFs (x, y, z of a joint), got shape {trajectory.shape}")
    return trajectory[:, : 3 * n].reshape(len(trajectory), n, 3)


def frame_indices(n_steps: int, max_frames: int) -> np.ndarray:
    """At most ``max_frames`` evenly spaced step indices, first and last included."""
    if n_steps <= max_frames:
        return np.arange(n_steps)
    return np.unique(np.round(np.linspace(0, n_steps - 1, max_frames)).astype(int))


def _valid_edges(edges, n_joints: int) -> np.ndarray | None:
    if edges is None:
        return None
    edges = np.asarray(edges, dtype=int).reshape(-1, 2)
    edges = edges[(edges >= 0).all(axis=1) & (edges < n_joints).all(axis=1)]
    return edges if len(edges) else None


def animate_example(example: pd.Series, path: str | Path, *, title: str = "",
                    max_frames: int = 40, dpi: int = 60, size: float = 3.4) -> Path:
    """Write a GIF of one example: observed (blue), recorded (grey) and generated (red) controlled agent.

    ``example`` is a row of ``Results.examples`` (``observed``, ``recorded``,
    ``generated`` as ``(T, 3 J)`` metres, optional ``skeleton_edges (E, 2)``
    and ``fps``). Without edges the joints are drawn as points.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    agents = {"observed": joints(example["observed"]), "recorded": joints(example["recorded"]),
              "generated": joints(example["generated"])}
    steps = frame_indices(len(agents["recorded"]), max_frames)
    fps = float(example.get("fps") or 5.0)
    if not math.isfinite(fps) or fps <= 0:
        fps = 5.0
    stride = len(agents["recorded"]) / max(len(steps), 1)
    gif_fps = max(1.0, min(25.0, fps / max(stride, 1.0)))

    allpts = np.concatenate([a[steps].reshape(-1, 3) for a in agents.values()])
    allpts = allpts[np.isfinite(allpts).all(axis=1)]
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3) * 1.05

    fig = plt.figure(figsize=(size, size), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.92), projection="3d")
    ax.set_axis_off()
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.view_init(elev=15, azim=-60)
    ax.set_box_aspect((1, 1, 1), zoom=1.35)
    styles = {"observed": ("tab:blue", "-"), "recorded": ("0.45", "-"), "generated": ("tab:red", "--")}
    artists = {}
    for name, pts in agents.items():
        color, ls = styles[name]
        edges = _valid_edges(example.get("skeleton_edges"), pts.shape[1])
        if edges is not None:
            coll = Line3DCollection(pts[steps[0]][edges], colors=color, linestyles=ls, linewidths=1.2,
                                    label=name)
            ax.add_collection3d(coll, autolim=False)
            artists[name] = ("edges", coll, edges)
        else:
            (line,) = ax.plot(*pts[steps[0]].T, ls="none", marker="o", ms=2, color=color, label=name)
            artists[name] = ("points", line, None)
    for k, name in enumerate(agents):  # coloured words: much cheaper per frame than a legend
        fig.text(0.02, 0.90 - 0.05 * k, name, color=styles[name][0], fontsize=6, va="top")
    text = fig.text(0.02, 0.02, "", fontsize=6)
    if title:
        fig.text(0.5, 0.98, title, fontsize=6, ha="center", va="top")
    labels = np.asarray(example.get("labels", []))

    def update(k: int):
        t = steps[k]
        for name, (kind, artist, edges) in artists.items():
            pts = agents[name][t]
            if kind == "edges":
                artist.set_segments(pts[edges])
            else:
                artist.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        label = f"  {labels[t]}" if t < len(labels) else ""
        text.set_text(f"t = {t / fps:.1f} s{label}")
        return [a[1] for a in artists.values()] + [text]

    anim = FuncAnimation(fig, update, frames=len(steps), blit=False)
    try:
        anim.save(path, writer=PillowWriter(fps=gif_fps), dpi=dpi)
    finally:
        plt.close(fig)
    return path
