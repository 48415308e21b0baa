"""The BIP filter and library options of a run (``bip.*``), their checks and the filter factory.

Options (defaults reproduce the thesis; each departure is one override away):

* ``filter``: ``ekf`` (thesis) | ``enkf`` (ensemble BIP) | ``pf`` (particle filter);
* ``ensemble_init``: ``demos`` (the training demonstrations' weights) | ``prior`` (draws of the
  fitted prior), for ``enkf`` and ``pf``;
* ``ensemble_size`` (``enkf``) / ``n_particles`` (``pf``): members, null = the number of
  demonstrations (with ``demos``: at least that number; demos are cycled);
* ``resample_ratio``, ``roughening`` (``pf``);
* ``library``: ``per_class`` (thesis: one primitive per class, gated by the classifier) |
  ``single`` (one primitive over all training interactions, no classifier and no gate;
  valid only with ``segmentation=noseg``).

No Hydra here: the checks read plain dicts (:func:`bip_config_problems`, called by
:mod:`regen_bench.validation` before a cell loads anything).
"""
from __future__ import annotations

import numpy as np

__all__ = ["FILTERS", "LIBRARIES", "FILTER_DEFAULTS", "bip_config_problems", "library_problems",
           "validate_bip_config",
           "filter_settings", "make_filter"]

FILTERS = ("ekf", "enkf", "pf")
LIBRARIES = ("per_class", "single")
#: the options of this module at their defaults (absent keys mean these)
FILTER_DEFAULTS = {"filter": "ekf", "ensemble_init": "demos", "ensemble_size": None, "n_particles": None,
                   "resample_ratio": 0.5, "roughening": 0.2, "library": "per_class"}
#: which options each filter reads (the others are ignored, and stay out of cache keys)
_READS = {"ekf": (), "enkf": ("ensemble_init", "ensemble_size"),
          "pf": ("ensemble_init", "n_particles", "resample_ratio", "roughening")}


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def bip_config_problems(bip: dict, setting: str | None = None) -> list[str]:
    """Problems of the filter/library options of ``bip`` (one line each, naming the option).

    ``setting``: the segmentation setting (``seg`` | ``segw`` | ``noseg``), for ``library``.
    """
    out = []
    b = {**FILTER_DEFAULTS, **{k: v for k, v in bip.items() if k in FILTER_DEFAULTS}}
    if b["filter"] not in FILTERS:
        out.append(f"bip.filter: expected one of {', '.join(FILTERS)}, got {b['filter']!r}")
    if b["ensemble_init"] not in ("demos", "prior"):
        out.append(f"bip.ensemble_init: expected one of demos, prior, got {b['ensemble_init']!r}")
    for key in ("ensemble_size", "n_particles"):
        v = b[key]
        if v is not None and (not _is_int(v) or v < 2):
            out.append(f"bip.{key}: expected an integer >= 2 or null (the number of demonstrations), got {v!r}")
    r = b["resample_ratio"]
    if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 < r <= 1:
        out.append(f"bip.resample_ratio: expected a number in (0, 1], got {r!r}")
    h = b["roughening"]
    if isinstance(h, bool) or not isinstance(h, (int, float)) or not h >= 0:
        out.append(f"bip.roughening: expected a number >= 0, got {h!r}")
    if b["library"] not in LIBRARIES:
        out.append(f"bip.library: expected one of {', '.join(LIBRARIES)}, got {b['library']!r}")
    return out + library_problems(b, setting)


def library_problems(bip: dict, setting: str | None) -> list[str]:
    """The cross-option check: ``library: single`` needs whole interactions (``noseg``)."""
    if bip.get("library") == "single" and setting is not None and setting != "noseg":
        return [f"bip.library: single (one primitive over whole interactions, no classifier, no gate) "
                f"expected segmentation=noseg, got segmentation setting {setting!r}"]
    return []


def validate_bip_config(bip: dict, setting: str | None = None) -> dict:
    """Raise ``ValueError`` listing :func:`bip_config_problems`; return ``bip`` when valid."""
    problems = bip_config_problems(bip, setting)
    if problems:
        raise ValueError("; ".join(problems))
    return bip


def filter_settings(bip: dict) -> dict:
    """The filter/library options that change results: ``filter`` and what it reads, and
    ``library``, each only when it differs from :data:`FILTER_DEFAULTS` (so configurations
    from before these options existed keep their cache keys)."""
    b = {**FILTER_DEFAULTS, **{k: v for k, v in bip.items() if k in FILTER_DEFAULTS}}
    keys = ("filter",) + _READS.get(b["filter"], ()) + ("library",)
    return {k: b[k] for k in keys if b[k] != FILTER_DEFAULTS[k]}


def make_filter(kind: str, primitive, observed_dofs, *, mode: str = "robust", process_var: float = 1e-8,
                noise_scale: float = 1.0, controlled_noise: float = 1e4, seed=0, ensemble_init: str = "demos",
                ensemble_size: int | None = None, n_particles: int | None = None,
                resample_ratio: float = 0.5, roughening: float = 0.2):
    """A fresh filter of ``kind`` (:data:`FILTERS`) on ``primitive``; ``seed`` seeds the sampling
    filters' numpy Generator (an int or a ``SeedSequence``; the EKF draws nothing)."""
    from .ensemble_filter import EnsembleFilter, ParticleFilter
    from .filter import BipFilter

    common = dict(observed_dofs=observed_dofs, mode=mode, process_var=process_var, noise_scale=noise_scale,
                  controlled_noise=controlled_noise)
    if kind == "ekf":
        return BipFilter(primitive, **common)
    if kind == "enkf":
        return EnsembleFilter(primitive, n_members=ensemble_size, init=ensemble_init, seed=seed, **common)
    if kind == "pf":
        return ParticleFilter(primitive, n_members=n_particles, init=ensemble_init, seed=seed,
                              resample_ratio=resample_ratio, roughening=roughening, **common)
    raise ValueError(f"bip.filter: expected one of {', '.join(FILTERS)}, got {kind!r}")
