import numpy as np
import pytest

from regen_bench.bip import (estimate_observation_noise, fit_primitive, fit_weights, make_basis,
                             select_basis)
from regen_bench.bip.selection import basis_candidates


def _demos(n=8, d=4, seed=0, lo=30, hi=50):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        t = np.linspace(0, 1, int(rng.integers(lo, hi)))
        a = 1 + 0.2 * rng.standard_normal()
        out.append(np.stack([a * np.sin((k + 1) * np.pi * t) + 0.01 * rng.standard_normal(t.size)
                             for k in range(d)], axis=1))
    return out


def test_fit_shapes_and_prior():
    demos = _demos()
    basis = make_basis("gaussian", 6, 0.03)
    prim = fit_primitive(demos, basis)
    assert prim.weights.shape == (8, 24) and prim.mean.shape == (24,) and prim.cov.shape == (24, 24)
    np.testing.assert_allclose(prim.cov, np.cov(prim.weights, rowvar=False))
    assert np.linalg.matrix_rank(prim.cov) <= 7
    assert prim.noise.shape == (4,) and np.all(prim.noise > 0)
    np.testing.assert_allclose(prim.phase_velocity_mean, np.mean([1 / len(d) for d in demos]))
    np.testing.assert_allclose(prim.phase_velocity_var, np.var([1 / len(d) for d in demos]))
    assert prim.mean_trajectory(50).shape == (50, 4)
    mean, lo, hi = prim.probability_distribution(20)
    assert mean.shape == lo.shape == hi.shape == (20, 4) and np.all(hi >= lo)
    with pytest.raises(ValueError):
        prim.weights[0, 0] = 1.0  # read-only


def test_phase_offsets():
    demos = _demos(n=4)
    basis = make_basis("gaussian", 6, 0.03)
    off = [(0.0, 1.0), (0.5, 1.0), (0.0, 0.5), (0.0, 1.0)]
    prim = fit_primitive(demos, basis, phase_offsets=off, cyclic=True)
    # a partial demo: posterior mean under the complete demos' (0 and 3) prior, not least squares
    from regen_bench.bip.demos import fit_partial_weights
    np.testing.assert_allclose(prim.weights[1], fit_partial_weights(
        demos[1], basis, np.linspace(0.5, 1, len(demos[1])), prim.weights[[0, 3]], prim.noise))
    np.testing.assert_allclose(prim.weights[0], fit_weights(demos[0], basis))
    vel = np.array([(b - a) / len(d) for (a, b), d in zip(off, demos)])
    np.testing.assert_allclose(prim.phase_velocity_mean, vel.mean())
    assert prim.cyclic
    with pytest.raises(ValueError, match="phase_offsets"):
        fit_primitive(demos, basis, phase_offsets=[(0, 1)] * 3)
    with pytest.raises(ValueError, match="phase_offsets"):
        fit_primitive(demos, basis, phase_offsets=[(0.6, 0.5)] * 4)


def test_noise_scale_and_validation():
    demos = _demos()
    basis = make_basis("gaussian", 6, 0.03)
    n1 = estimate_observation_noise(demos, basis)
    np.testing.assert_allclose(estimate_observation_noise(demos, basis, scale=3.0), 3 * n1)
    with pytest.raises(ValueError, match=r"demos\[1\]"):
        fit_primitive([demos[0], demos[1][:, :2]], basis)
    with pytest.raises(ValueError, match="NaN"):
        fit_primitive([np.full((5, 2), np.nan)], basis)


def test_select_basis():
    demos = _demos()
    cands = basis_candidates([4, 8], [0.02, 0.05])
    assert [c[0] for c in cands] == ["polynomial"] * 2 + ["gaussian"] * 4 + ["sigmoidal"] * 4
    for crit in ("aic", "bic"):
        best, table = select_basis(demos, cands, criterion=crit)
        scores = [getattr(r, crit) for r in table]
        assert len(table) == len(cands)
        assert (best.kind, best.degree) == (table[int(np.argmin(scores))].kind, table[int(np.argmin(scores))].degree)
    with pytest.raises(ValueError, match="criterion"):
        select_basis(demos, cands, criterion="mdl")
