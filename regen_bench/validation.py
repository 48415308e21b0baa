"""Fail fast: check every value a cell reads before any data are loaded or any network trained.

:func:`validate_config` takes the resolved configuration as plain dicts (no
Hydra here; :func:`resolve_config` turns a DictConfig into them and reports a
missing ``???`` value by its key) and raises one :class:`ConfigError` listing
every problem, one line each, in the form
``<key>: expected <allowed values>, got <given value>``.

The checks are a table, :data:`CHECKS`: config group -> list of checks
(``""`` is the top level). A check is either

- a :class:`Rule` on one key of the group, built by :func:`one_of`,
  :func:`number`, :func:`flag`, :func:`text` or :func:`optional_list`; or
- a function ``(group: dict, config: dict) -> iterable of problem strings`` for
  checks that read several keys (BIP candidates, search space, loader options
  and paths).

Adding an option is one line in its group's list, e.g.::

    one_of("filter", ("ekf", "enkf", "pf"), optional=True),              # in CHECKS["bip"]
    number("ensemble_size", low=2, integer=True, optional=True),          # in CHECKS["bip"]
    one_of("frame", ("recorded", "agent", "robot"), optional=True),       # in CHECKS["data"]

(``optional=True``: the key may be absent; ``nullable=True``: it may be
``null``). A new cross-key check is a small function appended the same way.
A ``data`` key that is not a keyword of its loader (like ``target_fps``) must
also be listed in :data:`regen_bench.cell.DATA_META_KEYS`, or the loader-option
check reports it as unknown. ``tests/test_validation.py`` fails for any key of
any YAML under ``conf/`` that has no check here.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from regen_bench.bip.options import FILTERS, LIBRARIES
from regen_bench.data.frames import FRAMES, UP_AXES
from regen_bench.data.loaders import LOADERS, loader_options
from regen_bench.data.prepare import SEGMENT_SOURCES, ZCV_METHODS
from regen_bench.methods.options import RECOGNIZER_KINDS, generator_rules, recognizer_problems
from regen_bench.tracking.records import LEARNING_CURVES

__all__ = ["ConfigError", "Rule", "CHECKS", "one_of", "number", "flag", "text", "optional_list",
           "resolve_config", "validate_config", "config_problems"]


class ConfigError(ValueError):
    """A configuration value a cell would read is missing or not allowed (the message names the key)."""


@dataclass(frozen=True)
class Rule:
    """One key of a group: ``test(value)`` must hold; ``expected`` says what is allowed."""

    key: str
    test: Callable[[Any], bool]
    expected: str
    optional: bool = False
    nullable: bool = False

    def problems(self, group: dict, prefix: str) -> list[str]:
        name = f"{prefix}{self.key}"
        if self.key not in group:
            return [] if self.optional else [f"{name}: missing; expected {self.expected}"]
        value = group[self.key]
        if value is None and self.nullable:
            return []
        if value is None or not self.test(value):
            return [f"{name}: expected {self.expected}{' or null' if self.nullable else ''}, got {value!r}"]
        return []


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def one_of(key: str, values: Iterable, **kw) -> Rule:
    """The value is one of ``values``."""
    values = tuple(values)
    return Rule(key, lambda v: v in values, "one of " + ", ".join(map(str, values)), **kw)


def number(key: str, low: float | None = None, high: float | None = None, *, integer: bool = False,
           low_open: bool = False, high_open: bool = False, **kw) -> Rule:
    """A finite number (an int when ``integer``) in ``[low, high]`` (open ends with ``*_open``)."""
    def test(v) -> bool:
        if not (_is_int(v) if integer else _is_number(v)):
            return False
        if low is not None and (v <= low if low_open else v < low):
            return False
        return high is None or (v < high if high_open else v <= high)

    kind = "an integer" if integer else "a number"
    if low is not None and high is not None:
        bounds = f" in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    elif low is not None:
        bounds = f" {'>' if low_open else '>='} {low}"
    elif high is not None:
        bounds = f" {'<' if high_open else '<='} {high}"
    else:
        bounds = ""
    return Rule(key, test, kind + bounds, **kw)


def flag(key: str, **kw) -> Rule:
    """true or false."""
    return Rule(key, lambda v: isinstance(v, bool), "true or false", **kw)


def text(key: str, pattern: str | None = None, expected: str = "a non-empty string", **kw) -> Rule:
    """A non-empty string (matching ``pattern`` in full when given)."""
    return Rule(key, lambda v: isinstance(v, str) and bool(v) and (pattern is None or bool(re.fullmatch(pattern, v))),
                expected, **kw)


def optional_list(key: str, expected: str = "a non-empty list of DOF names or indices") -> Rule:
    """null, or a non-empty list of strings / non-negative ints."""
    def test(v) -> bool:
        return isinstance(v, (list, tuple)) and len(v) > 0 and all(
            (isinstance(x, str) and x) or (_is_int(x) and x >= 0) for x in v)

    return Rule(key, test, expected, optional=True, nullable=True)


# --- cross-key checks --------------------------------------------------------------------------

def _bip_candidates(group: dict, config: dict) -> Iterable[str]:
    from regen_bench.bip.basis import _ALIASES

    cands = group.get("candidates")
    if not isinstance(cands, (list, tuple)) or not cands:
        yield f"bip.candidates: expected a non-empty list of [type, degree, scale], got {cands!r}"
        return
    for i, c in enumerate(cands):
        where = f"bip.candidates[{i}]"
        if not isinstance(c, (list, tuple)) or len(c) != 3:
            yield f"{where}: expected [type, degree, scale], got {c!r}"
            continue
        kind, degree, scale = c
        if str(kind).lower() not in _ALIASES:
            yield f"{where}: type expected one of {', '.join(sorted(_ALIASES))}, got {kind!r}"
            continue
        if not _is_int(degree) or degree < 1:
            yield f"{where}: degree expected an integer >= 1, got {degree!r}"
        if str(kind).lower() not in ("polynomial", "poly") and not (_is_number(scale) and scale > 0):
            yield f"{where}: scale expected a number > 0 for a {kind} basis, got {scale!r}"


def _bip_library(group: dict, config: dict) -> Iterable[str]:
    from regen_bench.bip.options import library_problems

    seg = config.get("segmentation")
    return library_problems(group, seg.get("setting") if isinstance(seg, dict) else None)


#: domain bounds the networks can use: (lowest low, highest high, integer?)
SPACE_LIMITS = {"lr": (0.0, None, False), "dropout": (0.0, 1.0, False), "latent_dim": (1, None, True),
                "lam": (0.0, None, False)}
REQUIRED_DOMAINS = ("lr", "dropout")


def _tuning_space(group: dict, config: dict) -> Iterable[str]:
    from regen_bench.tuning.space import parse_space

    space = group.get("space")
    if not isinstance(space, dict) or not space:
        yield f"tuning.space: expected a mapping name -> {{low, high, type, log}}, got {space!r}"
        return
    try:
        domains = parse_space(space)
    except (ValueError, TypeError, KeyError) as exc:
        yield str(exc) if str(exc).startswith("tuning.space") else f"tuning.space: {exc}"
        return
    for name in REQUIRED_DOMAINS:
        if name not in space:
            yield f"tuning.space.{name}: missing; the networks read it (expected {{low, high, type}})"
    for d in domains:
        low, high, integer = SPACE_LIMITS.get(d.name, (None, None, False))
        if low is not None and (d.low < low or (d.name == "lr" and d.low <= 0)):
            yield f"tuning.space.{d.name}.low: expected {'> ' if d.name == 'lr' else '>= '}{low}, got {d.low}"
        if high is not None and d.high >= high:
            yield f"tuning.space.{d.name}.high: expected < {high}, got {d.high}"
        if integer and d.type != "int":
            yield f"tuning.space.{d.name}.type: expected int, got {d.type!r}"


def _data_options(group: dict, config: dict) -> Iterable[str]:
    import inspect

    from regen_bench.cell import DATA_META_KEYS

    loader = group.get("loader")
    if loader not in LOADERS:
        return  # reported by the loader rule
    params = inspect.signature(LOADERS[loader]).parameters
    options = {k: v for k, v in group.items() if k not in DATA_META_KEYS}
    unknown = sorted(set(options) - set(loader_options(loader)))  # + frame, up_axis, label_map
    if unknown:
        yield (f"data.{unknown[0]}: not an option of loader {loader!r}; expected one of "
               f"{', '.join(loader_options(loader))}, got {sorted(options)}")
    for name, p in params.items():
        if p.default is inspect.Parameter.empty and name not in options:
            yield f"data.{name}: missing; loader {loader!r} needs it (e.g. data.{name}=...)"
    for key, is_ok, what in (("path", Path.is_file, "an existing file"), ("root", Path.is_dir, "an existing folder")):
        value = options.get(key)
        if value is not None and not is_ok(Path(str(value))):
            yield f"data.{key}: expected {what}, got {value!r} (not found; relative paths start at the working directory)"


CHECKS: dict[str, list] = {
    "": [number("seed", low=0, integer=True),
         text("device", r"cpu|cuda(:\d+)?|mps", "cpu, cuda, cuda:<index> or mps"),
         flag("cache"), one_of("networks", ("train", "reference"), optional=True),  # = reference_nets.NETWORK_SOURCES
         number("torch_threads", low=1, integer=True, optional=True),
         number("max_parallel_cells", low=1, integer=True, optional=True),
         text("sweep_name", r"[^/\\.][^/\\]*", "a folder name (no '/', not starting with '.')"),
         flag("progress", optional=True), flag("force", optional=True)],
    "paths": [text("results"), text("sweeps"), text("networks", optional=True)],
    "evaluation": [number("outer_folds", low=1, integer=True), one_of("outer_search", ("each", "first"))],
    "records": [one_of("learning_curves", LEARNING_CURVES, optional=True)],
    "profile": [text("name"), number("epochs", low=1, integer=True), number("batch_size", low=1, integer=True),
                number("n_trials", low=1, integer=True), number("n_folds", low=2, integer=True),
                number("test_fraction", low=0, high=1, low_open=True, high_open=True),
                number("refit_seeds", low=1, integer=True),
                number("patience", low=1, integer=True, optional=True, nullable=True),
                number("max_recordings", low=2, integer=True, optional=True, nullable=True),
                flag("preview", optional=True)],
    "model": [text("name"), one_of("kind", RECOGNIZER_KINDS),
              number("hidden", low=1, integer=True, optional=True), flag("latent", optional=True),
              one_of("recon", ("sum", "mean"), optional=True), one_of("imq_scale", ("raw", "dim"), optional=True),
              # = regen_bench.nets.agents.AGENT_LAYER_MODES (literal here: validation runs before torch loads)
              one_of("agent_layers", ("auto", "always", "never"), optional=True),
              # = regen_bench.nets.inputs.INPUT_MODES (literal: validation runs before torch loads)
              one_of("input", ("absolute", "displacement", "both"), optional=True),
              number("cls_weight", low=0, low_open=True, optional=True), recognizer_problems],
    "generator": generator_rules(),  # regen_bench.methods.options
    "segmentation": [text("name"), one_of("setting", ("seg", "segw", "noseg")),
                     number("zcv_threshold", low=0, low_open=True, optional=True, nullable=True),
                     one_of("segment_source", SEGMENT_SOURCES, optional=True),
                     one_of("zcv_method", ZCV_METHODS, optional=True),
                     Rule("label_file", lambda v: isinstance(v, str) and Path(v).is_file(),
                          "an existing label file (regen-data segment --out FILE)", optional=True, nullable=True)],
    "bip": [one_of("mode", ("robust", "reference")), one_of("criterion", ("aic", "bic")),
            one_of("selection", ("intprim", "bic", "cv"), optional=True),  # = pipeline.library.SELECTIONS
            number("process_var", low=0), number("noise_scale", low=0, low_open=True),
            number("controlled_noise", low=0, low_open=True), number("noise_floor", low=0, optional=True),
            flag("anchor", optional=True), _bip_candidates,
            # filters and library (regen_bench.bip.options)
            one_of("filter", FILTERS, optional=True), one_of("ensemble_init", ("demos", "prior"), optional=True),
            number("ensemble_size", low=2, integer=True, optional=True, nullable=True),
            number("n_particles", low=2, integer=True, optional=True, nullable=True),
            number("resample_ratio", low=0, high=1, low_open=True, optional=True),
            number("roughening", low=0, optional=True), one_of("library", LIBRARIES, optional=True), _bip_library],
    "gating": [number("y_threshold", low=0, high=1), number("delta_threshold", low=0, high=1)],
    "tuning": [one_of("sampler", ("random",)), text("storage", optional=True, nullable=True),
               flag("batched", optional=True), one_of("refit_epochs", ("search", "full"), optional=True),
               _tuning_space],
    "data": [text("name"), one_of("loader", sorted(LOADERS)), number("target_fps", low=0, low_open=True),
             optional_list("observed_dofs"), optional_list("controlled_dofs"),
             number("interpolate_gaps", low=0, integer=True, optional=True), flag("allow_pickle", optional=True),
             number("n_recordings", low=2, integer=True, optional=True), flag("artifacts", optional=True),
             number("seed", low=0, integer=True, optional=True),
             number("fps", low=0, low_open=True, optional=True),
             one_of("frame", FRAMES, optional=True, nullable=True),
             one_of("up_axis", UP_AXES, optional=True, nullable=True),
             Rule("label_map", lambda v: isinstance(v, dict), "a mapping {from: to}", optional=True, nullable=True),
             _data_options],
}


def config_problems(config: dict, checks: dict[str, list] | None = None) -> list[str]:
    """Every problem of ``config`` (plain dicts) under ``checks`` (default :data:`CHECKS`), in table order."""
    problems: list[str] = []
    for group_name, group_checks in (CHECKS if checks is None else checks).items():
        group = config if not group_name else config.get(group_name)
        prefix = f"{group_name}." if group_name else ""
        if not isinstance(group, dict):
            problems.append(f"{group_name}: missing config group (expected a mapping, got {group!r})")
            continue
        for check in group_checks:
            found = check.problems(group, prefix) if isinstance(check, Rule) else list(check(group, config))
            problems.extend(found)
    return problems


def validate_config(config: dict) -> dict:
    """Raise :class:`ConfigError` listing every problem of ``config``; return it unchanged when valid."""
    problems = config_problems(config)
    if problems:
        raise ConfigError(f"invalid configuration ({len(problems)} problem{'s' if len(problems) > 1 else ''}): "
                          + "; ".join(problems))
    return config


def resolve_config(cfg) -> dict:
    """A DictConfig -> plain dicts, resolved; a ``???`` or unresolvable value raises :class:`ConfigError`."""
    from omegaconf import OmegaConf
    from omegaconf.errors import InterpolationResolutionError, MissingMandatoryValue

    if "hydra" in cfg:  # Hydra's own node is Hydra's business
        cfg = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    try:
        return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    except MissingMandatoryValue as exc:
        key = exc.full_key
        raise ConfigError(f"{key}: no value given (??? in the config); set it, e.g. {key}=...") from None
    except InterpolationResolutionError as exc:
        raise ConfigError(f"{exc.full_key}: cannot resolve its interpolation ({exc.msg})") from None
