"""Generators by name: the built-in ones and ``generator.factory: "package.module:callable"``.

A factory takes a :class:`GeneratorContext` and returns an unfitted
:class:`~regen_bench.methods.protocols.Generator`; the cell then calls its
``fit(prep, train)`` on the training split. A generator that needs a cached
training stage (the regressor's Optuna search) declares it in
:data:`GENERATOR_STAGES`; the stage's model of the refit seed arrives in
``GeneratorContext.trained``. (``generator=bip`` is the gated BIP library of
:mod:`regen_bench.cell` itself, not built here.)
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Callable

from regen_bench.pipeline.gating import GateConfig

__all__ = ["GeneratorContext", "BUILTIN_GENERATORS", "GENERATOR_STAGES", "make_generator", "load_factory"]


@dataclass(frozen=True)
class GeneratorContext:
    """What a generator factory gets: ``config`` (the ``generator`` group as a dict), the gating
    thresholds ``gate`` (Algorithm 1; a generator may gate on the recogniser's probabilities with
    :func:`regen_bench.pipeline.gating.decide_gate`), the refit ``seed`` and the models its stage
    trained for that seed (``trained``: stage role -> model)."""

    config: dict
    gate: GateConfig = GateConfig()
    seed: int = 0
    trained: dict = field(default_factory=dict)


def _promp(ctx: GeneratorContext):
    from regen_bench.methods.generators.promp import ProMPConfig, ProMPGenerator

    return ProMPGenerator(ProMPConfig.from_dict(ctx.config), ctx.gate)


def _regressor(ctx: GeneratorContext):
    from regen_bench.methods.generators.regressor import RegressorGenerator

    return RegressorGenerator(ctx.trained["regressor"])


BUILTIN_GENERATORS: dict[str, Callable[[GeneratorContext], object]] = {"promp": _promp, "regressor": _regressor}


def _regressor_stage(cache, spec, prep, data_key, storage):
    from regen_bench.methods.generators.regressor_stage import run_regressor_stage

    return run_regressor_stage(cache, spec, prep, data_key, storage)


#: generator name -> {stage role: runner(cache, spec, prep, data_key, storage) -> (CacheHit, key)}
GENERATOR_STAGES: dict[str, dict[str, Callable]] = {"regressor": {"regressor": _regressor_stage}}


def load_factory(path: str) -> Callable:
    """``"package.module:callable"`` -> the callable (ValueError naming the key when it is not there)."""
    module, _, attr = str(path).partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"generator.factory: cannot load {path!r} ({exc})") from None


def make_generator(ctx: GeneratorContext):
    """The generator ``ctx.config`` names: its ``factory`` when given, else the built-in of its ``name``."""
    factory = ctx.config.get("factory")
    if factory:
        return load_factory(factory)(ctx)
    name = ctx.config.get("name")
    if name not in BUILTIN_GENERATORS:
        raise ValueError(f"generator.name: expected one of {sorted(BUILTIN_GENERATORS)} or a generator.factory, "
                         f"got {name!r}")
    return BUILTIN_GENERATORS[name](ctx)
