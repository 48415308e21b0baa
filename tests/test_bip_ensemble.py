"""EnKF and particle-filter BIPs: numeric cores, wrappers, and the statistical test of the
reference README (../shared/reference/intprim/ensemble/README.md) per case and filter."""
from pathlib import Path

import numpy as np
import pytest

from regen_bench.bip import EnsembleFilter, ParticleFilter, ekf, ensemble, fit_primitive, make_basis
from regen_bench.bip import golden_ensemble as ge
from _shared import skip_or_fail

REF = Path(__file__).resolve().parents[1] / ".." / "shared" / "reference" / "intprim"
HAVE_REF = (REF / "ensemble" / "ensemble_small.npz").is_file()


def _require_reference():
    if HAVE_REF:
        return
    skip_or_fail("reference folder ../shared/reference/intprim/ensemble not available",
                 "provide ../shared/reference/intprim in CI")


@pytest.fixture(scope="module")
def cases():
    _require_reference()
    out = {}
    for case in ge.ENSEMBLE_CASES:
        inputs, _, stats = ge.load_ensemble_case(REF, case)
        out[case] = (inputs, stats, ge.reference_primitive(inputs, stats))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(ge.VARIANTS))
@pytest.mark.parametrize("case", ge.ENSEMBLE_CASES)
def test_reference_mode_matches_reference_statistics(cases, case, variant):
    inputs, stats, prim = cases[case]
    recs = ge.compare_variant(prim, inputs, stats, case, variant, "reference", range(200))
    expected = set(ge.ARRAYS) - (set() if case == "cyclic" else {"phase_unwrapped"})
    assert {r["array"] for r in recs} == expected
    bad = [r for r in recs if not r["ok"]]
    assert not bad, bad


def test_robust_mode_is_told_apart(cases):
    # the test has power: the textbook perturbations N(0, R) change the EnKF's statistics
    inputs, stats, prim = cases["small"]
    recs = ge.compare_variant(prim, inputs, stats, "small", "enkf_prior200", "robust", range(60))
    assert not next(r for r in recs if r["array"] == "phase")["ok"]


def _perturbation_std(scale):
    """An EnKF update whose reference-mode perturbations have std ``scale(R_dd)`` (right: R_dd)."""
    def update(self, x2, w, hx, y, noise, active):
        innov = (y[None, :] + self._rng.standard_normal((hx.shape[0], y.shape[0])) * scale(noise)) - hx
        if active is not None:
            innov[:, ~active] = 0.0
        return ensemble.enkf_update(x2, w, hx, innov, noise)
    return update


def _filter_setting(**changes):
    """make_variant_filter with attributes of the made filter changed (e.g. the PF's threshold)."""
    made, forced_mode = ge.make_variant_filter, changes.pop("mode", None)

    def make(prim, stats, variant, mode, seed):
        filt = made(prim, stats, variant, forced_mode or mode, seed)
        for k, v in changes.items():
            setattr(filt, k, v)
        return filt
    return make


#: wrong filters the statistical test must reject: (case, variant, what is wrong, how to make it).
#: Measured at 60 seeds, every case x variant (README, "What the statistical test can and cannot
#: tell"): rejected here with max z 13.1 (EnKF std 10 R_dd), phase failing (std sqrt(R_dd)),
#: 83.5 and 34.9 (PF without resampling), 102.6 (robust PF). Not detected in any case: EnKF
#: perturbation std 2 R_dd or 0 (perturbations of std ~1e-4 are negligible beside the ensemble's
#: spread), PF resampling threshold 0.6 instead of 0.5; only in some cases: std 10 R_dd (latent
#: prior200), threshold 1.0 (cyclic prior200), the robust PF (latent and cyclic, not small).
WRONG_FILTERS = [
    ("latent", "enkf_prior200", "EnKF perturbation std 10 R_dd",
     lambda mp: mp.setattr(EnsembleFilter, "_update", _perturbation_std(lambda r: 10 * r))),
    ("small", "enkf_prior200", "EnKF perturbation std sqrt(R_dd)",
     lambda mp: mp.setattr(EnsembleFilter, "_update", _perturbation_std(np.sqrt))),
    ("small", "pf_demos", "PF never resamples",
     lambda mp: mp.setattr(ge, "make_variant_filter", _filter_setting(resample_ratio=1e-9))),
    ("latent", "pf_prior200", "PF never resamples",
     lambda mp: mp.setattr(ge, "make_variant_filter", _filter_setting(resample_ratio=1e-9))),
    ("latent", "pf_demos", "robust PF (log weights, roughening)",
     lambda mp: mp.setattr(ge, "make_variant_filter", _filter_setting(mode="robust"))),
]


@pytest.mark.parametrize("case,variant,wrong,apply", WRONG_FILTERS, ids=[f"{c}-{v}-{w}" for c, v, w, _ in WRONG_FILTERS])
def test_the_statistical_test_rejects_wrong_filters(cases, monkeypatch, case, variant, wrong, apply):
    inputs, stats, prim = cases[case]
    apply(monkeypatch)
    recs = ge.compare_variant(prim, inputs, stats, case, variant, "reference", range(60))
    assert not all(r["ok"] for r in recs), (wrong, recs)


def test_latent_reference_pf_never_learns_but_robust_does(cases):
    # reference: every density underflows, so the weights stay the prior mean exactly
    inputs, stats, prim = cases["latent"]
    ref = ge.run_seeds(prim, inputs, stats, "pf_demos", "reference", range(3))
    np.testing.assert_allclose(ref["final_weights"], np.broadcast_to(prim.mean, ref["final_weights"].shape),
                               atol=1e-12)
    rob = ge.run_seeds(prim, inputs, stats, "pf_demos", "robust", range(3))
    assert np.max(np.abs(rob["final_weights"] - prim.mean)) > 1e-3


# ---------------------------------------------------------------------------- cores, no reference


def _textbook_update(x2, w, hx, innov, noise):
    """EnKF with explicit matrices (columns = members), for comparison."""
    x = np.concatenate([x2, w], axis=1).T
    e = x.shape[1]
    a = x - x.mean(axis=1, keepdims=True)
    ha = (hx - hx.mean(axis=0)).T
    c = ha @ ha.T / (e - 1) + np.diag(noise)
    k = a @ ha.T / (e - 1) @ np.linalg.inv(c)
    out = (x + k @ innov.T).T
    return out[:, :2], out[:, 2:]


@pytest.mark.parametrize("e,r", [(30, 3), (10, 8), (6, 12)])  # gain form, r x r Cholesky, push-through
def test_enkf_update_equals_textbook(e, r):
    rng = np.random.default_rng(e * 100 + r)
    x2, w = rng.normal(size=(e, 2)), rng.normal(size=(e, 40))
    hx, innov = rng.normal(size=(e, r)), rng.normal(size=(e, r))
    noise = rng.uniform(0.1, 1.0, r)
    got = ensemble.enkf_update(x2, w, hx, innov, noise)
    want = _textbook_update(x2, w, hx, innov, noise)
    for g, t in zip(got, want):
        np.testing.assert_allclose(g, t, rtol=1e-9, atol=1e-12)


def test_systematic_resample():
    w = np.array([0.1, 0.0, 0.6, 0.3])
    assert ensemble.systematic_resample(w, 0.2).tolist() == [0, 2, 2, 3]
    assert ensemble.systematic_resample(w, 0.5).tolist() == [2, 2, 2, 3]
    assert ensemble.systematic_resample(np.full(4, 0.25), 0.0).tolist() == [0, 1, 2, 3]
    counts = np.bincount(ensemble.systematic_resample(np.full(5, 0.2), 0.999), minlength=5)
    assert counts.tolist() == [1, 1, 1, 1, 1]


def test_log_weights_and_density():
    lw = ensemble.normalise_log_weights(np.array([-1000.0, -1001.0, -2000.0]))
    assert np.isclose(np.exp(lw).sum(), 1.0) and lw[0] > lw[1] > lw[2]
    with pytest.raises(FloatingPointError):
        ensemble.normalise_log_weights(np.full(3, -np.inf))
    hx = np.array([[0.0], [10.0]])
    dens = ensemble.reference_density_weights(np.full(2, 0.5), hx, np.zeros(1), np.array([1e-4]))
    assert dens[1] < 1e-200 and np.isclose(dens.sum(), 1.0)  # the far particle underflows


def _toy_primitive(n_demos=12, n_dofs=4, seed=0, cyclic=False):
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        t = int(rng.integers(30, 50))
        p = np.linspace(0, 1, t)[:, None]
        a = rng.normal(1.0, 0.2, n_dofs)
        demos.append(a * np.sin(2 * np.pi * p + np.arange(n_dofs)) + 0.01 * rng.normal(size=(t, n_dofs)))
    return fit_primitive(demos, make_basis("gaussian", 6, 0.03), cyclic=cyclic), demos


def test_prior_samples_in_span_with_the_prior_covariance():
    prim, _ = _toy_primitive()
    v, c = ekf.weight_subspace(np.asarray(prim.weights))
    w = ensemble.sample_prior_weights(np.asarray(prim.mean), v, c, 20000, np.random.default_rng(1))
    dev = w - prim.mean
    np.testing.assert_allclose(dev - (dev @ v) @ v.T, 0.0, atol=1e-10)   # in the demos' span
    np.testing.assert_allclose(np.cov(w, rowvar=False), prim.cov, atol=0.05 * np.abs(prim.cov).max())


def _track(cls, mode, prim, test, n_members=40, seed=7):
    """(phases, mean |phase error|, mean |error| of the controlled DOFs) of one filtered demo
    (the true phase: the elapsed fraction of the demo)."""
    f = cls(prim, mode=mode, n_members=n_members, init="prior", seed=seed)
    phases, ctl = [], []
    for y in test:
        phases.append(f.step(y[:2]).phase)
        ctl.append(np.abs(f.predict_current(dofs=[2, 3]) - y[2:]).mean())
    return phases, float(np.mean(np.abs(np.array(phases) - np.linspace(0, 1, len(test))))), float(np.mean(ctl))


@pytest.mark.parametrize("cls", [EnsembleFilter, ParticleFilter])
@pytest.mark.parametrize("mode", ["robust", "reference"])
def test_filters_track_a_demo_and_are_seeded(cls, mode, monkeypatch):
    prim, demos = _toy_primitive()
    test = demos[3]
    phases = _track(cls, mode, prim, test)[0]
    assert _track(cls, mode, prim, test)[0] == phases  # same seed, same numbers
    assert 0.0 <= min(phases) and max(phases) <= 1.0
    assert phases[-1] > 0.6     # it localises towards the end of the demonstration
    assert _track(cls, mode, prim, test, seed=8)[0] != phases
    # the update does the work: against the same filter with the update switched off (members
    # only predicted), over every demo. Measured (tests' seeds): EnKF 40 members, phase error
    # 0.04x and controlled-DOF error 0.3-0.4x of the filter without update; PF 400 particles,
    # phase error 0.5-0.6x (a PF localises, but its controlled DOFs are one particle's, no better
    # than the prior mean on these independent amplitudes)
    n = 40 if cls is EnsembleFilter else 400
    on = np.mean([_track(cls, mode, prim, d, n)[1:] for d in demos], axis=0)
    monkeypatch.setattr(cls, "_update", lambda self, x2, w, hx, y, noise, active: (x2, w))
    off = np.mean([_track(cls, mode, prim, d, n)[1:] for d in demos], axis=0)
    if cls is EnsembleFilter:
        assert on[0] < 0.2 * off[0] and on[1] < 0.6 * off[1], (on, off)
    else:
        assert on[0] < 0.75 * off[0], (on, off)


def test_robust_enkf_update_is_the_kalman_filter_on_a_linear_gaussian_case():
    """Linear measurement y = H w + v, v ~ N(0, R), Gaussian prior: with a large ensemble the
    robust EnKF's analysis mean and covariance are the exact Kalman filter's (within sampling)."""
    rng = np.random.default_rng(11)
    e, p, r = 40000, 6, 3
    a = rng.normal(size=(p + 2, p + 2))
    prior_cov = a @ a.T / (p + 2) + 0.1 * np.eye(p + 2)
    prior_mean = rng.normal(size=p + 2)
    h = np.zeros((r, p + 2))
    h[:, 2:] = rng.normal(size=(r, p))         # the filter measures the weights, not the phase
    noise = rng.uniform(0.2, 0.8, r)           # R diagonal (variances)
    y = h @ prior_mean + rng.normal(size=r)
    x = rng.multivariate_normal(prior_mean, prior_cov, size=e)
    filt = type("F", (), {"mode": "robust", "_rng": np.random.default_rng(3)})()
    x2, w = EnsembleFilter._update(filt, x[:, :2], x[:, 2:], x @ h.T, y, noise, None)
    post = np.concatenate([x2, w], axis=1)
    gain = prior_cov @ h.T @ np.linalg.inv(h @ prior_cov @ h.T + np.diag(noise))
    kf_mean = prior_mean + gain @ (y - h @ prior_mean)
    kf_cov = (np.eye(p + 2) - gain @ h) @ prior_cov
    scale = np.sqrt(np.diag(kf_cov))
    np.testing.assert_allclose(post.mean(axis=0), kf_mean, atol=float(6 * scale.max() / np.sqrt(e)) + 0.01)
    np.testing.assert_allclose(np.cov(post, rowvar=False), kf_cov, atol=0.04 * float(np.abs(kf_cov).max()))


def test_reseed_restarts_the_stream_and_reset_continues_it():
    prim, demos = _toy_primitive()
    f = EnsembleFilter(prim, seed=3)
    a = [f.step(y[:2]).phase for y in demos[0][:5]]
    f.reset()
    b = [f.step(y[:2]).phase for y in demos[0][:5]]
    f.reseed()
    c = [f.step(y[:2]).phase for y in demos[0][:5]]
    assert a == c and a != b


def test_members_from_demos_and_bad_sizes():
    prim, _ = _toy_primitive(n_demos=12)
    f = EnsembleFilter(prim)
    assert f.n_members == 12
    np.testing.assert_array_equal(f.members[1], prim.weights)
    p = ParticleFilter(prim, n_members=30)
    np.testing.assert_array_equal(p.members[1][12:24], prim.weights)
    with pytest.raises(ValueError, match="bip.ensemble_size"):
        EnsembleFilter(prim, n_members=1, init="prior")
    with pytest.raises(ValueError, match=r"bip.n_particles.*\(12\), found 5"):
        ParticleFilter(prim, n_members=5)
    with pytest.raises(ValueError, match="init"):
        EnsembleFilter(prim, init="bogus")


def test_robust_pf_roughens_in_the_span_and_weights_the_estimate():
    prim, demos = _toy_primitive()
    f = ParticleFilter(prim, n_members=60, init="demos", seed=2)
    for y in demos[5]:
        f.step(y[:2])
    assert f.n_resampled > 0
    x2, w = f.members
    v, _ = ekf.weight_subspace(np.asarray(prim.weights))
    dev = w - prim.mean
    np.testing.assert_allclose(dev - (dev @ v) @ v.T, 0.0, atol=1e-9)
    wts = f.importance_weights
    np.testing.assert_allclose(f.weight_mean, wts @ w)
    cov = np.asarray(f.weight_covariance())
    np.testing.assert_allclose(cov, (w - wts @ w).T * wts @ (w - wts @ w), atol=1e-12)


def test_step_all_spread_and_cyclic_wrap():
    prim, demos = _toy_primitive(cyclic=True)
    f = EnsembleFilter(prim, n_members=30, init="prior", seed=0)
    phases = [f.step_all(demos[0][0]).phase]
    phases += [f.step(y[:2]).phase for y in np.concatenate([demos[0], demos[1]])[1:]]
    assert np.sum(np.diff(phases) < -0.5) == 1   # wrapped once, into the second cycle
    assert phases[-1] > 0.8
    spread = f.trajectory_spread(5, dofs=[2, 3])
    assert spread.shape == (5, 2) and np.all(spread >= 0)
    with pytest.raises(ValueError, match="robust"):
        EnsembleFilter(prim, mode="reference").step_all(demos[0][0])


def test_roughening_adds_the_weighted_particle_covariance():
    rng = np.random.default_rng(4)
    x2, w = rng.normal(size=(6, 2)), rng.normal(size=(6, 3))
    wts = rng.dirichlet(np.ones(6))
    idx = np.zeros(20000, dtype=np.int64)
    n2, nw = ensemble.roughen(x2, w, wts, idx, 0.5, rng)
    dev = w - wts @ w
    np.testing.assert_allclose(np.cov(nw - w[0], rowvar=False), 0.25 * (dev.T * wts) @ dev, atol=0.02)
    np.testing.assert_allclose((nw - w[0]).mean(axis=0), 0.0, atol=0.02)


def test_roughening_in_the_subspace_equals_the_direct_draw():
    rng = np.random.default_rng(5)
    v = np.linalg.qr(rng.normal(size=(30, 4)))[0]
    w = rng.normal(size=(12, 4)) @ v.T + 1.0
    x2, wts = rng.normal(size=(12, 2)), rng.dirichlet(np.ones(12))
    idx = np.arange(12)
    a = ensemble.roughen(x2, w, wts, idx, 0.3, np.random.default_rng(9))
    b = ensemble.roughen(x2, w, wts, idx, 0.3, np.random.default_rng(9), subspace=v)
    for p, q in zip(a, b):
        np.testing.assert_allclose(p, q, atol=1e-12)
