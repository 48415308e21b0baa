"""Content-addressed keys for pipeline stages.

A stage key is a SHA-256 digest over a canonical JSON document holding exactly
what determines a stage's output: its name, a code version string the stage
owner bumps when the computation changes, the configuration values the stage
reads, the keys of the upstream stages it consumes, a fingerprint of its raw
data and its seed. Two cells that would compute the same thing get the same
key, so the second one reuses the first one's artifact.

Canonical form (``KEY_FORMAT`` 1):

* mappings -> JSON objects with sorted keys; keys must be ``str``;
* lists and tuples -> JSON arrays (a tuple and a list with equal items hash
  the same);
* integral finite floats become ints, so ``1`` and ``1.0`` hash the same;
  other floats use Python's shortest round-trip ``repr``; ``-0.0`` is ``0``;
  NaN and infinities are tagged objects;
* ``bool`` stays distinct from ``int`` (``True`` and ``1`` differ);
* numpy scalars become their Python value, numpy arrays nested lists (so
  ``np.array([1.0, 2.0])`` hashes like ``[1, 2]``); pass large data through
  ``fingerprint`` instead of ``config``;
* anything else (sets, paths, OmegaConf containers, dataclasses, tensors...)
  raises ``ValueError`` naming the key path, e.g. ``config.model.layers[2]``.
  Convert a DictConfig with ``OmegaConf.to_container(cfg, resolve=True)``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["KEY_FORMAT", "DIGEST_CHARS", "canonicalize", "canonical_json",
           "stage_key", "validate_name"]

#: Bumped when the canonical form changes; part of every key.
KEY_FORMAT = 1

#: Hex characters of the digest kept in a key (80 bits).
DIGEST_CHARS = 20

_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")


def validate_name(value: Any, what: str) -> str:
    """Return ``value`` if it is a safe directory name, else raise ValueError.

    Stage names and keys become directory names under the cache root: they
    must start with a letter or digit and use only letters, digits, ``_``,
    ``.`` and ``-`` (at most 100 characters).
    """
    if not isinstance(value, str) or not _NAME_RE.fullmatch(value):
        raise ValueError(
            f"{what} must be a name of letters, digits, '_', '.' or '-' "
            f"starting with a letter or digit (at most 100 characters); "
            f"got {value!r}")
    return value


def _canonical_float(x: float) -> Any:
    if math.isnan(x):
        return {"__float__": "nan"}
    if math.isinf(x):
        return {"__float__": "inf" if x > 0 else "-inf"}
    if x.is_integer():
        return int(x)
    return x


def canonicalize(value: Any, path: str = "value") -> Any:
    """Return the canonical plain-JSON form of ``value`` (see module doc).

    ``path`` names ``value`` in error messages. Raises ValueError on an
    unsupported type, a non-string mapping key or a reference cycle.
    """
    return _canonicalize(value, path, set())


def _canonicalize(value: Any, path: str, active: set[int]) -> Any:
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _canonical_float(float(value))
    if isinstance(value, np.generic):
        raise ValueError(f"{path}: unsupported numpy scalar of dtype "
                         f"{value.dtype} in a stage key")
    _reject_foreign(value, path)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biufUO":
            raise ValueError(f"{path}: unsupported numpy array dtype "
                             f"{value.dtype} in a stage key")
        return _canonicalize(value.tolist(), path, active)
    if isinstance(value, Mapping):
        with _guard(value, path, active):
            out = {}
            for k, v in value.items():
                if not isinstance(k, str):
                    raise ValueError(f"{path}: mapping keys must be str, got "
                                     f"{type(k).__name__} {k!r}")
                out[str(k)] = _canonicalize(v, f"{path}.{k}", active)
            return out
    if isinstance(value, (list, tuple)):
        with _guard(value, path, active):
            return [_canonicalize(v, f"{path}[{i}]", active)
                    for i, v in enumerate(value)]
    raise ValueError(
        f"{path}: unsupported type {type(value).__module__}."
        f"{type(value).__qualname__} in a stage key; use plain dicts, lists, "
        f"str, int, float, bool, None or numpy values")


def _reject_foreign(value: Any, path: str) -> None:
    module = type(value).__module__ or ""
    if module.split(".")[0] == "omegaconf":
        raise ValueError(
            f"{path}: OmegaConf container in a stage key; convert it with "
            f"OmegaConf.to_container(cfg, resolve=True) first")
    if hasattr(value, "__fspath__"):
        raise ValueError(
            f"{path}: filesystem path {value!r} in a stage key would make the "
            f"key machine-specific; pass a content fingerprint instead")


class _guard:
    """Detect reference cycles while walking containers."""

    def __init__(self, value: Any, path: str, active: set[int]):
        self.ident, self.path, self.active = id(value), path, active

    def __enter__(self):
        if self.ident in self.active:
            raise ValueError(f"{self.path}: reference cycle in a stage key")
        self.active.add(self.ident)

    def __exit__(self, *exc):
        self.active.discard(self.ident)
        return False


def canonical_json(value: Any, path: str = "value") -> str:
    """Canonical JSON text of ``value``: sorted keys, no spaces, ASCII only."""
    return json.dumps(canonicalize(value, path), sort_keys=True,
                      separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def stage_key(stage: str, version: str, config: Mapping[str, Any],
              inputs: Mapping[str, str] | None = None,
              fingerprint: str = "", seed: int | None = None) -> str:
    """Return the cache key ``"<stage>-<20 hex digits>"`` of one stage run.

    Parameters
    ----------
    stage : str
        Stage name, also the cache subdirectory (e.g. ``"rwae"``).
    version : str
        Code version of the stage; bump it when the computation changes.
    config : Mapping
        Exactly the configuration values the stage reads (plain containers).
    inputs : Mapping[str, str], optional
        Role -> key of each upstream stage artifact this stage consumes.
    fingerprint : str
        Content fingerprint of the raw data the stage reads, if any.
    seed : int or None
        The stage's seed (``None`` for deterministic stages).
    """
    validate_name(stage, "stage")
    if not isinstance(version, str) or not version:
        raise ValueError(f"version must be a non-empty str, got {version!r}")
    if not isinstance(config, Mapping):
        raise ValueError(f"config must be a mapping, got "
                         f"{type(config).__name__}")
    inputs = {} if inputs is None else inputs
    if not isinstance(inputs, Mapping):
        raise ValueError(f"inputs must be a mapping of role -> stage key, got "
                         f"{type(inputs).__name__}")
    for role, key in inputs.items():
        if not isinstance(role, str) or not isinstance(key, str):
            raise ValueError(f"inputs.{role}: expected str -> str (role -> "
                             f"stage key), got {role!r}: {key!r}")
    if not isinstance(fingerprint, str):
        raise ValueError(f"fingerprint must be a str, got "
                         f"{type(fingerprint).__name__}")
    if seed is not None and (isinstance(seed, (bool, np.bool_))
                             or not isinstance(seed, (int, np.integer))):
        raise ValueError(f"seed must be an int or None, got {seed!r}")
    payload = {
        "key_format": KEY_FORMAT,
        "stage": stage,
        "version": version,
        "config": canonicalize(config, "config"),
        "inputs": dict(inputs),
        "fingerprint": fingerprint,
        "seed": None if seed is None else int(seed),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=False)
    digest = hashlib.sha256(text.encode("ascii")).hexdigest()
    return f"{stage}-{digest[:DIGEST_CHARS]}"
