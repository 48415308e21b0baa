"""Content-addressed stage cache: compute each distinct stage once, reuse it
across grid cells, processes and machines sharing a filesystem.

>>> key = stage_key("rwae", "1", {"hidden": 32, "lr": 1e-3}, fingerprint=fp, seed=0)
>>> hit = StageCache(root).get_or_compute("rwae", key, lambda d: train_into(d))
>>> hit.path, hit.reused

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
