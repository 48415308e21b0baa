"""generator=promp: the speed filter is exact Gaussian conditioning; streaming equals batch; gating."""

import numpy as np
import pytest

from regen_bench.bip.basis import make_basis
from regen_bench.methods.generators.promp import ProMPConfig, ProMPGenerator
from regen_bench.methods.generators.promp_core import (SpeedFilter, condition_closed_form, fit_primitive,
                                                       speed_grid)
from regen_bench.methods.protocols import Generator
from regen_bench.pipeline.gating import GateConfig


def _demos(rng, n_demos=6, d_o=2, d_c=2):
    out = []
    for j in range(n_demos):
        n = 9 + j
        x = np.linspace(0.0, 1.0, n)[:, None]
        amp = 1.0 + 0.2 * rng.normal()
        obs = np.hstack([amp * np.sin(3 * x + k) for k in range(d_o)])
        ctl = np.hstack([amp * np.cos(2 * x + k) for k in range(d_c)])
        out.append(np.hstack([obs, ctl]) + 0.01 * rng.normal(size=(n, d_o + d_c)))
    return out


@pytest.fixture()
def prim():
    rng = np.random.default_rng(3)
    return fit_primitive(make_basis("gaussian", 4, 0.05), _demos(rng), [(0.0, 1.0)] * 6, 2, 7, 0.25, 1e-4, 1e-3)


def test_recursive_conditioning_equals_closed_form_gaussian_conditioning(prim):
    """After n frames the filter's posterior and log-likelihood under EVERY speed equal the batch formula
    mu + Sigma H^T (H Sigma H^T + R)^-1 (y - H mu) and log N(y; H mu, H Sigma H^T + R)."""
    y = _demos(np.random.default_rng(9), 1)[0][:, :2] * 1.1
    f = SpeedFilter(prim)
    for t in range(7):
        f.step(y[t])
    for a, speed in enumerate(prim.speeds):
        mean, cov, ll = condition_closed_form(prim, y[:7], speed)
        np.testing.assert_allclose(f.means[a], mean, atol=1e-10)
        np.testing.assert_allclose(f.covs[a], cov, atol=1e-10)
        assert f.loglik[a] == pytest.approx(ll, rel=1e-9)


def test_closed_form_matches_the_joint_gaussian_of_a_scalar_case():
    """One DOF pair, one basis function (phi = 1 everywhere): the textbook bivariate conditioning."""
    basis = make_basis("polynomial", 1)
    from regen_bench.methods.generators.promp_core import ProMPPrimitive

    cov = np.array([[2.0, 0.8], [0.8, 1.0]])
    p = ProMPPrimitive(basis, np.array([0.5, -1.0]), cov, np.array([0.5]), 1, np.array([0.1]))
    mean, post, ll = condition_closed_form(p, np.array([[1.5]]), 0.1)
    s = 2.0 + 0.5
    assert mean[1] == pytest.approx(-1.0 + 0.8 / s * (1.5 - 0.5))
    assert post[1, 1] == pytest.approx(1.0 - 0.8 ** 2 / s)
    assert ll == pytest.approx(-0.5 * (1.0 / s + np.log(s) + np.log(2 * np.pi)))


def test_the_maximum_likelihood_speed_finds_the_demonstrated_duration(prim):
    """A demo replayed exactly: the best speed is the grid point nearest its own 1 / (n - 1)."""
    demo = _demos(np.random.default_rng(3))[3]  # 12 steps
    f = SpeedFilter(prim)
    for t in range(8):
        _, best, _ = f.step(demo[t, :2])
    assert best == int(np.argmin(np.abs(np.log(prim.speeds) - np.log(1.0 / 11))))


def test_speed_grid_spans_the_demos_widened_by_the_margin():
    g = speed_grid([11, 21], 5, 0.25)
    assert g[0] == pytest.approx(1 / (1.25 * 20)) and g[-1] == pytest.approx(1.25 / 10)
    assert np.all(np.diff(np.log(g)) > 0)


class _Prep:
    """A small prepared-data stand-in: two classes, segments = whole recordings."""

    def __init__(self, rng):
        from regen_bench.data.types import Segment

        self.observed, self.controlled, self.segments, self.targets = [], [], [], []
        for r in range(8):
            d = _demos(rng, 1)[0] * (1 if r % 2 else -1)
            self.observed.append(d[:, :2])
            self.controlled.append(d[:, 2:])
            self.segments.append([Segment(0, len(d), r % 2)])
            self.targets.append(np.full(len(d), r % 2))
        self.class_names, self.class_cyclic = ("a", "b"), (False, False)


def test_streaming_step_equals_batch_and_gate_holds_when_unsure():
    rng = np.random.default_rng(5)
    prep = _Prep(rng)
    g = ProMPGenerator(ProMPConfig(n_speeds=5), GateConfig(0.6, 0.95))
    g.fit(prep, range(6))
    assert isinstance(g, Generator)
    x = prep.observed[7]
    probs = np.tile([0.1, 0.9], (len(x), 1))
    probs[:2] = [0.5, 0.5]  # unsure at first: nothing generated, the start pose is held
    start = np.array([0.3, -0.2])
    cmds, prims, phases = g.run(x, probs, start)
    g.reset(start)
    for t in range(len(x)):
        out = g.step(x[t], probs[t])
        np.testing.assert_array_equal(out.command, cmds[t])
        assert (out.primitive if out.primitive is not None else -1) == prims[t]
    assert list(prims[:2]) == [-1, -1] and np.all(cmds[:2] == start) and np.isnan(phases[:2]).all()
    assert np.all(prims[2:] == 1) and np.all(np.diff(phases[2:]) >= 0)
    # a causal generator: later frames do not change earlier commands
    x2 = x.copy()
    x2[6:] += 5.0
    np.testing.assert_array_equal(g.run(x2, probs, start)[0][:6], cmds[:6])
