"""Paired per-recording statistics of the findings table and of ``regen-report --compare``."""

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from regen_bench.reporting import statistics as st
from regen_bench.reporting.findings import AA_FALSE_SHARE


def _rows(values, fold=0, seed=0, start=0):
    return pd.DataFrame({"fold": fold, "seed": seed, "recording": np.arange(start, start + len(values)),
                         "value": values})


def test_paired_differences_average_seeds_and_pair_by_recording():
    a = pd.concat([_rows([1.0, 2.0, 3.0], seed=0), _rows([3.0, 2.0, 5.0], seed=1), _rows([9.0], fold=1, start=7)])
    b = pd.concat([_rows([1.0, 1.0, 1.0, 4.0]), _rows([5.0], fold=1, start=7)])
    pairs = st.paired_differences(a, b)
    assert pairs["recording"].tolist() == [0, 1, 2, 7]  # recording 3: B only
    assert pairs["d"].tolist() == [1.0, 1.0, 3.0, 4.0]        # A's mean over its two seeds minus B
    with pytest.raises(ValueError, match="more than one outer fold"):
        st.paired_differences(pd.concat([a, _rows([1.0], fold=2)]), b)


def test_sign_flip_p_is_exact_for_few_recordings():
    d = np.array([1.0, 2.0, 3.0, -0.5])
    means = [np.mean(np.array(s) * d) for s in itertools.product((-1, 1), repeat=4)]
    by_hand = np.mean(np.abs(means) >= abs(d.mean()) - 1e-12)   # 4 of the 16 sign patterns
    assert st.sign_flip_p(d) == pytest.approx(by_hand) and by_hand == 0.25
    assert st.sign_flip_p(np.zeros(5)) == 1.0 and math.isnan(st.sign_flip_p(np.ones(1)))


def test_bootstrap_ci_holm_and_tost_by_hand():
    rng = np.random.default_rng(0)
    d = rng.normal(0.3, 1.0, 200)
    lo, hi = st.bootstrap_ci(d)
    se = d.std(ddof=1) / math.sqrt(d.size)
    assert lo < d.mean() < hi and (hi - lo) == pytest.approx(2 * 1.96 * se, rel=0.15)
    np.testing.assert_allclose(st.holm([0.01, 0.04, 0.03, np.nan]), [0.03, 0.06, 0.06, np.nan])
    a = rng.normal(1.0, 0.05, 40)
    assert st.tost_p(a + rng.normal(0, 0.01, 40), a, 0.1) < 0.001          # equivalent within ±0.1
    assert st.tost_p(a + 0.2 + rng.normal(0, 0.01, 40), a, 0.1) > 0.5      # 0.2 apart: not equivalent


def test_verdict_rules():
    assert st.decide_difference(-0.2, 0.01, -1) == "holds" and st.decide_difference(-0.2, 0.01, +1) == "contradicted"
    assert st.decide_difference(-0.2, 0.05, -1) == "inconclusive"            # p must be below 0.05
    assert st.decide_equivalence(0.01, (-0.05, 0.05), 0.1) == "equivalent"
    assert st.decide_equivalence(0.5, (0.15, 0.3), 0.1) == "contradicted"    # CI wholly beyond the margin
    assert st.decide_equivalence(0.5, (0.05, 0.3), 0.1) == "inconclusive"
    # intersection-union: A must beat every B_j
    assert st.decide_all_better([0.2, 0.1], [0.001, 0.01], +1, 0.02) == "holds"
    assert st.decide_all_better([0.2, 0.01], [0.001, 0.6], +1, 0.6) == "inconclusive"
    assert st.decide_all_better([0.2, -0.1], [0.001, 0.01], +1, 0.02) == "contradicted"


def test_aa_calibration_false_verdicts_at_most_nominal():
    """Same distribution on both sides, disjoint seeds: the share of 'holds'/'contradicted' per row is
    the test's level (measured 0.0575 of 400, within 2 binomial SE of 0.05), with Holm over tables
    of 20 rows (the findings table's rule) far below it; the findings caption states these figures."""
    per_row, with_holm = st.aa_false_verdict_share(400, 20, 3, seed=0, n_resamples=999)
    assert (per_row, with_holm) == AA_FALSE_SHARE
    assert per_row <= st.ALPHA + 2 * math.sqrt(st.ALPHA * (1 - st.ALPHA) / 400)
    assert with_holm <= st.ALPHA


def test_compare_records_pairs_every_shared_cell_and_metric():
    rng = np.random.default_rng(1)
    def run(shift):
        rows = []
        for cell in ("cl-seg", "cl-noseg"):
            for metric, effect in (("accuracy", shift), ("cel", 0.0)):
                base = rng.normal(0.6, 0.1, 30) if cell == "cl-seg" else np.linspace(0.2, 0.8, 30)
                rows.append(_rows(base + effect + rng.normal(0, 0.01, 30)).assign(
                    cell=cell, classification="nn", metric=metric))
        return pd.concat(rows)
    out = st.compare_records(run(0.1), run(0.0))
    assert set(zip(out["cell"], out["metric"])) == {(c, m) for c in ("cl-seg", "cl-noseg") for m in ("accuracy", "cel")}
    acc = out[out["metric"] == "accuracy"]
    assert (acc["p_holm"] < 0.05).all() and (acc["ci_low"] > 0).all()
    assert (out["p_holm"] >= out["p"]).all() and (out["n"] == 30).all()
