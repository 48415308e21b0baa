import dataclasses

import numpy as np
import pytest

from regen_bench.bip import BipFilter, FactoredCovariance, fit_primitive, make_basis
from regen_bench.bip import ekf


def _demos(n=10, d=4, seed=0, cyclic=False):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        t = np.linspace(0, 1, int(rng.integers(35, 55)))
        a, s = 1 + 0.2 * rng.standard_normal(), 0.2 * rng.standard_normal()
        f = 2 * np.pi if cyclic else np.pi
        cols = [a * np.sin(f * t + k) + s * (k % 2) for k in range(d)]
        out.append(np.stack(cols, axis=1) + 0.01 * rng.standard_normal((t.size, d)))
    return out


@pytest.fixture(scope="module")
def prim():
    return fit_primitive(_demos(), make_basis("gaussian", 6, 0.03))


def test_pure_core_does_not_mutate(prim):
    f = BipFilter(prim, impl="dense")
    mean, cov = f.state_mean, f.state_covariance()
    m0, c0 = mean.copy(), cov.copy()
    pm, pc = ekf.predict(mean, cov, 1.0, 1e-8)
    assert pm is not mean and pc is not cov
    h = ekf.measurement_jacobian(prim.basis, 0.1, mean[2:], prim.n_dofs)
    y = np.ones(prim.n_dofs)
    act = np.arange(prim.n_dofs) < 2
    for out in (ekf.update_reference(pm, pc, h, y, np.ones(prim.n_dofs), act),
                ekf.update_robust(pm, pc, h[:2], y[:2], np.ones(2))):
        assert out[0] is not pm and out[1] is not pc
    np.testing.assert_array_equal(mean, m0)
    np.testing.assert_array_equal(cov, c0)


@pytest.mark.parametrize("impl", ["factored", "dense"])
def test_step_returns_copies(prim, impl):
    f = BipFilter(prim, observed_dofs=[0, 1], impl=impl)
    phase, w, cov = f.step(np.array([0.1, 0.2]))
    assert 0.0 <= phase <= 1.0 and w.shape == (prim.n_weights,)
    assert np.asarray(cov).shape == (prim.n_weights,) * 2
    before = f.weight_mean
    w[:] = 1e9
    np.asarray(cov)[:] = 1e9
    np.testing.assert_array_equal(f.weight_mean, before)
    assert np.all(np.abs(np.asarray(f.weight_covariance())) < 1e8)


def test_observation_forms_and_validation(prim):
    a, b = BipFilter(prim, [0, 1]), BipFilter(prim, [0, 1])
    y = np.array([0.3, -0.2, 5.0, 7.0])
    ra, rb = a.step(y), b.step(y[:2])
    assert ra.phase == rb.phase
    np.testing.assert_array_equal(ra.weight_mean, rb.weight_mean)
    with pytest.raises(ValueError, match="observation"):
        a.step(np.zeros(3))
    with pytest.raises(ValueError, match="mode"):
        BipFilter(prim, mode="fast")
    with pytest.raises(ValueError, match="observed_dofs"):
        BipFilter(prim, observed_dofs=[0, 9])
    with pytest.raises(ValueError, match="factored"):
        BipFilter(prim, mode="reference", impl="factored")


def test_impl_selection(prim):
    assert BipFilter(prim).impl == "factored"
    assert BipFilter(prim, mode="reference").impl == "dense"
    f = BipFilter(prim, cov_regularization=1e-6)
    assert f.impl == "dense"
    assert np.linalg.matrix_rank(f.state_covariance()) == 2 + prim.n_weights
    assert isinstance(BipFilter(prim).step(np.zeros(2)).weight_cov, FactoredCovariance)


def test_factored_equals_dense_and_noncontiguous_dofs(prim):
    obs = [0, 2]
    a, b = BipFilter(prim, obs, impl="factored"), BipFilter(prim, obs, impl="dense")
    test = _demos(n=1, seed=9)[0]
    for t in range(30):
        ra, rb = a.step(test[t]), b.step(test[t])
        assert abs(ra.phase - rb.phase) < 1e-12
    np.testing.assert_allclose(a.state_covariance(), b.state_covariance(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.state_mean, b.state_mean, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.weight_covariance().diagonal(), np.diag(b.weight_covariance()), atol=1e-12)


def test_generate_and_predict_current(prim):
    f = BipFilter(prim)
    test = _demos(n=1, seed=3)[0]
    for t in range(10):
        f.step(test[t])
    traj = f.generate(50)
    assert traj.shape == (50, prim.n_dofs)
    np.testing.assert_allclose(f.generate(1)[0], traj[0], rtol=1e-14)
    np.testing.assert_allclose(f.predict_current(), traj[0], rtol=1e-14)
    np.testing.assert_allclose(f.predict_current(dofs=[2, 3]), traj[0, 2:], rtol=1e-14)
    assert f.generate(10, phase_lookahead=0.1).shape == (10, prim.n_dofs)
    np.testing.assert_allclose(f.generation_domain(10, 0.1)[0], min(f.phase + 0.1, 1.0))
    f.reset()
    assert f.phase == 0.0 and f.n_steps == 0
    np.testing.assert_array_equal(f.weight_mean, prim.mean)


@pytest.mark.parametrize("impl", ["factored", "dense"])
def test_linear_model_equals_batch_gaussian_conditioning(impl):
    # with a known phase (zero phase variance, no process noise) the EKF is a linear Kalman
    # filter on the weights and must equal batch Gaussian conditioning
    prim = fit_primitive(_demos(n=12), make_basis("gaussian", 5, 0.03))
    prim = dataclasses.replace(prim, phase_velocity_var=0.0)
    f = BipFilter(prim, observed_dofs=[0, 1], impl=impl, phase_var=0.0, process_var=0.0)
    test = _demos(n=1, seed=5)[0]
    rows, ys = [], []
    b, d = prim.n_basis, prim.n_dofs
    for t in range(12):
        f.step(test[t, :2])
        phi = prim.basis.values(f.phase)[0]
        for k in range(2):
            r = np.zeros(d * b)
            r[k * b:(k + 1) * b] = phi
            rows.append(r)
            ys.append(test[t, k])
    h, y = np.array(rows), np.array(ys)
    r = np.diag(np.tile(prim.noise[:2], 12))
    s = h @ prim.cov @ h.T + r
    gain = np.linalg.solve(s, h @ prim.cov).T
    mean = prim.mean + gain @ (y - h @ prim.mean)
    cov = prim.cov - gain @ h @ prim.cov
    np.testing.assert_allclose(f.phase, min(12 * prim.phase_velocity_mean, 1.0), rtol=1e-12)
    np.testing.assert_allclose(f.weight_mean, mean, rtol=0, atol=1e-9 * np.abs(mean).max())
    np.testing.assert_allclose(np.asarray(f.weight_covariance()), cov, rtol=0, atol=1e-9 * np.abs(cov).max())


@pytest.mark.parametrize("impl", ["factored", "dense"])
def test_cyclic_health_10000_steps(impl):
    demos = _demos(n=8, d=2, cyclic=True)
    prim = fit_primitive(demos, make_basis("gaussian", 5, 0.03), cyclic=True)
    f = BipFilter(prim, observed_dofs=[0], impl=impl)
    rng = np.random.default_rng(1)
    period = 45
    wraps = 0
    last = 0.0
    for t in range(10_000):
        p = (t % period) / (period - 1)
        y = np.array([np.sin(2 * np.pi * p)]) + 0.01 * rng.standard_normal(1)
        phase, _, _ = f.step(y)
        wraps += phase < last - 0.5
        last = phase
    cov = f.state_covariance()
    assert np.all(np.isfinite(cov)) and np.all(np.isfinite(f.state_mean))
    assert np.max(np.abs(cov - cov.T)) <= 1e-14 * np.max(np.abs(cov))
    eig = np.linalg.eigvalsh(cov)
    assert eig.min() >= -1e-12 * eig.max()
    assert 0.0 <= f.phase <= 1.0
    assert wraps > 100  # the phase keeps cycling
