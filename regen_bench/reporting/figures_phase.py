"""Phase diagnostics and per-recording errors of the report.

- per configuration, the estimated vs the true phase of every test recording (small multiples;
  a locked recording, :mod:`regen_bench.evaluation.phase`'s rule, has a red frame and title);
- per data set, a strip plot of the controlled-agent MSE of every test recording per
  configuration and classification, beside the hold-still and class-mean baselines.

Both read ``per_recording.csv`` / ``phase_trace.csv``; records older than them draw nothing.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from regen_bench.reporting.collect import MODEL_ORDER, Results, config_label  # noqa: E402
from regen_bench.reporting.figures import _order_names, subplots  # noqa: E402

__all__ = ["recording_mse_points", "recording_mse_figure", "phase_figure", "add_phase_figures"]

_MODES = (("optimal", "tab:blue", "optimal"), ("nn", "tab:red", "NN"))
_BASELINES = (("hold", "hold"), ("class_mean", "class mean"))
_COLUMNS = ["variant", "model", "segmentation", "classification", "recording", "value"]


def recording_mse_points(results: Results, data: str) -> pd.DataFrame:
    """Seed-0 per-recording ``bip_mse`` rows of ``data``: the configurations' (``classification``
    optimal / nn) and the baselines' (model ``hold`` / ``class_mean``, one per segmentation)."""
    pr = results.per_recording
    if pr.empty or "data" not in pr:
        return pd.DataFrame(columns=_COLUMNS)
    pr = pr[(pr["data"].astype(str) == str(data)) & (pr["metric"] == "bip_mse")
            & (pd.to_numeric(pr["seed"], errors="coerce") == 0)].copy()
    base = pr[pr["classification"].isin([b for b, _ in _BASELINES])]
    base = base.drop_duplicates(["variant", "segmentation", "classification", "recording"])
    base = base.assign(model=base["classification"], classification="baseline")
    own = pr[pr["classification"].isin([m for m, _, _ in _MODES])]
    out = pd.concat([own, base], ignore_index=True)
    out["value"] = pd.to_numeric(out["value"], errors="coerce")
    return out[_COLUMNS].reset_index(drop=True)


def _strip(ax: plt.Axes, x: float, values: np.ndarray, color: str, marker: str, label: str | None) -> None:
    rng = np.random.default_rng(0)  # deterministic jitter: the same records give the same bytes
    ax.scatter(x + rng.uniform(-0.12, 0.12, len(values)), values, s=10, color=color, marker=marker,
               alpha=0.8, label=label, lw=0.6)
    if len(values):
        ax.hlines(np.median(values), x - 0.2, x + 0.2, color=color, lw=1.2)


def recording_mse_figure(results: Results, data: str) -> plt.Figure | None:
    """One panel per segmentation (and variant): per configuration the test recordings' MSE
    (optimal blue, NN red; bar = median), then hold and class mean (grey)."""
    pts = recording_mse_points(results, data)
    values = pd.to_numeric(pts["value"], errors="coerce").astype(float)
    pts = pts[np.isfinite(values) & (values > 0)].assign(value=values)
    if pts.empty:
        return None
    panels = list(pts.groupby(["variant", "segmentation"], sort=True).groups)
    fig, axes = subplots(1, len(panels), 3.2, 2.4, left=0.7, bottom=1.1, wgap=0.7)
    seen = set()
    for ax, (variant, seg) in zip(axes[0], panels):
        sel = pts[(pts["variant"] == variant) & (pts["segmentation"] == seg)]
        models = [m for m in _order_names(sel["model"], MODEL_ORDER) if m not in dict(_BASELINES)]
        names = [config_label(m, seg).split(" (")[0] for m in models] + [b for _, b in _BASELINES]
        for j, model in enumerate(models):
            for k, (mode, color, label) in enumerate(_MODES):
                v = sel[(sel["model"] == model) & (sel["classification"] == mode)]["value"].to_numpy()
                _strip(ax, j + (k - 0.5) * 0.4, v, color, "o" if mode == "optimal" else "x",
                       None if label in seen else label)
                seen.add(label)
        for j, (name, _) in enumerate(_BASELINES, start=len(models)):
            v = sel[sel["model"] == name]["value"].to_numpy()
            _strip(ax, j, v, "0.4", "s", None if "baseline" in seen else "baselines")
            seen.add("baseline")
        ax.set_yscale("log")
        ax.set_xticks(range(len(names)), names, rotation=40, ha="right")
        ax.set_title(f"{seg}{f' [{variant}]' if variant else ''}", loc="left")
        ax.grid(True, axis="y", which="both", lw=0.3, alpha=0.5)
    axes[0, 0].set_ylabel("MSE per test recording")
    handles = [h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]]
    axes[0, -1].legend(handles, [h.get_label() for h in handles], loc="upper right", fontsize="small")
    return fig


def _cell_traces(results: Results, cfg) -> pd.DataFrame:
    tr = results.phase_trace
    if tr.empty:
        return tr
    cells = [c for c in cfg["cell_ids"] if (tr["cell_id"] == c).any()]
    if not cells:
        return tr.iloc[0:0]
    tr = tr[(tr["cell_id"] == cells[0]) & (pd.to_numeric(tr["seed"], errors="coerce") == 0)]
    return tr.assign(**{c: pd.to_numeric(tr[c], errors="coerce") for c in ("t", "phase", "truth")})


def _locked(results: Results, cell_id: str) -> dict:
    """``{(classification, recording): locked}`` of one cell, seed 0."""
    pr = results.per_recording
    if pr.empty:
        return {}
    sel = pr[(pr["cell_id"] == cell_id) & (pr["metric"] == "locked")
             & (pd.to_numeric(pr["seed"], errors="coerce") == 0)]
    return {(str(c), int(r)): float(v) > 0 for c, r, v in zip(sel["classification"], sel["recording"], sel["value"])
            if not (isinstance(v, float) and math.isnan(v))}


def phase_figure(results: Results, cfg) -> plt.Figure | None:
    """Small multiples, one panel per test recording of the configuration's first cell (seed 0):
    true phase (black), estimated with optimal (blue) and NN (red, dashed) classification."""
    tr = _cell_traces(results, cfg)
    if tr.empty:
        return None
    locked = _locked(results, str(tr["cell_id"].iloc[0]))
    recs = sorted(int(r) for r in tr["recording"].unique())
    ncol = min(6, len(recs))
    nrow = int(math.ceil(len(recs) / ncol))
    fig, axes = subplots(nrow, ncol, 1.6, 1.1, left=0.5, hgap=0.5, wgap=0.25, top=0.6, sharey=True)
    for ax in axes.ravel()[len(recs):]:
        ax.axis("off")
    for ax, r in zip(axes.ravel(), recs):
        one = tr[tr["recording"] == r]
        truth = one[one["classification"] == one["classification"].iloc[0]].sort_values("t")
        ax.plot(truth["t"], truth["truth"], color="k", lw=0.9)
        flags = []
        for mode, color, label in _MODES:
            est = one[one["classification"] == mode].sort_values("t")
            ax.plot(est["t"], est["phase"], color=color, lw=0.9, ls="-" if mode == "optimal" else "--")
            if locked.get((mode, r)):
                flags.append(label)
        ax.set_ylim(-0.05, 1.05)
        title = f"rec {r}" + (f": locked ({', '.join(flags)})" if flags else "")
        ax.set_title(title, loc="left", fontsize="small", color="tab:red" if flags else "k")
        if flags:
            for side in ax.spines.values():
                side.set_edgecolor("tab:red")
                side.set_linewidth(1.5)
        ax.tick_params(labelsize="x-small")
    label = config_label(cfg["model"], cfg["segmentation"], cfg["variant"])
    fig.suptitle(f"{label}: estimated phase (optimal blue, NN red dashed) vs true phase (black)",
                 y=1 - 0.1 / fig.get_figheight(), va="top", fontsize="small")
    return fig


def add_phase_figures(report, results: Results, data: str, several: bool) -> None:
    """Register the strip plot of ``data`` and the phase figure of each of its configurations with
    the report (``cli._Report``: ``draw(make, stem)``, ``add_figure(paths, title, caption, section)``)."""
    from regen_bench.reporting.cli import _config_slug, _slug

    sfx = f"_{_slug(data)}" if several else ""
    on = f" ({data})" if several else ""
    section = f"Phase diagnostics and per-recording errors{on}"
    report.add_figure(report.draw(lambda: recording_mse_figure(results, data), f"fig_recording_mse{sfx}"),
                      f"Per-recording MSE{on}",
                      "Controlled-agent MSE of every test recording (seed 0, log scale) per configuration with "
                      "optimal (blue) and NN (red) classification, beside holding the start pose and the "
                      "class-mean oracle (grey); bars: medians.", section)
    for _, cfg in results.configurations(data).iterrows():
        if cfg["status"] != "done":
            continue
        label = config_label(cfg["model"], cfg["segmentation"], cfg["variant"])
        report.add_figure(report.draw(lambda cfg=cfg: phase_figure(results, cfg), f"phase_{_config_slug(cfg)}{sfx}"),
                          f"Phase: {label}{on}",
                          "Estimated vs true phase of every test recording (seed 0). True phase: No Seg "
                          "t / (T - 1); Seg the elapsed fraction of the true segment on its phase span. A red "
                          "frame marks a locked recording: final estimated phase < 0.5 in a segment whose true "
                          "phase reaches 1, without wrapping.", section)
