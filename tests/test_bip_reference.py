"""Every case of ../shared/reference/intprim/ reproduced within the README's tolerances."""

import numpy as np
import pytest

from regen_bench.bip import golden

from _shared import SHARED, require_shared

REF = SHARED / "reference" / "intprim"


@pytest.fixture(scope="module", autouse=True)
def reference():
    """Skip without ../shared/reference/intprim, or fail under CI=true (the filter's only independent check)."""
    return require_shared("reference", "intprim", "outputs_small.npz")


@pytest.fixture(scope="module")
def cases():
    out = {}
    for case in golden.CASES:
        inputs, outputs = golden.load_case(REF, case)
        recs, prims = golden.compare_training(inputs, outputs, case)
        out[case] = (inputs, outputs, recs, prims)
    return out


def _check(recs):
    assert recs, "no quantity compared"
    bad = [r for r in recs if not r["ok"]]
    assert not bad, "outside tolerance:\n" + "\n".join(
        f"{r['case']} {r['mode']} {r['quantity']}: {r['max_rel_error']:.3e} > {r['tolerance']:.1e}" for r in bad)


@pytest.mark.parametrize("case", golden.CASES)
def test_training_quantities(cases, case):
    inputs, outputs, recs, _ = cases[case]
    names = {r["quantity"] for r in recs}
    assert {"gauss_weights", "gauss_mean_traj", "gauss_obs_noise_mse", "gauss_prior_mean"} <= names
    _check(recs + golden.compare_selection(inputs, outputs, case))


def test_selection_small(cases):
    inputs, outputs, _, _ = cases["small"]
    recs = golden.compare_selection(inputs, outputs, "small")
    assert {r["quantity"] for r in recs} >= {"sel_aic", "sel_bic", "sel_mse", "sel_best_aic_index"}
    _check(recs)


@pytest.mark.parametrize("mode", ["reference", "robust"])
@pytest.mark.parametrize("case", golden.CASES)
def test_filter_runs(cases, case, mode):
    inputs, outputs, _, prims = cases[case]
    variants = golden.filter_variants(outputs)
    assert "gauss" in variants and "gauss_cached" in variants
    recs = []
    for v in variants:
        recs += golden.compare_filter(prims[v.split("_")[0]], inputs, outputs, case, v, mode)
    quantities = {r["quantity"] for r in recs}
    assert {"gauss_phase", "gauss_state_mean", "gauss_state_cov_diag", "gauss_traj"} <= quantities
    _check(recs)


def test_reference_mode_meets_literal_tolerance(cases):
    # the reference mode must reproduce the exact runs to the README's tight tolerance per case
    for case in golden.CASES:
        inputs, outputs, _, prims = cases[case]
        recs = golden.compare_filter(prims["gauss"], inputs, outputs, case, "gauss", "reference")
        assert all(r["tolerance"] <= 1e-7 for r in recs)
        _check(recs)


def test_factored_equals_dense(cases):
    # the factored filter is exact: same numbers as the plain dense robust filter
    inputs, outputs, _, prims = cases["latent"]
    a = golden.run_filter(prims["gauss"], inputs, outputs, "gauss", "robust", impl="factored")
    b = golden.run_filter(prims["gauss"], inputs, outputs, "gauss", "robust", impl="dense")
    for q in ("state_mean", "state_cov_diag", "state_cov", "traj"):
        assert golden.rel_error(a[q], b[q]) < 1e-10, q
    assert np.max(np.abs(a["phase"] - b["phase"])) < 1e-12


def test_cyclic_wraps(cases):
    inputs, outputs, _, prims = cases["cyclic"]
    ours = golden.run_filter(prims["gauss"], inputs, outputs, "gauss", "reference")
    drops = np.flatnonzero(np.diff(ours["phase"]) < -0.5) + 1
    ref_drops = np.flatnonzero(np.diff(outputs["ekf_gauss_phase"]) < -0.5) + 1
    assert drops.tolist() == ref_drops.tolist() == [48, 101]
