"""Learning curves of one configuration: every search trial x fold and the refits, per loss term.

Reads ``history.csv`` (:mod:`regen_bench.tracking.records`): rows with
``stage == "search"`` are a trial x fold's train and validation curves, the
others (all rows of a record written before the ``stage`` column) the refit
seeds' training curves. One column per network role, one row per loss term
present (``loss``; for the RWAE roles also ``recon``, ``mmd``, ``cel``), and
for the RWAE roles a last row with each term's share of the refit's training
loss (``recon``, ``lambda * mmd``, ``cel``; lambda from the record's best
parameters). Thin lines: the search (train blue, validation orange); black:
the refits; dots: each trial x fold's validation-best epoch; the dashed line:
the epoch count the refit trained (``tuning.refit_epochs``). Under K outer folds
(an ``outer_fold`` column) the figure shows the first outer fold's searches and refits.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from regen_bench.reporting.figures import subplots

__all__ = ["learning_curve_figure", "learning_rows"]

_TERMS = ("loss", "recon", "mmd", "cel")
_ROLES = ("mtl", "rwae", "classifier")
_SHARE_COLORS = {"recon": "tab:green", "mmd": "tab:purple", "cel": "tab:red"}


def learning_rows(history: pd.DataFrame) -> pd.DataFrame:
    """``history`` with a ``stage`` column (``refit`` where absent: records before the search rows)."""
    frame = history.copy()
    frame["stage"] = frame["stage"].fillna("refit").astype(str) if "stage" in frame else "refit"
    for col in ("trial", "fold"):
        if col not in frame:
            frame[col] = np.nan
    return frame


def _lam(record: dict | None, role: str) -> float:
    params = (record or {}).get("best_params") or {}
    value = (params.get("rwae") or {}).get("lam") if isinstance(params.get("rwae"), dict) else params.get("lam")
    return float(value) if value is not None else 1.0


def _cls_weight(record: dict | None, role: str) -> float:
    """``model.cls_weight`` of an MTL record (1, eq. 3.2, where absent or for another role)."""
    model = ((record or {}).get("config") or {}).get("model") or {}
    return float(model.get("cls_weight", 1.0)) if role == "mtl" else 1.0


def _plot_term(ax, rows: pd.DataFrame, term: str, refit_epochs) -> None:
    search = rows[rows["stage"] == "search"]
    for (_, _), g in search.groupby(["trial", "fold"], sort=True):
        for split, color in (("train", "tab:blue"), ("val", "tab:orange")):
            s = g[g["split"] == split].sort_values("epoch")
            ax.plot(s["epoch"], s[term], color=color, lw=0.6, alpha=0.45)
        val = g[g["split"] == "val"].dropna(subset=["loss"])
        if term == "loss" and not val.empty:
            best = val.loc[val["loss"].idxmin()]
            ax.plot([best["epoch"]], [best["loss"]], "o", ms=2.5, color="tab:orange")
    for _, g in rows[(rows["stage"] == "refit") & (rows["split"] == "train")].groupby("seed"):
        g = g.sort_values("epoch")
        ax.plot(g["epoch"], g[term], color="black", lw=0.9)
    if refit_epochs:
        ax.axvline(float(refit_epochs) - 1, color="black", ls="--", lw=0.6)
    vals = rows[term].to_numpy(dtype=float)
    if np.isfinite(vals).any() and (vals[np.isfinite(vals)] > 0).all():
        ax.set_yscale("log")
    ax.set_ylabel(term)


def _plot_shares(ax, rows: pd.DataFrame, lam: float, cls_weight: float = 1.0) -> None:
    refit = rows[(rows["stage"] == "refit") & (rows["split"] == "train")]
    if refit.empty:
        ax.set_axis_off()
        return
    g = refit[refit["seed"] == refit["seed"].min()].sort_values("epoch")
    parts = {"recon": g["recon"].to_numpy(float), "mmd": lam * g["mmd"].to_numpy(float),
             "cel": cls_weight * g["cel"].to_numpy(float)}
    parts = {k: np.abs(v) for k, v in parts.items() if np.isfinite(v).any()}
    total = np.sum([np.nan_to_num(v) for v in parts.values()], axis=0)
    total = np.where(total > 0, total, np.nan)
    ax.stackplot(g["epoch"], *[np.nan_to_num(v) / total for v in parts.values()],
                 labels=[("λ·mmd" if k == "mmd" else k) for k in parts],
                 colors=[_SHARE_COLORS[k] for k in parts], alpha=0.8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("share of loss")
    ax.legend(loc="lower left", fontsize=6)


def learning_curve_figure(history: pd.DataFrame, record: dict | None, title: str) -> plt.Figure | None:
    """The learning curves of one cell (its ``history.csv`` rows and ``record.json``), or None."""
    if history.empty:
        return None
    rows = learning_rows(history)
    if "outer_fold" in rows and rows["outer_fold"].notna().any():  # K outer folds: the first one's curves
        folds = sorted(rows["outer_fold"].dropna().unique())
        rows = rows[rows["outer_fold"] == folds[0]]
        title = f"{title} (outer fold {int(folds[0])} of {len(folds)})"
    roles = [r for r in _ROLES if r in set(rows["role"].astype(str))]
    if not roles:
        return None
    refit_epochs = (record or {}).get("refit_epochs") or {}
    panels = []
    for role in roles:
        r = rows[rows["role"].astype(str) == role]
        terms = [t for t in _TERMS if t in r and np.isfinite(r[t].to_numpy(float)).any()]
        if role == "classifier":
            terms = ["loss"]
        panels.append((role, r, terms))
    n_rows = max(len(t) + (role != "classifier") for role, _, t in panels)
    fig, axes = subplots(n_rows, len(panels), 2.6, 1.3, left=0.75, wgap=0.8, hgap=0.35, top=0.5)
    for j, (role, r, terms) in enumerate(panels):
        info = refit_epochs.get(role) or {}
        epochs = info.get("epochs") if isinstance(info, dict) else None
        for i, term in enumerate(terms):
            _plot_term(axes[i, j], r, term, epochs)
        used = len(terms)
        if role != "classifier":
            _plot_shares(axes[used, j], r, _lam(record, role), _cls_weight(record, role))
            used += 1
        for i in range(used, n_rows):
            axes[i, j].set_axis_off()
        axes[0, j].set_title(role + ("" if not epochs else f" (refit: {epochs} epochs, {info.get('mode')})"),
                             fontsize=8)
        axes[used - 1, j].set_xlabel("epoch")
    fig.suptitle(title, fontsize=9, y=0.998)
    return fig

