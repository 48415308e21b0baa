"""Content-addressed stage cache: compute each distinct stage once, reuse it
across grid cells, processes and machines sharing a filesystem.

Typical use in a stage (``train_into`` writes files into the directory)::

    key = stage_key("rwae", "1", {"hidden": 32, "lr": 1e-3},
                    inputs={"data": prep.key}, fingerprint=fp, seed=seed)
    hit = cache.get_or_compute("rwae", key, train_into)
    state = load_torch_state(hit.path / "model.pt")
    record["stages"]["rwae"] = hit.to_record()

``keys`` builds the keys, ``store`` publishes artifacts atomically under an
inter-process lock, ``io`` writes and reads artifact files without pickle.
"""

from .io import (atomic_write, load_arrays, load_json, load_torch_state,
                 save_arrays, save_json, save_torch_state)
from .keys import KEY_FORMAT, canonical_json, canonicalize, stage_key
from .store import META_FILE, CacheHit, StageCache

__all__ = [
    "KEY_FORMAT",
    "META_FILE",
    "CacheHit",
    "StageCache",
    "atomic_write",
    "canonical_json",
    "canonicalize",
    "load_arrays",
    "load_json",
    "load_torch_state",
    "save_arrays",
    "save_json",
    "save_torch_state",
    "stage_key",
]
