"""The search space (thesis Table A.1) and resume-safe random sampling.

A trial's parameters are a pure function of ``(seed, trial_index)``, so a
restarted study proposes exactly the parameters an uninterrupted one would,
and every cell with the same run seed sees the same candidate set (thesis
Appendix A: "the set of randomly chosen hyper-parameters was the same for
all configurations"). Each parameter has its own stream, keyed by its name,
so a network that searches only some parameters (the classifier: lr and
dropout) draws the same values for them as one that searches them all.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Mapping

import numpy as np
import optuna

__all__ = ["Domain", "parse_space", "sample_params", "to_distributions", "restrict_space",
           "CLASSIFIER_PARAMS"]

#: Table A.1 parameters the separate classifier reads (it has no latent space and no MMD).
CLASSIFIER_PARAMS = ("dropout", "lr")


@dataclass(frozen=True)
class Domain:
    """One hyper-parameter domain: ``[low, high]``, ``int`` or ``float``, optionally log-uniform."""

    name: str
    low: float
    high: float
    type: str = "float"
    log: bool = False

    def __post_init__(self):
        if self.type not in ("int", "float"):
            raise ValueError(f"tuning.space.{self.name}.type must be 'int' or 'float', got {self.type!r}")
        if not self.low <= self.high:
            raise ValueError(f"tuning.space.{self.name}: low {self.low} > high {self.high}")
        if self.log and self.low <= 0:
            raise ValueError(f"tuning.space.{self.name}: log domain needs low > 0, got {self.low}")


def parse_space(space: Mapping[str, Mapping]) -> tuple[Domain, ...]:
    """``{name: {low, high, type, log}}`` -> domains, in name order."""
    out = []
    for name in sorted(space):
        spec = dict(space[name])
        unknown = set(spec) - {"low", "high", "type", "log"}
        if unknown:
            raise ValueError(f"tuning.space.{name}: unknown keys {sorted(unknown)}; expected low, high, type, log")
        out.append(Domain(name=name, low=float(spec["low"]), high=float(spec["high"]),
                          type=str(spec.get("type", "float")), log=bool(spec.get("log", False))))
    return tuple(out)


def sample_params(space: tuple[Domain, ...], seed: int, trial_index: int) -> dict:
    """Parameters of trial ``trial_index``: uniform (or log-uniform) draws, one stream per parameter."""
    params = {}
    for d in space:
        u = np.random.default_rng([int(seed), int(trial_index), 0xA1, zlib.crc32(d.name.encode())]).random()
        if d.type == "int":
            params[d.name] = int(math.floor(d.low + u * (d.high - d.low + 1)))
            params[d.name] = min(params[d.name], int(d.high))
        elif d.log:
            params[d.name] = float(math.exp(math.log(d.low) + u * (math.log(d.high) - math.log(d.low))))
        else:
            params[d.name] = float(d.low + u * (d.high - d.low))
    return params


def to_distributions(space: tuple[Domain, ...]) -> dict:
    """Optuna distributions for recording trials."""
    return {d.name: (optuna.distributions.IntDistribution(int(d.low), int(d.high)) if d.type == "int"
                     else optuna.distributions.FloatDistribution(d.low, d.high, log=d.log))
            for d in space}


def restrict_space(space: Mapping[str, Mapping], names) -> dict:
    """The sub-space of ``space`` (``{name: domain}``) holding only ``names``, in name order."""
    missing = sorted(set(names) - set(space))
    if missing:
        raise ValueError(f"tuning.space: missing {missing}; found {sorted(space)}")
    return {k: space[k] for k in sorted(names)}
