"""Basis function models for Bayesian Interaction Primitives (thesis Sec. 2.1.4).

A DOF ``d`` at phase ``x`` is ``y_d(x) = phi(x)^T w_d`` with ``B`` basis functions ``phi``.
All evaluations are vectorised over an array of phases (no per-phase loops, no caches) and
return float64 arrays of shape ``(n_phases, B)``.

Conventions follow ``../shared/reference/intprim/README.md``: Gaussian ``scale`` is a
*variance*, centres are ``linspace(start, end, B)`` with ``end = 1.01`` by default, basis
functions are not normalised, and the polynomial basis is ``(2x - 1)^d``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BasisModel",
    "GaussianBasis",
    "SigmoidalBasis",
    "PolynomialBasis",
    "make_basis",
    "BASIS_KINDS",
]


def _phases(phases) -> np.ndarray:
    x = np.asarray(phases, dtype=np.float64)
    if x.ndim > 1:
        raise ValueError(f"phases: expected a scalar or 1-D array, found shape {x.shape}")
    return x.reshape(-1)


@dataclass(frozen=True)
class BasisModel:
    """Common interface of the basis models.

    Attributes
    ----------
    degree : int
        Number of basis functions ``B``.
    """

    degree: int

    kind: str = field(default="", init=False)

    def __post_init__(self) -> None:
        if int(self.degree) < 1:
            raise ValueError(f"degree: expected a positive integer, found {self.degree!r}")
        object.__setattr__(self, "degree", int(self.degree))

    @property
    def n_basis(self) -> int:
        """Number of basis functions ``B`` (= ``degree``)."""
        return self.degree

    def values(self, phases) -> np.ndarray:
        """Basis values. ``phases``: scalar or ``(n,)`` -> ``(n, B)`` (``n = 1`` for a scalar)."""
        raise NotImplementedError

    def derivatives(self, phases) -> np.ndarray:
        """d/dphase of the basis. ``phases``: scalar or ``(n,)`` -> ``(n, B)``."""
        raise NotImplementedError

    def evaluate(self, phase: float) -> tuple[np.ndarray, np.ndarray]:
        """Values and derivatives at one scalar phase -> ``((B,), (B,))`` (fast path of the filter)."""
        return self.values(phase)[0], self.derivatives(phase)[0]

    def project(self, phases, weights) -> np.ndarray:
        """Trajectory from DOF-major weights.

        ``phases`` ``(n,)``, ``weights`` ``(n_dofs * B,)`` -> ``(n, n_dofs)``.
        """
        w = np.asarray(weights, dtype=np.float64).reshape(-1, self.degree)
        return self.values(phases) @ w.T

    def describe(self) -> dict:
        """A small JSON-able description ``{"kind", "degree", "scale"}``."""
        return {"kind": self.kind, "degree": self.degree, "scale": getattr(self, "scale", None)}


@dataclass(frozen=True)
class _CentredBasis(BasisModel):
    scale: float = 0.02
    start: float = 0.0
    end: float = 1.01
    centers: np.ndarray = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not float(self.scale) > 0.0:
            raise ValueError(f"scale: expected a positive float, found {self.scale!r}")
        object.__setattr__(self, "scale", float(self.scale))
        c = np.linspace(float(self.start), float(self.end), self.degree)
        c.setflags(write=False)
        object.__setattr__(self, "centers", c)


@dataclass(frozen=True)
class GaussianBasis(_CentredBasis):
    """Gaussian radial basis ``phi_j(x) = exp(-(x - c_j)^2 / (2 scale))`` (``scale`` = variance)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "kind", "gaussian")

    def values(self, phases) -> np.ndarray:
        diff = _phases(phases)[:, None] - self.centers[None, :]
        return np.exp(-(diff * diff) / (2.0 * self.scale))

    def derivatives(self, phases) -> np.ndarray:
        diff = _phases(phases)[:, None] - self.centers[None, :]
        return -(diff / self.scale) * np.exp(-(diff * diff) / (2.0 * self.scale))

    def evaluate(self, phase: float) -> tuple[np.ndarray, np.ndarray]:
        diff = float(phase) - self.centers
        phi = np.exp(-(diff * diff) / (2.0 * self.scale))
        return phi, -(diff / self.scale) * phi


@dataclass(frozen=True)
class SigmoidalBasis(_CentredBasis):
    """Sigmoidal basis ``phi_j(x) = 1 / (1 + exp(-(x - c_j) / scale))``."""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "kind", "sigmoidal")

    def values(self, phases) -> np.ndarray:
        diff = _phases(phases)[:, None] - self.centers[None, :]
        return 1.0 / (1.0 + np.exp(-diff / self.scale))

    def derivatives(self, phases) -> np.ndarray:
        phi = self.values(phases)
        return phi * (1.0 - phi) / self.scale

    def evaluate(self, phase: float) -> tuple[np.ndarray, np.ndarray]:
        phi = 1.0 / (1.0 + np.exp(-(float(phase) - self.centers) / self.scale))
        return phi, phi * (1.0 - phi) / self.scale


@dataclass(frozen=True)
class PolynomialBasis(BasisModel):
    """Polynomial basis ``phi_d(x) = (2x - 1)^d``, ``d = 0..B-1`` (no centres, no scale)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "kind", "polynomial")

    def values(self, phases) -> np.ndarray:
        u = 2.0 * _phases(phases)[:, None] - 1.0
        return u ** np.arange(self.degree, dtype=np.float64)[None, :]

    def derivatives(self, phases) -> np.ndarray:
        # 2 d u^(d-1); the d = 0 column is exactly 0 (intprim yields NaN at x = 0.5 there).
        u = 2.0 * _phases(phases)[:, None] - 1.0
        out = np.zeros((u.shape[0], self.degree))
        if self.degree > 1:
            d = np.arange(1, self.degree, dtype=np.float64)[None, :]
            out[:, 1:] = 2.0 * d * u ** (d - 1.0)
        return out


_ALIASES = {
    "gaussian": GaussianBasis, "gauss": GaussianBasis,
    "sigmoidal": SigmoidalBasis, "sigm": SigmoidalBasis, "sigmoid": SigmoidalBasis,
    "polynomial": PolynomialBasis, "poly": PolynomialBasis,
}
BASIS_KINDS = ("gaussian", "sigmoidal", "polynomial")


def make_basis(kind: str, degree: int, scale: float | None = None, start: float = 0.0,
               end: float = 1.01) -> BasisModel:
    """Build a basis model by name.

    Parameters
    ----------
    kind : {"gaussian", "sigmoidal", "polynomial"} (also "gauss", "sigm", "poly")
    degree : int, number of basis functions B
    scale : float, Gaussian variance / sigmoid width (ignored for polynomial; default 0.02)
    start, end : centres are ``linspace(start, end, degree)`` (intprim default end 1.01)
    """
    try:
        cls = _ALIASES[str(kind).lower()]
    except KeyError:
        raise ValueError(f"kind: expected one of {sorted(_ALIASES)}, found {kind!r}") from None
    if cls is PolynomialBasis:
        return PolynomialBasis(degree)
    return cls(degree, scale=0.02 if scale is None else scale, start=start, end=end)


# the implementations share the interface's docstrings (with shapes)
for _cls in (GaussianBasis, SigmoidalBasis, PolynomialBasis):
    for _name in ("values", "derivatives", "evaluate"):
        _f = _cls.__dict__.get(_name)
        if _f is not None and not _f.__doc__:
            _f.__doc__ = getattr(BasisModel, _name).__doc__
del _cls, _name, _f
