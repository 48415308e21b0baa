import numpy as np
import pytest

from regen_bench.bip import GaussianBasis, PolynomialBasis, SigmoidalBasis, make_basis

BASES = [make_basis("gaussian", 8, 0.02), make_basis("sigmoidal", 8, 0.05), make_basis("polynomial", 6)]


@pytest.mark.parametrize("basis", BASES, ids=lambda b: b.kind)
def test_shapes_and_derivatives(basis):
    x = np.linspace(0.0, 1.0, 37)
    phi, dphi = basis.values(x), basis.derivatives(x)
    assert phi.shape == dphi.shape == (37, basis.n_basis) and phi.dtype == np.float64
    h = 1e-6
    fd = (basis.values(x + h) - basis.values(x - h)) / (2 * h)
    assert np.max(np.abs(fd - dphi)) <= 1e-6 * max(1.0, np.max(np.abs(dphi)))
    v, d = basis.evaluate(0.37)
    np.testing.assert_allclose(v, basis.values(0.37)[0], rtol=1e-15, atol=0)
    np.testing.assert_allclose(d, basis.derivatives([0.37])[0], rtol=1e-15, atol=1e-300)
    w = np.arange(3 * basis.n_basis, dtype=float)
    assert basis.project(x, w).shape == (37, 3)


def test_conventions():
    g = make_basis("gauss", 8, 0.02)
    assert isinstance(g, GaussianBasis)
    np.testing.assert_array_equal(g.centers, np.linspace(0, 1.01, 8))
    np.testing.assert_allclose(g.values(0.3)[0], np.exp(-(0.3 - g.centers) ** 2 / 0.04))
    assert isinstance(make_basis("sigm", 4, 0.1), SigmoidalBasis)
    p = make_basis("poly", 4)
    assert isinstance(p, PolynomialBasis)
    np.testing.assert_allclose(p.values(0.75)[0], [1, 0.5, 0.25, 0.125])
    assert p.derivatives(0.5)[0, 0] == 0.0  # the reference's NaN here is a defect
    assert np.all(np.isfinite(p.derivatives(np.linspace(0, 1, 101))))


def test_validation():
    with pytest.raises(ValueError, match="kind"):
        make_basis("fourier", 5)
    with pytest.raises(ValueError, match="degree"):
        make_basis("gaussian", 0)
    with pytest.raises(ValueError, match="scale"):
        make_basis("gaussian", 5, -1.0)
    with pytest.raises(ValueError, match="phases"):
        BASES[0].values(np.zeros((2, 2)))
