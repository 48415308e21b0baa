"""A library of Bayesian Interaction Primitives: one BIP per class (thesis 3.2.4).

Each class's demonstrations are its training segments (Seg/SegW) or whole
interactions (NoSeg) as ``[observed representation, controlled
representation]`` trajectories ``(n_steps, D_o + D_c)``: encoded ``z^o, z^c``
in the RWAE configurations, normalised joints in CL-only. The basis of each
primitive is chosen by an information criterion (thesis 4.2.2).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from regen_bench.bip import estimate_observation_noise, fit_primitive, make_basis, select_basis
from regen_bench.bip.ensemble_filter import check_members
from regen_bench.bip.options import FILTER_DEFAULTS, make_filter, validate_bip_config

__all__ = ["BipConfig", "PrimitiveLibrary", "SELECTIONS", "collect_demos", "collect_single", "build_library", "fit_noise",
           "fittable_candidates",
           "SINGLE_CLASS"]

#: the one class of a ``library: single`` library
SINGLE_CLASS = "all"
#: ``bip.selection`` values (see :class:`BipConfig`)
SELECTIONS = ("intprim", "bic", "cv")

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BipConfig:
    """BIP settings; ``candidates`` are ``(type, degree, scale)`` triples.

    filter, ensemble_init, ensemble_size, n_particles, resample_ratio, roughening, library:
    see :mod:`regen_bench.bip.options`; seed: of the sampling filters' random streams (the
    filter of primitive ``k`` uses ``SeedSequence([seed, k])``).

    selection: how the basis is chosen (:data:`SELECTIONS`): ``intprim`` (thesis/reference: AIC or
    BIC by ``criterion`` with a fixed residual variance of 0.05), ``bic`` (BIC with the residual
    variance estimated from the demos) or ``cv`` (basis size and noise scale by cross-validated
    controlled-agent MSE, :mod:`regen_bench.pipeline.library_cv`; inside the chosen cap the
    primitives choose as with ``intprim``).

    anchor: when a primitive starts, condition it once on every DOF, i.e. on the
    observed agent AND the controlled agent's current pose, which a robot knows
    (its own joint state; ``bip=anchored``). Off by default, the thesis's
    setting: the BIP observes the observed agent only, the controlled agent's
    per-subject offsets are unobservable and the BIP predicts the population
    mean for them.
    """

    mode: str = "robust"
    criterion: str = "aic"
    selection: str = "intprim"
    candidates: tuple = (("gaussian", 8, 0.02),)
    process_var: float = 1e-8
    noise_scale: float = 1.0
    controlled_noise: float = 1e4
    noise_floor: float = 1e-3
    anchor: bool = False
    filter: str = "ekf"
    ensemble_init: str = "demos"
    ensemble_size: int | None = None
    n_particles: int | None = None
    resample_ratio: float = 0.5
    roughening: float = 0.2
    library: str = "per_class"
    seed: int = 0

    def __post_init__(self):
        validate_bip_config({k: getattr(self, k) for k in FILTER_DEFAULTS})
        if self.mode not in ("robust", "reference"):
            raise ValueError(f"bip.mode must be 'robust' or 'reference', got {self.mode!r}")
        if self.criterion not in ("aic", "bic"):
            raise ValueError(f"bip.criterion must be 'aic' or 'bic', got {self.criterion!r}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"bip.selection must be one of {', '.join(SELECTIONS)}, got {self.selection!r}")
        if not self.candidates:
            raise ValueError("bip.candidates must list at least one [type, degree, scale]")


@dataclass
class PrimitiveLibrary:
    """One fitted primitive per class (``None`` where a class had fewer than 2 demos)."""

    primitives: tuple
    class_names: tuple[str, ...]
    cyclic: tuple[bool, ...]
    n_observed: int
    n_controlled: int
    config: BipConfig
    basis_choice: tuple = ()
    n_demos: tuple[int, ...] = ()
    selection: list = field(default_factory=list)

    @property
    def n_dofs(self) -> int:
        return self.n_observed + self.n_controlled

    @property
    def single(self) -> bool:
        """One primitive over all interactions: no classifier and no gate choose it."""
        return self.config.library == "single"

    def make_filter(self, k: int):
        """A fresh filter (``config.filter``) on primitive ``k`` observing the first
        ``n_observed`` DOFs; a sampling filter's stream is seeded by ``[config.seed, k]``."""
        prim = self.primitives[k]
        if prim is None:
            raise ValueError(f"class {self.class_names[k]!r} has no primitive (too few training demos)")
        c = self.config
        return make_filter(c.filter, prim, np.arange(self.n_observed), mode=c.mode, process_var=c.process_var,
                           noise_scale=c.noise_scale, controlled_noise=c.controlled_noise,
                           seed=np.random.SeedSequence([int(c.seed), int(k)]), ensemble_init=c.ensemble_init,
                           ensemble_size=c.ensemble_size, n_particles=c.n_particles,
                           resample_ratio=c.resample_ratio, roughening=c.roughening)


def collect_demos(segments: Sequence[Sequence], observed: Sequence[np.ndarray],
                  controlled: Sequence[np.ndarray], recordings: Sequence[int], n_classes: int):
    """Gather per-class demonstrations.

    segments: per recording, its segments (``start, stop, label, phase_span()``).
    observed, controlled: per recording ``(T_i, D_o)``, ``(T_i, D_c)`` representations.
    recordings: the recording indices to use (the training split).
    Returns ``(demos, offsets)``: per class a list of ``(n_steps, D_o + D_c)``
    arrays and their ``(start_phase, end_phase)``.
    """
    demos: list[list[np.ndarray]] = [[] for _ in range(n_classes)]
    offsets: list[list[tuple[float, float]]] = [[] for _ in range(n_classes)]
    for r in recordings:
        both = np.concatenate([observed[r], controlled[r]], axis=1)
        for seg in segments[r]:
            if seg.stop - seg.start < 3:
                continue
            demos[seg.label].append(both[seg.start:seg.stop])
            offsets[seg.label].append(tuple(float(v) for v in seg.phase_span()))
    return demos, offsets


def collect_single(demos: Sequence[Sequence[np.ndarray]], offsets: Sequence[Sequence[tuple]]):
    """``library: single``: every class's demonstrations pooled into one class -> ``(demos, offsets)``
    with one entry (a list of ``(n_steps, D)`` arrays and their phase spans)."""
    return [[d for per in demos for d in per]], [[o for per in offsets for o in per]]


SAMPLES_PER_BASIS = 2  # per-demo weight fits stay overdetermined (measured: the grid's 8-12 narrow
                       # Gaussians on 5-12-step segments took the quick CL Seg BIP MSE to 418 vs 1.6 hold)


def fittable_candidates(candidates, demos: Sequence[np.ndarray], offsets: Sequence[tuple] | None = None
                        ) -> list[tuple]:
    """The ``(type, degree, scale)`` candidates a class's demos ``(T_i, D)`` can fit: at most
    ``median(T_i / (end_i - start_i)) / SAMPLES_PER_BASIS`` basis functions (at least the smallest
    candidate), so BIC chooses among bases that do not interpolate each demonstration exactly.
    The steps are counted per covered phase (``offsets``: the demos' ``(start, end)`` spans,
    default ``(0, 1)``): a half-cycle demo of ``n`` steps sees about half the basis functions,
    so it counts as ``2 n``."""
    cands = [(str(t), int(deg), None if s is None else float(s)) for t, deg, s in candidates]
    sizes = [make_basis(t, degree=deg, scale=s).n_basis for t, deg, s in cands]
    spans = np.ones(len(demos)) if offsets is None else np.array([b - a for a, b in offsets], dtype=np.float64)
    limit = float(np.median([x.shape[0] / w for x, w in zip(demos, spans)])) / SAMPLES_PER_BASIS
    keep = [c for c, n in zip(cands, sizes) if n <= limit]
    return keep or [cands[int(np.argmin(sizes))]]


def build_library(demos: Sequence[Sequence[np.ndarray]], offsets: Sequence[Sequence[tuple]],
                  class_names: Sequence[str], cyclic: Sequence[bool], n_observed: int,
                  config: BipConfig) -> PrimitiveLibrary:
    """Fit one primitive per class, choosing its basis by ``config.criterion``."""
    prims, choices, counts, selection = [], [], [], []
    n_dofs = None
    for k, name in enumerate(class_names):
        d = list(demos[k])
        counts.append(len(d))
        if len(d) < 2:
            log.warning("class %s has %d training demos; no primitive", name, len(d))
            prims.append(None)
            choices.append(None)
            continue
        n_dofs = d[0].shape[1]
        cands = fittable_candidates(config.candidates, d, list(offsets[k]))
        if len(cands) > 1:  # selection bic: BIC with the residual variance estimated from the demos
            estimated = config.selection == "bic"
            basis, table = select_basis(d, candidates=cands, criterion="bic" if estimated else config.criterion,
                                        phase_offsets=list(offsets[k]), error_var=None if estimated else 0.05)
            for row in table:
                selection.append({"class": name, "kind": row.kind, "degree": int(row.degree),
                                  "scale": float(row.scale), "aic": float(row.aic), "bic": float(row.bic),
                                  "mse": float(np.mean(row.mse))})
        else:
            t, deg, s = cands[0]
            basis = make_basis(t, degree=deg, scale=s)
        if config.filter != "ekf":  # a size the demonstrations cannot fill fails here, not mid-evaluation
            check_members(config.filter, (config.ensemble_size if config.filter == "enkf" else config.n_particles)
                          or len(d), len(d), config.ensemble_init)
        noise = fit_noise(d, basis, list(offsets[k]), config.noise_floor)
        prim = fit_primitive(d, basis, phase_offsets=list(offsets[k]), cyclic=bool(cyclic[k]), noise=noise)
        prims.append(prim)
        choices.append(_describe_basis(basis))
    if n_dofs is None:
        raise ValueError("no class has at least 2 training demonstrations; cannot build a BIP library")
    return PrimitiveLibrary(primitives=tuple(prims), class_names=tuple(class_names),
                            cyclic=tuple(bool(c) for c in cyclic), n_observed=int(n_observed),
                            n_controlled=int(n_dofs - n_observed), config=config,
                            basis_choice=tuple(choices), n_demos=tuple(counts), selection=selection)


def fit_noise(demos, basis, offsets, floor: float) -> np.ndarray:
    """Per-DOF observation noise ``(n_dofs,)``: the basis-regression MSE over the demos
    (as the reference estimates it), floored at ``floor``: short segments fit exactly
    and a zero noise would make the innovation covariance singular."""
    return np.maximum(estimate_observation_noise(demos, basis, phase_offsets=offsets), float(floor))


def _describe_basis(basis) -> str:
    deg = getattr(basis, "degree", None)
    scale = getattr(basis, "scale", None)
    return f"{basis.kind}({deg}{'' if scale is None else f', {scale:g}'})"
