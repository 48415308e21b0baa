"""Pickle-free checkpoints: ``torch.save(state_dict)`` + a JSON sidecar.

``save_model(model, "dir/model.pt")`` writes ``dir/model.pt`` (the state dict,
loadable with ``torch.load(weights_only=True)``) and ``dir/model.pt.json``
(class name and constructor kwargs). ``load_model`` rebuilds the model from
the sidecar on the CPU (or ``map_location``) in eval mode.
"""

from __future__ import annotations

import importlib
import json
import os
from pathlib import Path

import torch
import torch.nn as nn

from .classifier import Classifier
from .rwae import RWAE

__all__ = ["save_model", "load_model", "sidecar_path", "MODEL_CLASSES"]

FORMAT_VERSION = 1
MODEL_CLASSES: dict[str, type[nn.Module]] = {"RWAE": RWAE, "Classifier": Classifier}
#: model classes defined outside ``nets`` that register themselves on import: a cached checkpoint
#: can be loaded before anything imported them (a resumed sweep), so load_model imports them
_REGISTERING_MODULES = {"RecurrentRegressor": "regen_bench.methods.generators.regressor"}


def sidecar_path(path: str | os.PathLike) -> Path:
    """The JSON sidecar beside a checkpoint: ``<path>.json``."""
    p = Path(path)
    return p.with_name(p.name + ".json")


def save_model(model: nn.Module, path: str | os.PathLike) -> Path:
    """Write the state dict to ``path`` and the constructor kwargs to ``<path>.json``.

    Both files are written atomically. Returns ``Path(path)``.
    """
    name = type(model).__name__
    if name not in MODEL_CLASSES or not hasattr(model, "config"):
        raise ValueError(f"save_model expects one of {sorted(MODEL_CLASSES)}; got {name}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    from regen_bench.cache.io import atomic_write

    atomic_write(path, lambda fh: torch.save(state, fh))
    meta = {"format": FORMAT_VERSION, "class": name, "kwargs": dict(model.config)}
    atomic_write(sidecar_path(path), lambda fh: fh.write(json.dumps(meta, indent=2, sort_keys=True).encode()))
    return path


def load_model(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> nn.Module:
    """Rebuild a model saved by :func:`save_model`; returned in eval mode."""
    path = Path(path)
    side = sidecar_path(path)
    if not path.is_file() or not side.is_file():
        raise ValueError(f"load_model: expected {path} and its sidecar {side}; "
                         f"found model={path.is_file()}, sidecar={side.is_file()}")
    meta = json.loads(side.read_text())
    if meta.get("class") in _REGISTERING_MODULES and meta["class"] not in MODEL_CLASSES:
        importlib.import_module(_REGISTERING_MODULES[meta["class"]])
    cls = MODEL_CLASSES.get(meta.get("class"))
    if cls is None or meta.get("format") != FORMAT_VERSION:
        raise ValueError(f"{side}: unknown class {meta.get('class')!r} or format "
                         f"{meta.get('format')!r} (expected one of {sorted(MODEL_CLASSES)}, "
                         f"format {FORMAT_VERSION})")
    model = cls(**meta["kwargs"])
    model.load_state_dict(torch.load(path, map_location=map_location, weights_only=True))
    return model.to(map_location).eval()
