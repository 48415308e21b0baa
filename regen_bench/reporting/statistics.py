"""Paired comparisons with the test recording as the unit of resampling (pure functions).

Inputs are per-recording values (``per_recording.csv`` rows: ``fold, seed, recording, value``
of one metric of one configuration or baseline). A comparison of A with B:

1. :func:`paired_differences`: each side's value per test recording, the mean over its refit
   seeds (a baseline has one), paired by recording -- a run tests a recording in one outer fold,
   so under K-fold this pairs by fold and recording; a seed-by-seed pairing would give the same
   per-recording mean difference. ``d_r = A_r - B_r``, ``n`` recordings.
2. :func:`bootstrap_ci`: percentile bootstrap CI of mean(d) over test recordings
   (``scipy.stats.bootstrap``, resampling recordings; folds are not resampled separately).
3. :func:`sign_flip_p`: two-sided p of mean(d) = 0, the paired sign-flip permutation test
   (``scipy.stats.permutation_test``, exact up to 2^13 recordings).
4. :func:`tost_p`: equivalence within ``±margin`` (two one-sided paired t-tests, statsmodels'
   ``ttost_paired``), for "no worse and no better" claims.
5. :func:`holm`: Holm's step-down adjustment over one table's p-values
   (``statsmodels.stats.multitest.multipletests``).

Verdicts (:func:`decide_difference`, :func:`decide_equivalence`, :func:`decide_all_better`) use
the Holm-adjusted p at :data:`ALPHA`. :func:`aa_false_verdict_share` measures the rule on A/A
comparisons (same distribution on both sides): the share of "holds"/"contradicted" verdicts.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["ALPHA", "EQUIVALENCE_MARGIN", "paired_differences", "bootstrap_ci", "sign_flip_p", "tost_p",
           "holm", "compare_paired", "decide_difference", "decide_equivalence", "decide_all_better",
           "aa_false_verdict_share", "compare_records"]

#: family-wise error level of one findings table (Holm)
ALPHA = 0.05
#: equivalence margin of "no worse, no better" claims: ±10 % of B's mean
EQUIVALENCE_MARGIN = 0.10


def paired_differences(a: pd.DataFrame, b: pd.DataFrame) -> pd.DataFrame:
    """``recording, a, b, d`` for the recordings both sides have (``a``, ``b``: rows with ``seed``,
    ``recording``, ``value`` and maybe ``fold``; each side averaged over its seeds). A run tests a
    recording in one outer fold only, so the recording is the pairing key of fold and recording
    alike, and a K-fold run pairs with a single-split one on the recordings both tested."""
    def per_recording(x: pd.DataFrame) -> pd.Series:
        x = x[np.isfinite(pd.to_numeric(x["value"], errors="coerce"))]
        if "fold" in x and (x.groupby("recording")["fold"].nunique() > 1).any():
            raise ValueError("per-recording values: a recording tested in more than one outer fold")
        return x.groupby("recording")["value"].mean()
    joined = pd.concat([per_recording(a).rename("a"), per_recording(b).rename("b")], axis=1, join="inner")
    joined = joined.rename_axis("recording").reset_index()
    joined["d"] = joined["a"] - joined["b"]
    return joined


def bootstrap_ci(d: np.ndarray, level: float = 0.95, n_resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap CI of mean(d) over the recordings ``d`` ``(n,)`` (NaN for n < 2)."""
    from scipy.stats import bootstrap

    d = np.asarray(d, dtype=np.float64)
    if d.size < 2:
        return math.nan, math.nan
    if np.all(d == d[0]):
        return float(d[0]), float(d[0])
    res = bootstrap((d,), np.mean, confidence_level=level, n_resamples=n_resamples, method="percentile",
                    vectorized=True, random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def sign_flip_p(d: np.ndarray, n_resamples: int = 9999, seed: int = 0) -> float:
    """Two-sided p of mean(d) = 0 by flipping the signs of the paired differences ``d`` ``(n,)``."""
    from scipy.stats import permutation_test

    d = np.asarray(d, dtype=np.float64)
    if d.size < 2:
        return math.nan
    if np.all(d == 0):
        return 1.0
    res = permutation_test((d,), lambda x, axis: np.mean(x, axis=axis), permutation_type="samples",
                           vectorized=True, n_resamples=n_resamples, alternative="two-sided",
                           random_state=np.random.default_rng(seed))
    return float(res.pvalue)


def tost_p(a: np.ndarray, b: np.ndarray, margin: float) -> float:
    """p of "mean(a - b) lies outside ±margin" (paired TOST); small: equivalent within the margin."""
    from statsmodels.stats.weightstats import ttost_paired

    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.size < 2 or not margin > 0:
        return math.nan
    d = a - b
    if np.all(d == d[0]):  # no spread: the t statistics are infinite
        return 0.0 if abs(d[0]) < margin else 1.0
    return float(ttost_paired(a, b, -margin, margin)[0])


def holm(pvalues) -> np.ndarray:
    """Holm-adjusted p-values ``(m,)`` of ``pvalues`` (NaN entries stay NaN and are no tests)."""
    from statsmodels.stats.multitest import multipletests

    p = np.asarray(pvalues, dtype=np.float64)
    out = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    if ok.any():
        out[ok] = multipletests(p[ok], alpha=ALPHA, method="holm")[1]
    return out


def compare_paired(a: pd.DataFrame, b: pd.DataFrame, *, margin: float | None = None, seed: int = 0,
                   n_resamples: int = 9999) -> dict:
    """``n`` (recordings), ``difference`` (mean d), ``ci_low``, ``ci_high``, ``p`` (sign flip) and,
    with a margin, ``p_tost`` of A vs B per-recording rows (see :func:`paired_differences`)."""
    pairs = paired_differences(a, b)
    d = pairs["d"].to_numpy()
    lo, hi = bootstrap_ci(d, seed=seed)
    out = {"n": int(d.size), "difference": float(d.mean()) if d.size else math.nan, "ci_low": lo, "ci_high": hi,
           "p": sign_flip_p(d, n_resamples=n_resamples, seed=seed), "a_mean": float(pairs["a"].mean()) if d.size else math.nan,
           "b_mean": float(pairs["b"].mean()) if d.size else math.nan}
    if margin is not None:
        out["p_tost"] = tost_p(pairs["a"].to_numpy(), pairs["b"].to_numpy(), margin)
    return out


def decide_difference(difference: float, p_adjusted: float, expected: int, alpha: float = ALPHA) -> str:
    """holds / contradicted (the sign of the difference against ``expected`` -1 | +1) when the
    adjusted p is below ``alpha``; inconclusive otherwise."""
    if not (math.isfinite(difference) and math.isfinite(p_adjusted)):
        return "not measured"
    if p_adjusted < alpha:
        return "holds" if difference * expected > 0 else "contradicted"
    return "inconclusive"


def decide_equivalence(p_tost_adjusted: float, ci: tuple[float, float], margin: float,
                       alpha: float = ALPHA) -> str:
    """equivalent when the adjusted TOST p is below ``alpha``; contradicted when the CI lies wholly
    outside ``±margin`` (a difference beyond the margin); inconclusive otherwise."""
    if not math.isfinite(p_tost_adjusted):
        return "not measured"
    if p_tost_adjusted < alpha:
        return "equivalent"
    lo, hi = ci
    if math.isfinite(lo) and (lo > margin or hi < -margin):
        return "contradicted"
    return "inconclusive"


def decide_all_better(differences, pvalues, expected: int, p_adjusted: float, alpha: float = ALPHA) -> str:
    """Intersection-union test of "A beats every B_j": holds when every difference has the expected
    sign and the adjusted max p (:func:`holm` of ``max(pvalues)``) is below ``alpha``; contradicted
    when some B_j beats A with its own p below ``alpha``; inconclusive otherwise."""
    diffs, ps = np.asarray(differences, dtype=float), np.asarray(pvalues, dtype=float)
    if diffs.size == 0 or not np.all(np.isfinite(diffs)) or not math.isfinite(p_adjusted):
        return "not measured"
    if np.all(diffs * expected > 0) and p_adjusted < alpha:
        return "holds"
    if np.any((diffs * expected < 0) & (ps < alpha)):
        return "contradicted"
    return "inconclusive"


def aa_false_verdict_share(n_comparisons: int = 400, n_recordings: int = 20, n_seeds: int = 3,
                           seed: int = 0, n_resamples: int = 9999, table_size: int = 20) -> tuple[float, float]:
    """Shares of A/A comparisons that get "holds" or "contradicted": ``(per row, unadjusted;
    with Holm over tables of table_size rows, the findings table's rule)``.

    Each comparison: recordings with a recording effect N(0, 1) shared by both sides (the pairing),
    per (side, seed) noise N(0, 0.5) plus a skewed per-recording noise (exponential, scale 0.3)
    per side: both sides the same distribution, A's and B's seeds disjoint draws."""
    rng = np.random.default_rng(seed)
    diffs, ps = [], []
    for i in range(n_comparisons):
        effect = rng.normal(size=n_recordings)
        sides = []
        for _ in range(2):
            noise = rng.normal(scale=0.5, size=(n_seeds, n_recordings)) + rng.exponential(0.3, n_recordings)
            sides.append(pd.DataFrame({"fold": 0, "seed": np.repeat(np.arange(n_seeds), n_recordings),
                                       "recording": np.tile(np.arange(n_recordings), n_seeds),
                                       "value": (effect[None, :] + noise).ravel()}))
        res = compare_paired(*sides, seed=i, n_resamples=n_resamples)
        diffs.append(res["difference"])
        ps.append(res["p"])
    ps = np.asarray(ps)
    adjusted = np.concatenate([holm(ps[k:k + table_size]) for k in range(0, len(ps), table_size)])
    false = [[decide_difference(d, p, -1) in ("holds", "contradicted") for d, p in zip(diffs, q)]
             for q in (ps, adjusted)]
    return float(np.mean(false[0])), float(np.mean(false[1]))


def compare_records(a: pd.DataFrame, b: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Paired differences of two runs' per-recording rows (``cell, classification, metric, fold,
    seed, recording, value``) for every shared (cell, classification, metric): ``cell,
    classification, metric, n, a_mean, b_mean, difference, ci_low, ci_high, p, p_holm``."""
    keys = ["cell", "classification", "metric"]
    rows = []
    b_groups = {k: g for k, g in b.groupby(keys, sort=False)}
    for key, ga in a.groupby(keys, sort=True):
        gb = b_groups.get(key)
        if gb is None:
            continue
        res = compare_paired(ga, gb, seed=seed)
        if res["n"]:
            rows.append(dict(zip(keys, key), **{k: res[k] for k in ("n", "a_mean", "b_mean", "difference",
                                                                   "ci_low", "ci_high", "p")}))
    out = pd.DataFrame(rows, columns=keys + ["n", "a_mean", "b_mean", "difference", "ci_low", "ci_high", "p"])
    out["p_holm"] = holm(out["p"].to_numpy()) if len(out) else []
    return out
