"""Names and validation rules of the method axes (no torch: validation runs before anything loads).

``model.kind`` (the recognition axis, also ``recognizer=<name>``): the three
networks and ``linear``. ``generator.name``: ``bip`` (the gated BIP library,
settings in ``bip.*``), ``promp``, ``regressor``, or any name with a
``generator.factory: "package.module:callable"`` (docs/methods/adding.md "Adding a method").
"""

from __future__ import annotations

import re
from typing import Iterable

__all__ = ["RECOGNIZER_KINDS", "NETWORK_KINDS", "GENERATORS", "generator_rules", "recognizer_problems",
           "generator_problems", "method_cell_name"]

NETWORK_KINDS = ("mtl_rwae", "rwae_cl", "cl")
RECOGNIZER_KINDS = NETWORK_KINDS + ("linear",)
GENERATORS = ("bip", "promp", "regressor")
_FACTORY = r"[A-Za-z_][\w.]*:[A-Za-z_]\w*"


def _candidates_ok(value) -> bool:
    from regen_bench.bip.basis import _ALIASES

    return isinstance(value, (list, tuple)) and bool(value) and all(
        isinstance(c, (list, tuple)) and len(c) == 3 and str(c[0]).lower() in _ALIASES
        and isinstance(c[1], int) and not isinstance(c[1], bool) and c[1] >= 1
        and (str(c[0]).lower() in ("polynomial", "poly") or (isinstance(c[2], (int, float)) and c[2] > 0))
        for c in value)


def generator_rules() -> list:
    """The ``generator`` group's checks (:data:`regen_bench.validation.CHECKS` style)."""
    from regen_bench.validation import Rule, number, text

    return [text("name", r"[A-Za-z0-9_]+", "a generator name (letters, digits, _)"),
            text("factory", _FACTORY, "'package.module:callable'", optional=True, nullable=True),
            # promp (conf/generator/promp.yaml)
            number("n_speeds", low=1, integer=True, optional=True), number("speed_margin", low=0, optional=True),
            number("max_basis", low=1, integer=True, optional=True),
            number("prior_reg", low=0, low_open=True, optional=True),
            number("noise_floor", low=0, low_open=True, optional=True),
            Rule("candidates", _candidates_ok, "a non-empty list of [type, degree, scale]", optional=True),
            generator_problems]


def generator_problems(group: dict, config: dict) -> Iterable[str]:
    """A generator name is a built-in one or comes with a factory; ``bip.library: single`` is the BIP's."""
    name = group.get("name")
    if isinstance(name, str) and name not in GENERATORS and not group.get("factory"):
        yield (f"generator.name: expected one of {', '.join(GENERATORS)} or a generator.factory, got {name!r}")
    bip = config.get("bip") if isinstance(config.get("bip"), dict) else {}
    if name != "bip" and bip.get("library", "per_class") != "per_class":
        yield f"bip.library: expected per_class with generator={name} (single is a BIP library), got {bip['library']!r}"


def recognizer_problems(group: dict, config: dict) -> Iterable[str]:
    """``recognizer=X`` sets ``model``; given beside a different ``model=Y`` it is an error."""
    rec = config.get("recognizer")
    if isinstance(rec, dict) and rec.get("name") != group.get("name"):
        yield (f"recognizer.name: expected the same as model.name ({group.get('name')!r}; recognizer= and "
               f"model= name the same axis, give one), got {rec.get('name')!r}")


def method_cell_name(model: str, generator: str, segmentation: str) -> str:
    """Cell folder name: ``<model>-<segmentation>`` for the BIP library (as always), else
    ``<model>+<generator>-<segmentation>``."""
    if not re.fullmatch(r"[A-Za-z0-9_]+", str(generator)):
        raise ValueError(f"generator.name: expected letters, digits, _; got {generator!r}")
    return f"{model}-{segmentation}" if generator == "bip" else f"{model}+{generator}-{segmentation}"
