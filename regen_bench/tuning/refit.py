"""Where the refit stops, and the search's learning curves in a compact form.

``tuning.refit_epochs`` (thesis Table A.1's note: the final models were
stopped early "due to performance drops in-between checkpoints"):

- ``search`` (default): the refit, which has no validation split, trains for
  the epoch count the search found best, the median over the chosen trial's
  folds of the validation-best epoch (0-based ``e`` counts ``e + 1`` epochs;
  a half is rounded up), and keeps the weights of its final epoch, where the
  search stopped (``TrainConfig.keep="last"``; keeping the lowest training loss
  among those epochs went back as far as epoch 41 of 86 on a noisy curve);
- ``full``: every epoch of the profile, the lowest training loss (the one-fit-to-the-end
  behaviour before this option).

A fold's history is stored on its Optuna trial as ``{split: {term: [value per
epoch]}}`` (:func:`compact_history`; 6 significant digits) so that resumed and
distributed searches keep it.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["REFIT_EPOCHS", "best_epoch", "refit_epoch_count", "compact_history", "expand_history",
           "search_history", "loss_shares"]

REFIT_EPOCHS = ("search", "full")
_TERMS = ("loss", "recon", "mmd", "cel")


def best_epoch(history: Sequence[dict], split: str = "val") -> int:
    """0-based epoch of the lowest ``split`` loss (the first of ties, as the trainer keeps it); -1 if none."""
    rows = [(int(h["epoch"]), float(h["loss"])) for h in history if h["split"] == split and math.isfinite(h["loss"])]
    if not rows:
        return -1
    return min(rows, key=lambda r: (r[1], r[0]))[0]


def refit_epoch_count(best_epochs: Sequence[int | None], epochs: int, mode: str) -> int:
    """Epochs the refit trains: ``epochs`` under ``full``; under ``search`` the median of the folds'
    0-based validation-best epochs plus one (``epochs`` when no fold recorded one)."""
    if mode not in REFIT_EPOCHS:
        raise ValueError(f"tuning.refit_epochs: expected one of {', '.join(REFIT_EPOCHS)}, got {mode!r}")
    known = [int(e) for e in best_epochs if e is not None and int(e) >= 0]
    if mode == "full" or not known:
        return int(epochs)
    return int(min(epochs, math.floor(float(np.median(known)) + 0.5) + 1))


def _short(v: float) -> float | None:
    return None if not math.isfinite(v) else float(f"{v:.6g}")


def compact_history(history: Sequence[dict]) -> dict:
    """Trainer history rows -> ``{split: {term: [value per epoch]}}`` (absent terms left out; NaN -> None)."""
    out: dict = {}
    for split in dict.fromkeys(h["split"] for h in history):
        rows = sorted((h for h in history if h["split"] == split), key=lambda h: h["epoch"])
        terms = [k for k in _TERMS if any(math.isfinite(float(h[k])) for h in rows)]
        out[split] = {k: [_short(float(h[k])) for h in rows] for k in terms}
    return out


def expand_history(compact: dict) -> list[dict]:
    """:func:`compact_history` back to rows ``{epoch, split, loss, recon, mmd, cel}`` (NaN for absent)."""
    rows = []
    for split, terms in (compact or {}).items():
        n = len(terms.get("loss", []))
        for e in range(n):
            rows.append({"epoch": e, "split": split,
                         **{k: (math.nan if terms.get(k) is None or terms[k][e] is None else terms[k][e])
                            for k in _TERMS}})
    return rows


def search_history(study, role: str, n_folds: int) -> list[dict]:
    """History rows ``{role, trial, fold, epoch, split, loss, recon, mmd, cel}`` of every complete
    trial x fold of an Optuna study (from the ``history_<fold>`` attributes)."""
    rows = []
    for t in sorted(study.get_trials(deepcopy=False), key=lambda t: t.number):
        if t.state.name != "COMPLETE" or "trial_index" not in t.user_attrs:
            continue
        for f in range(n_folds):
            for h in expand_history(t.user_attrs.get(f"history_{f}")):
                rows.append({"role": role, "trial": int(t.user_attrs["trial_index"]), "fold": f, **h})
    return rows


def loss_shares(history: Sequence[dict], lam: float, cls_weight: float = 1.0) -> dict:
    """Each term's share of the training loss (eq. 3.2: ``recon + lam * mmd + cls_weight * cel``).

    Returns ``{"first": {term: share}, "last": {...}, "mean": {...}}`` over the
    training epochs (terms ``recon``, ``mmd`` (lam * MMD), ``cel`` (cls_weight * CEL) where present),
    or {} without rows.
    """
    rows = sorted((h for h in history if h["split"] == "train"), key=lambda h: h["epoch"])
    if not rows:
        return {}
    scale = {"recon": 1.0, "mmd": float(lam), "cel": float(cls_weight)}
    present = [k for k in scale if any(math.isfinite(float(h.get(k, math.nan))) for h in rows)]
    parts = np.array([[scale[k] * float(h[k]) for k in present] for h in rows])  # (epochs, terms)
    total = np.abs(parts).sum(axis=1, keepdims=True)
    share = np.where(total > 0, np.abs(parts) / np.where(total > 0, total, 1.0), np.nan)
    pick = {"first": share[0], "last": share[-1], "mean": np.nanmean(share, axis=0)}
    return {name: {k: float(v) for k, v in zip(present, vals)} for name, vals in pick.items()}
