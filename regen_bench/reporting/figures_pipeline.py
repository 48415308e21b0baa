"""Pipeline figures of the report: BIP conditioning time against the number of DOFs, and
example trajectories (observed, recorded and generated controlled agent)."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from regen_bench.reporting.collect import MODEL_ORDER, Results, model_label  # noqa: E402
from regen_bench.reporting.figures import _order_names, subplots  # noqa: E402

log = logging.getLogger(__name__)

__all__ = ["bip_time_points", "plot_bip_time", "bip_time_figure", "plot_example", "examples_figure",
           "pick_dofs"]


def bip_time_points(metrics: pd.DataFrame) -> pd.DataFrame:
    """Per configuration and classification: ``bip_dofs``, ``bip_time_mean_s``, ``bip_time_p99_s`` (seed means)."""
    want = ["bip_dofs", "bip_time_mean_s", "bip_time_p99_s"]
    rows = metrics[(metrics["table"].astype(str) == "4.4") & metrics["metric"].isin(want)]
    if rows.empty:
        return pd.DataFrame(columns=["data", "variant", "model", "segmentation", "classification"] + want)
    wide = rows.pivot_table(index=["data", "variant", "model", "segmentation", "classification"],
                            columns="metric", values="value", aggfunc="mean").reset_index()
    for col in want:
        if col not in wide:
            wide[col] = np.nan
    return wide


def _bench_columns(bench: pd.DataFrame) -> tuple[str | None, str | None, str | None]:
    cols = [c for c in bench.columns if c != "source"]
    x = next((c for c in ("n_dofs", "dofs", "bip_dofs") if c in cols), None) or \
        next((c for c in cols if "dof" in c.lower()), None)
    mean = next((c for c in cols if "mean" in c.lower() and c != x), None)
    p99 = next((c for c in cols if "p99" in c.lower() and c != x), None)
    return x, mean, p99


def plot_bip_time(ax: plt.Axes, points: pd.DataFrame, *, bench: pd.DataFrame | None = None,
                  budgets_hz: Sequence[float] = (5.0, 40.0)) -> plt.Axes:
    """Log-log conditioning time against BIP DOFs, with the 1/f budget lines."""
    models = _order_names(points["model"], MODEL_ORDER) if not points.empty else []
    markers = {"optimal": "o", "nn": "s"}
    for k, model in enumerate(models):
        color = plt.cm.tab10(k % 10)
        for cls in _order_names(points["classification"], ("optimal", "nn")):
            sel = points[(points["model"] == model) & (points["classification"] == cls)]
            sel = sel[(sel["bip_dofs"] > 0) & (sel["bip_time_mean_s"] > 0)]
            if sel.empty:
                continue
            ax.scatter(sel["bip_dofs"], sel["bip_time_mean_s"], color=color,
                       marker=markers.get(cls, "D"), s=22, label=f"{model_label(model)}, {cls}: mean")
            p99 = sel[sel["bip_time_p99_s"] > 0]
            ax.scatter(p99["bip_dofs"], p99["bip_time_p99_s"], facecolors="none", edgecolors=[color],
                       marker=markers.get(cls, "D"), s=22, label=f"{model_label(model)}, {cls}: p99")
    if bench is not None and not bench.empty:
        x, mean, p99 = _bench_columns(bench)
        if x is None or mean is None:
            log.warning("benchmark CSV without a DOF and a mean-time column: %s", list(bench.columns))
        else:
            for source, rows in bench.groupby("source", sort=True):
                rows = rows.sort_values(x)
                name = Path(str(source)).stem
                ax.plot(rows[x], rows[mean], color="k", lw=1.0, marker=".", label=f"{name}: mean")
                if p99 is not None:
                    ax.plot(rows[x], rows[p99], color="k", lw=0.8, ls="--", label=f"{name}: p99")
    for f, style in zip(sorted(set(float(b) for b in budgets_hz if b and b > 0)), ("-.", ":", "--", "-")):
        ax.axhline(1.0 / f, color="tab:red", lw=0.9, ls=style, label=f"budget 1/{f:g} Hz = {1 / f:g} s")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("BIP DOFs")
    ax.set_ylabel("conditioning time [s]")
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
    return ax


def bip_time_figure(results: Results, data: str) -> plt.Figure | None:
    points = bip_time_points(results.metrics[results.metrics["data"] == data]) \
        if not results.metrics.empty else pd.DataFrame()
    if points.empty and results.bench.empty:
        return None
    rec = results.records[results.records["data"] == data]
    budgets = sorted(set(float(f) for f in rec["target_fps"].dropna())) or [5.0]
    fig, axes = subplots(1, 1, 4.0, 3.0, left=0.7, right=2.6)
    ax = axes[0, 0]
    plot_bip_time(ax, points if not points.empty else pd.DataFrame(
        columns=["model", "classification", "bip_dofs", "bip_time_mean_s", "bip_time_p99_s"]),
        bench=results.bench, budgets_hz=budgets + [40.0])
    return fig


# --------------------------------------------------------------------------- examples

def pick_dofs(names: Sequence[str] | None, n_dofs: int, k: int = 3) -> list[int]:
    """Indices of the right hand's x/y/z (or the last joint's) DOFs."""
    if names:
        low = [n.lower() for n in names]
        for keys in (("right", "hand"), ("r_", "hand"), ("right", "wrist"), ("hand",)):
            hits = [i for i, n in enumerate(low) if all(key in n for key in keys)]
            if hits:
                return hits[:k]
    return list(range(max(0, n_dofs - k), n_dofs))


def plot_example(ax: plt.Axes, example: pd.Series, dof: int, *, observed_dof: int | None = None,
                 dof_name: str | None = None) -> plt.Axes:
    """Observed agent, recorded and generated controlled agent of one DOF over time."""
    fps = float(example.get("fps") or np.nan)
    rec = np.asarray(example["recorded"])
    t = np.arange(len(rec)) / fps if math.isfinite(fps) and fps > 0 else np.arange(len(rec))
    obs = np.asarray(example["observed"])
    if observed_dof is not None and observed_dof < obs.shape[1]:
        ax.plot(t, obs[:, observed_dof], color="tab:blue", lw=1.0, label="observed")
    ax.plot(t, rec[:, dof], color="k", lw=1.0, label="recorded")
    ax.plot(t, np.asarray(example["generated"])[:, dof], color="tab:red", lw=1.0, ls="--",
            label="generated")
    ax.set_xlabel("time [s]" if math.isfinite(fps) else "step")
    ax.set_ylabel(f"{dof_name or f'DOF {dof}'} [m]")
    return ax


def examples_figure(examples: pd.DataFrame, title: str) -> plt.Figure | None:
    """Rows = one test interaction per class, columns = a few DOFs (right hand x/y/z)."""
    if examples.empty:
        return None
    examples = examples.sort_values("index")
    first = examples.iloc[0]
    names_c = first.get("dof_names_controlled")
    names_o = first.get("dof_names_observed")
    dofs = pick_dofs(names_c, np.asarray(first["recorded"]).shape[1])
    fig, axes = subplots(len(examples), len(dofs), 1.9, 1.1, left=0.65, wgap=0.6, hgap=0.6,
                         top=0.55, sharex=True)
    for i, (_, ex) in enumerate(examples.iterrows()):
        for j, dof in enumerate(dofs):
            name = names_c[dof] if names_c and dof < len(names_c) else None
            obs = names_o.index(name) if names_o and name in names_o else dof
            plot_example(axes[i, j], ex, dof, observed_dof=obs, dof_name=name)
            if j == 0:
                axes[i, j].set_title(f"{ex['class']} ({ex['name']})", loc="left")
            if i < len(examples) - 1:
                axes[i, j].tick_params(labelbottom=False)
                axes[i, j].set_xlabel("")
    axes[0, -1].legend(loc="upper right")
    fig.suptitle(title, y=1 - 0.1 / fig.get_figheight(), va="top")
    return fig

