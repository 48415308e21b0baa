"""Safe, atomic artifact files: arrays, JSON and torch state dicts.

Nothing here unpickles: arrays load with ``allow_pickle=False`` and torch
state with ``weights_only=True``, so a cache directory on a shared
filesystem cannot run code in the process that reads it. Every writer goes
through ``atomic_write`` (temporary file in the target's directory, fsync,
``os.replace``), so a reader never sees a torn file, even inside a stage's
temporary directory.
"""

from __future__ import annotations

import io
import json
import logging
import os
import pickle
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["atomic_write", "save_arrays", "load_arrays", "save_json",
           "load_json", "save_torch_state", "load_torch_state"]

log = logging.getLogger(__name__)


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], None]) -> Path:
    """Write ``path`` by calling ``write(binary_file)`` on a temporary file
    in the same directory, then renaming it into place; returns the path.

    On any exception the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=".part")
    try:
        os.fchmod(fd, 0o644)  # mkstemp's 0600 would hide artifacts from other accounts
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


# --------------------------------------------------------------- arrays

def _check_array(name: str, value: Any, path: Path) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.hasobject:
        raise ValueError(f"{path}: array {name!r} has dtype {array.dtype}; "
                         f"object arrays need pickle and are not stored")
    return array


def save_arrays(path: str | os.PathLike, compress: bool = False,
                **arrays: Any) -> Path:
    """Atomically write ``arrays`` (name -> array-like) to the ``.npz`` file
    ``path``; object arrays are refused with a ValueError."""
    path = Path(path)
    if not arrays:
        raise ValueError(f"{path}: save_arrays needs at least one array")
    checked = {name: _check_array(name, value, path)
               for name, value in arrays.items()}
    saver = np.savez_compressed if compress else np.savez
    return atomic_write(path, lambda fh: saver(fh, **checked))


def load_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Load every array of the ``.npz`` file ``path`` into a dict.

    Raises ValueError if the file is not an npz archive or holds an object
    array (which would need pickle).
    """
    path = Path(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except ValueError as exc:  # a bare .npy of objects, or a pickle file
        raise ValueError(f"{path}: not a pickle-free npz archive ({exc})") from exc
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: expected an npz archive, found a single "
                         f"array (.npy)")
    out: dict[str, np.ndarray] = {}
    with archive:
        for name in archive.files:
            try:
                out[name] = archive[name]
            except ValueError as exc:
                raise ValueError(f"{path}: array {name!r} is an object array "
                                 f"and would need pickle to load; refused"
                                 ) from exc
            except (zipfile.BadZipFile, OSError) as exc:
                raise ValueError(f"{path}: array {name!r} is unreadable "
                                 f"({exc})") from exc
    return out


# ----------------------------------------------------------------- json

def _to_jsonable(value: Any, path: str) -> Any:
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        return value
    if isinstance(value, (np.bool_, np.integer, np.floating, np.str_)):
        return value.item()
    if isinstance(value, np.ndarray) and not value.dtype.hasobject:
        return value.tolist()
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ValueError(f"{path}: JSON object keys must be str, got "
                                 f"{type(k).__name__} {k!r}")
            out[k] = _to_jsonable(v, f"{path}.{k}")
        return out
    if isinstance(value, (list, tuple)):
        return [_to_jsonable(v, f"{path}[{i}]") for i, v in enumerate(value)]
    raise ValueError(f"{path}: type {type(value).__qualname__} is not JSON "
                     f"serialisable")


def save_json(path: str | os.PathLike, obj: Any) -> Path:
    """Atomically write ``obj`` (plain containers, numpy scalars and arrays
    allowed) as indented UTF-8 JSON; NaN/inf are written as Python's json does."""
    path = Path(path)
    text = json.dumps(_to_jsonable(obj, path.name), indent=2, sort_keys=True,
                      ensure_ascii=False)
    data = (text + "\n").encode("utf-8")
    return atomic_write(path, lambda fh: fh.write(data))


def load_json(path: str | os.PathLike) -> Any:
    """Read a JSON file; a malformed file raises ValueError naming it."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: malformed JSON ({exc})") from exc


# ---------------------------------------------------------------- torch

def save_torch_state(path: str | os.PathLike, state_dict: Mapping[str, Any]) -> Path:
    """Atomically ``torch.save`` a state dict (tensors, numbers, strings and
    nested containers of them, as ``weights_only`` loading accepts)."""
    import torch

    path = Path(path)
    if not isinstance(state_dict, Mapping):
        raise ValueError(f"{path}: state_dict must be a mapping, got "
                         f"{type(state_dict).__name__}")
    buffer = io.BytesIO()
    torch.save(dict(state_dict), buffer)
    data = buffer.getvalue()
    return atomic_write(path, lambda fh: fh.write(data))


def load_torch_state(path: str | os.PathLike, map_location: Any = "cpu") -> dict[str, Any]:
    """``torch.load(path, weights_only=True)``; anything that is not plain
    weights (an arbitrary pickled object) raises ValueError naming the file."""
    import torch

    path = Path(path)
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError) as exc:
        raise ValueError(f"{path}: not a weights-only torch state ({exc})") from exc
    if not isinstance(state, dict):
        raise ValueError(f"{path}: expected a state dict, found "
                         f"{type(state).__name__}")
    return state
