"""StageCache in one process: hit/miss, failures, cache off, stale sweeps."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from regen_bench.cache import (META_FILE, StageCache, load_arrays, save_arrays,
                               stage_key)


class Counting:
    """A deterministic compute that counts its calls."""

    def __init__(self, seed: int = 0):
        self.calls = 0
        self.seed = seed

    def __call__(self, directory):
        self.calls += 1
        rng = np.random.default_rng(self.seed)
        save_arrays(directory / "z.npz", z=rng.normal(size=(4, 3)))
        return {"loss": 0.25, "calls": self.calls}


def test_second_call_reuses_and_different_key_computes(tmp_path):
    cache = StageCache(tmp_path)
    compute = Counting()
    k1 = stage_key("rwae", "1", {"h": 8})
    k2 = stage_key("rwae", "1", {"h": 9})
    first = cache.get_or_compute("rwae", k1, compute)
    assert not first.reused and compute.calls == 1
    assert first.path == tmp_path / "rwae" / k1
    assert (first.path / META_FILE).is_file() and first.result == {"loss": 0.25, "calls": 1}
    second = cache.get_or_compute("rwae", k1, compute)
    assert second.reused and second.path == first.path and compute.calls == 1
    assert second.meta == first.meta
    assert second.to_record()["reused"] is True
    assert second.to_record()["compute_seconds"] == first.meta["seconds"]
    assert cache.lookup("rwae", k1) == first.path
    assert cache.lookup("rwae", k2) is None
    other = cache.get_or_compute("rwae", k2, compute)
    assert not other.reused and other.path != first.path and compute.calls == 2
    # A fresh instance (another cell) sees the published artifacts too.
    again = StageCache(tmp_path).get_or_compute("rwae", k2, compute)
    assert again.reused and compute.calls == 2
    stats = cache.stats()
    assert stats["hits"] == 1 and stats["misses"] == 2
    assert stats["seconds_saved"] == pytest.approx(first.meta["seconds"])
    assert not [p for p in (tmp_path / "rwae").iterdir() if p.name.startswith(".tmp-")]


def test_failed_compute_publishes_nothing(tmp_path):
    cache = StageCache(tmp_path)
    key = stage_key("bip", "1", {})

    def broken(directory):
        (directory / "half.txt").write_text("half")
        raise RuntimeError("diverged")

    with pytest.raises(RuntimeError, match="diverged"):
        cache.get_or_compute("bip", key, broken)
    assert cache.lookup("bip", key) is None
    assert sorted(p.name for p in (tmp_path / "bip").iterdir()) == [f"{key}.lock"]
    with pytest.raises(ValueError, match="dict or None"):
        cache.get_or_compute("bip", key, lambda d: 3)
    with pytest.raises(ValueError, match="reserved"):
        cache.get_or_compute("bip", key, lambda d: (d / META_FILE).write_text("{}") and None)
    with pytest.raises(ValueError, match="JSON"):
        cache.get_or_compute("bip", key, lambda d: {"x": object()})
    assert cache.lookup("bip", key) is None
    hit = cache.get_or_compute("bip", key, Counting())
    assert not hit.reused and cache.lookup("bip", key) == hit.path
    assert cache.stats()["misses"] == 1


def test_cache_off_recomputes_and_matches_cache_on(tmp_path):
    key = stage_key("cl", "1", {"h": 8}, seed=3)
    on = StageCache(tmp_path / "on").get_or_compute("cl", key, Counting(seed=3))
    compute = Counting(seed=3)
    with StageCache(tmp_path / "off", enabled=False) as off:
        a = off.get_or_compute("cl", key, compute)
        b = off.get_or_compute("cl", key, compute)
        assert compute.calls == 2 and not a.reused and not b.reused
        assert a.path != b.path and a.path.is_dir() and b.path.is_dir()
        assert off.lookup("cl", key) is None
        np.testing.assert_array_equal(load_arrays(a.path / "z.npz")["z"],
                                      load_arrays(on.path / "z.npz")["z"])
        np.testing.assert_array_equal(load_arrays(a.path / "z.npz")["z"],
                                      load_arrays(b.path / "z.npz")["z"])
        assert off.stats()["hits"] == 0 and off.stats()["misses"] == 2
    assert not a.path.exists() and not b.path.exists()  # close() removed scratch
    # Caching off never writes into the published namespace.
    assert not (tmp_path / "off" / "cl").exists()


def test_orphans_are_swept(tmp_path):
    key = stage_key("seg", "1", {})
    stage_dir = tmp_path / "seg"
    stage_dir.mkdir()
    orphan = stage_dir / f".tmp-{key}-999999-abcdefgh"
    orphan.mkdir()
    (orphan / "junk").write_text("x")
    other = stage_dir / ".tmp-seg-otherkey-999999-abcdefgh"
    other.mkdir()
    incomplete = stage_dir / key  # a final dir without meta.json is not trusted
    incomplete.mkdir()
    cache = StageCache(tmp_path)  # too young for the startup sweep
    assert orphan.exists() and other.exists()
    assert cache.lookup("seg", key) is None
    hit = cache.get_or_compute("seg", key, Counting())  # lock held: own orphans go
    assert not hit.reused and not orphan.exists() and other.exists()
    assert (hit.path / "z.npz").is_file()
    old = time.time() - 3600
    os.utime(other, (old, old))
    StageCache(tmp_path, stale_after_s=1800)
    assert not other.exists() and hit.path.exists()


def test_invalid_names_raise(tmp_path):
    cache = StageCache(tmp_path)
    with pytest.raises(ValueError, match="stage"):
        cache.get_or_compute("../x", "k", Counting())
    with pytest.raises(ValueError, match="key"):
        cache.lookup("rwae", ".tmp-x")
    with pytest.raises(ValueError, match="key"):
        cache.lookup("rwae", "a/b")


def test_cache_off_lookup_ignores_published_artifacts(tmp_path):
    # the KeyError 'optimal' of issue 23: a cell with cache=false found the optimal-classification
    # entry a cached run had published, skipped computing it, then got a scratch directory without it
    key = stage_key("optimal", "1", {"gate": 1})
    on = StageCache(tmp_path)
    on.get_or_compute("optimal", key, Counting())
    assert on.lookup("optimal", key) is not None
    with StageCache(tmp_path, enabled=False) as off:
        assert off.lookup("optimal", key) is None
        compute = Counting()
        hit = off.get_or_compute("optimal", key, compute)
        assert compute.calls == 1 and not hit.reused
