"""Figures of the report (PNG + PDF), each plot a function of a DataFrame and an Axes.

Figure 4.7 (confusion matrices), Figure 4.2 (class distributions), Figure 3.2
(zero-velocity segmentation of one DOF), training curves, BIP conditioning
time against the number of DOFs, and example trajectories. Grids take their
rows and columns from the data, so a new model or segmentation adds a panel.
"""

from __future__ import annotations

import logging
import math
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from regen_bench.reporting.collect import (MODEL_ORDER, SEGMENTATION_ORDER, Results,  # noqa: E402
                                           config_label)

__all__ = ["figure_style", "save_figure", "confusion_frame", "plot_confusion", "confusion_grid",
           "plot_class_distribution", "class_distribution_figure", "plot_zcv", "zcv_figure",
           "plot_history", "history_figure", "bip_time_points", "plot_bip_time", "bip_time_figure",
           "plot_example", "examples_figure", "pick_dofs", "class_order"]

log = logging.getLogger(__name__)

DPI = 100
_RC = {"svg.hashsalt": "regen-report", "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8,
       "xtick.labelsize": 7, "ytick.labelsize": 7, "legend.fontsize": 7, "figure.dpi": DPI,
       "savefig.dpi": DPI, "pdf.compression": 6, "path.simplify": True}
_METADATA = {"png": {"Software": None}, "pdf": {"CreationDate": None, "ModDate": None,
                                                "Producer": None, "Creator": None}}


@contextmanager
def _drawing_only(ax: plt.Axes):
    """Hide the figure's other axes (and its layout engine) while seaborn force-draws the figure."""
    fig = ax.figure
    others = [a for a in fig.axes if a is not ax and a.get_visible()]
    engine = fig.get_layout_engine()
    for a in others:
        a.set_visible(False)
    if engine is not None:
        fig.set_layout_engine("none")
    try:
        yield
    finally:
        for a in others:
            a.set_visible(True)
        if engine is not None:
            fig.set_layout_engine(engine)


@contextmanager
def figure_style():
    """Matplotlib settings for every report figure (small fonts, no timestamps)."""
    with plt.rc_context(_RC):
        yield


def save_figure(fig: plt.Figure, out_dir: str | Path, stem: str,
                formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``<stem>.<fmt>`` (no creation dates), close it, return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = out_dir / f"{stem}.{fmt}"
        fig.savefig(path, format=fmt, metadata=_METADATA.get(fmt))
        paths.append(path)
    plt.close(fig)
    return paths


def subplots(nrows: int, ncols: int, panel_w: float, panel_h: float, *, left: float = 0.6,
             right: float = 0.15, bottom: float = 0.5, top: float = 0.35, wgap: float = 0.55,
             hgap: float = 0.55, **kwargs):
    """A grid of fixed-size panels with margins in inches (no layout engine: cheap to draw)."""
    width = left + right + ncols * panel_w + (ncols - 1) * wgap
    height = bottom + top + nrows * panel_h + (nrows - 1) * hgap
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, **kwargs)
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, wspace=wgap / panel_w, hspace=hgap / panel_h)
    return fig, axes


def _order_names(values: Iterable[str], order: tuple[str, ...]) -> list[str]:
    values = list(dict.fromkeys(str(v) for v in values))
    return [v for v in order if v in values] + sorted(v for v in values if v not in order)


# --------------------------------------------------------------------------- Figure 4.7

def class_order(frame: pd.DataFrame, class_names: Sequence[str] | None) -> list[str]:
    """Class names in record order, then any others in order of appearance."""
    seen = list(dict.fromkeys(list(frame["true"].astype(str)) + list(frame["pred"].astype(str))))
    names = [str(c) for c in (class_names or [])]
    return names + [c for c in seen if c not in names]


def confusion_frame(confusion: pd.DataFrame) -> pd.DataFrame:
    """Mean over seeds of row-normalised matrices, renormalised: ``true, pred, value`` rows sum to 1.

    A true class without test support (its row all 0) gets NaN: "n/a", not a row of zeros.
    """
    frame = confusion.copy()
    frame["true"] = frame["true"].astype(str)
    frame["pred"] = frame["pred"].astype(str)
    mean = frame.groupby(["true", "pred"], sort=False)["value"].mean().reset_index()
    totals = mean.groupby("true", sort=False)["value"].transform("sum")
    mean["value"] = np.where(totals > 0, mean["value"] / totals.where(totals > 0, 1.0), np.nan)
    return mean


def plot_confusion(ax: plt.Axes, frame: pd.DataFrame, classes: Sequence[str], *,
                   title: str | None = None, annot: bool = True, cbar: bool = False) -> plt.Axes:
    """Row-normalised confusion matrix (rows: true, columns: predicted) as a seaborn heatmap."""
    import seaborn as sns

    matrix = (frame.pivot_table(index="true", columns="pred", values="value", aggfunc="mean", dropna=False)
              .reindex(index=list(classes), columns=list(classes)))
    seen = set(frame.loc[frame["value"].notna(), "true"].astype(str))
    unsupported = [c for c in matrix.index if c not in seen]  # no test step of this class
    matrix = matrix.fillna(0.0)
    matrix.loc[unsupported] = np.nan
    labels = matrix.map(lambda v: "n/a" if not np.isfinite(v) else f"{v:.2f}")
    with _drawing_only(ax):  # seaborn draws the whole figure once per heatmap
        ax.set_facecolor("#eeeeee")  # rows without support: grey, annotated n/a
        sns.heatmap(matrix, ax=ax, vmin=0.0, vmax=1.0, cmap="Blues", square=True, cbar=cbar,
                    annot=labels if annot else False, fmt="", annot_kws={"fontsize": 5 if len(classes) > 5 else 6},
                    linewidths=0.3, linecolor="white", xticklabels=classes, yticklabels=classes)
        if annot:
            for i, c in enumerate(matrix.index):
                if c in unsupported:
                    for j in range(len(classes)):
                        ax.text(j + 0.5, i + 0.5, "n/a", ha="center", va="center", color="0.4",
                                fontsize=5 if len(classes) > 5 else 6)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.tick_params(axis="x", labelrotation=90)
    ax.tick_params(axis="y", labelrotation=0)
    if title:
        ax.set_title(title)
    return ax


def _grid_axes(configs: pd.DataFrame):
    rows = _order_names((f"{m}\0{v}" for m, v in zip(configs["model"], configs["variant"])), ())
    models = _order_names(configs["model"], MODEL_ORDER)
    rows = sorted(rows, key=lambda r: (models.index(r.split("\0")[0]), r.split("\0")[1]))
    cols = _order_names(configs["segmentation"], SEGMENTATION_ORDER)
    return rows, cols


def confusion_grid(results: Results, data: str) -> plt.Figure | None:
    """Figure 4.7: one confusion matrix per configuration, rows = model, columns = segmentation."""
    configs = results.configurations(data)
    if configs.empty:
        return None
    rows, cols = _grid_axes(configs)
    fig, axes = subplots(len(rows), len(cols), 1.9, 1.9, left=0.9, bottom=0.9, wgap=0.95,
                         hgap=1.2, top=0.3)
    for i, row in enumerate(rows):
        model, variant = row.split("\0")
        for j, seg in enumerate(cols):
            ax = axes[i, j]
            match = configs[(configs["model"] == model) & (configs["variant"] == variant)
                            & (configs["segmentation"] == seg)]
            title = config_label(model, seg, variant)
            if match.empty:
                ax.set_axis_off()
                continue
            cfg = match.iloc[0]
            cm = results.confusion[results.confusion["cell_id"].isin(cfg["cell_ids"])]
            if cfg["status"] != "done" or cm.empty:
                note = f"failed: {cfg['reason']}" if cfg["status"] != "done" else "no confusion.csv"
                ax.text(0.5, 0.5, "\n".join(_wrap(note, 32)), ha="center", va="center",
                        transform=ax.transAxes, color="#a00", fontsize=7)
                ax.set_title(title)
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            names = _class_names(results, cfg["cell_ids"])
            frame = confusion_frame(cm)
            plot_confusion(ax, frame, class_order(frame, names), title=title)
    return fig


def _wrap(text: str, width: int) -> list[str]:
    words, lines, line = str(text).split(), [], ""
    for w in words:
        if len(line) + len(w) + 1 > width and line:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    return lines + ([line] if line else [])


def _class_names(results: Results, cell_ids: Sequence[str]) -> list[str] | None:
    rec = results.records[results.records["cell_id"].isin(cell_ids)]
    for names in rec["class_names"]:
        if names:
            return list(names)
    return None


# --------------------------------------------------------------------------- Figure 4.2

def plot_class_distribution(ax: plt.Axes, frame: pd.DataFrame, *, title: str | None = None) -> plt.Axes:
    """Bar chart of timesteps per class (``class, timesteps`` rows of one level)."""
    classes = list(dict.fromkeys(frame["class"].astype(str)))
    values = frame.groupby(frame["class"].astype(str), sort=False)["timesteps"].sum().reindex(classes)
    share = values / values.sum() if values.sum() > 0 else values * 0
    bars = ax.bar(range(len(classes)), values.values, color=plt.cm.tab10(np.arange(len(classes)) % 10))
    for bar, s in zip(bars, share.values):
        ax.annotate(f"{100 * s:.0f}%", (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                    ha="center", va="bottom", fontsize=6)
    ax.set_xticks(range(len(classes)), classes, rotation=30, ha="right")
    ax.margins(y=0.12)
    ax.set_ylabel("timesteps")
    if title:
        ax.set_title(title)
    return ax


def class_distribution_figure(results: Results, data: str) -> plt.Figure | None:
    """Figure 4.2: interactions (first row) and segments (second row) in timesteps."""
    dist = results.class_distribution[results.class_distribution["data"] == data]
    if dist.empty:
        return None
    levels = _order_names(dist["level"], ("interaction", "segment"))
    fig, axes = subplots(len(levels), 1, 4.6, 1.6, left=0.7, bottom=0.75, hgap=1.0)
    for ax, level in zip(axes[:, 0], levels):
        rows = dist[dist["level"] == level]
        first = sorted(rows["cell_id"].unique())[0]  # the dataset is shared: one cell suffices
        plot_class_distribution(ax, rows[rows["cell_id"] == first], title=f"{level} classes")
    return fig


# --------------------------------------------------------------------------- Figure 3.2

def plot_zcv(ax_position: plt.Axes, ax_velocity: plt.Axes, frame: pd.DataFrame) -> None:
    """Position with the enter/exit markers above, velocity with the ±threshold band below."""
    t = frame["t"].to_numpy(float)
    pos = frame["position"].to_numpy(float)
    vel = frame["velocity"].to_numpy(float)
    thr = np.abs(frame["threshold"].to_numpy(float))
    ax_position.plot(t, pos, color="tab:blue", lw=1.2, label="position")
    ax_velocity.plot(t, vel, color="tab:red", lw=1.2, label="velocity")
    ax_velocity.fill_between(t, -thr, thr, color="0.85", label="±threshold", zorder=0)
    ax_velocity.axhline(0.0, color="0.5", lw=0.5)
    events = frame["event"].astype(object) if "event" in frame else pd.Series([None] * len(frame))
    marks = events.notna() & (events.astype(str).str.strip() != "") & (events.astype(str) != "nan")
    styles = {"enter": ("v", "tab:green"), "exit": ("^", "tab:purple")}
    for kind in _order_names(events[marks].astype(str), ("enter", "exit")):
        sel = (events.astype(str) == kind).to_numpy() & marks.to_numpy()
        marker, color = styles.get(kind, ("o", "k"))
        ax_position.scatter(t[sel], pos[sel], marker=marker, color=color, s=18, zorder=3, label=kind)
        ax_velocity.scatter(t[sel], vel[sel], marker=marker, color=color, s=18, zorder=3, label=kind)
        for x in t[sel]:
            ax_position.axvline(x, color=color, lw=0.4, alpha=0.5)
            ax_velocity.axvline(x, color=color, lw=0.4, alpha=0.5)
    ax_position.set_ylabel("position")
    ax_velocity.set_ylabel("velocity")
    ax_velocity.set_xlabel("time [s]" if "t" in frame else "step")
    ax_position.legend(loc="upper right", ncol=3)
    ax_velocity.legend(loc="upper right", ncol=4)


def zcv_figure(results: Results, data: str) -> plt.Figure | None:
    zcv = results.zcv[results.zcv["data"] == data]
    if zcv.empty:
        return None
    first = sorted(zcv["cell_id"].unique())[0]
    fig, axes = subplots(2, 1, 5.4, 1.5, left=0.7, hgap=0.15, sharex=True)
    plot_zcv(axes[0, 0], axes[1, 0], zcv[zcv["cell_id"] == first])
    axes[0, 0].set_xlabel("")
    return fig


# --------------------------------------------------------------------------- training curves

def plot_history(ax: plt.Axes, frame: pd.DataFrame, *, title: str | None = None) -> plt.Axes:
    """Loss per epoch for each split (mean over seeds, band = min..max)."""
    colors = {"train": "tab:blue", "val": "tab:orange"}
    for k, split in enumerate(_order_names(frame["split"], ("train", "val"))):
        rows = frame[frame["split"].astype(str) == split]
        g = rows.groupby("epoch")["loss"]
        mean, lo, hi = g.mean(), g.min(), g.max()
        color = colors.get(split, plt.cm.tab10(k % 10))
        ax.plot(mean.index, mean.values, color=color, lw=1.0, label=split)
        if rows["seed"].nunique() > 1:
            ax.fill_between(mean.index, lo.values, hi.values, color=color, alpha=0.2, lw=0)
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    if (frame["loss"] > 0).all():
        ax.set_yscale("log")
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.legend(loc="upper right")
    if title:
        ax.set_title(title)
    return ax


def history_figure(results: Results, data: str) -> plt.Figure | None:
    """Training curves: one panel per configuration and role."""
    hist = results.history[results.history["data"] == data]
    if "stage" in hist.columns:  # the refits' curves (the search's: figures_learning)
        hist = hist[hist["stage"].fillna("refit").astype(str) == "refit"]
    if hist.empty:
        return None
    configs = results.configurations(data)
    panels = []
    for _, cfg in configs.iterrows():
        rows = hist[hist["cell_id"].isin(cfg["cell_ids"])]
        for role in _order_names(rows["role"], ("mtl", "rwae", "classifier")):
            panels.append((config_label(cfg["model"], cfg["segmentation"], cfg["variant"]), role,
                           rows[rows["role"].astype(str) == role]))
    ncols = min(4, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = subplots(nrows, ncols, 2.1, 1.4, left=0.7, wgap=0.75, hgap=0.75)
    for ax, (label, role, rows) in zip(axes.flat, panels):
        plot_history(ax, rows, title=f"{label}: {role}")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_axis_off()
    return fig


# --------------------------------------------------------------------------- BIP timing


# the pipeline figures live in figures_pipeline; re-exported here (one import for the report)
from regen_bench.reporting.figures_pipeline import (bip_time_figure, bip_time_points, examples_figure,  # noqa: E402
                                                    pick_dofs, plot_bip_time, plot_example)
