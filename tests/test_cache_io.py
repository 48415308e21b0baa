"""Artifact io: round trips, atomic writes, and no unpickling ever."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from regen_bench.cache import (atomic_write, load_arrays, load_json,
                               load_torch_state, save_arrays, save_json,
                               save_torch_state)


def test_arrays_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(5, 3)), np.arange(4, dtype=np.int32)
    for compress in (False, True):
        path = save_arrays(tmp_path / f"a{compress}.npz", compress=compress, x=x, y=y)
        out = load_arrays(path)
        assert set(out) == {"x", "y"}
        np.testing.assert_array_equal(out["x"], x)
        assert out["y"].dtype == np.int32
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aFalse.npz", "aTrue.npz"]


def test_object_arrays_are_refused(tmp_path):
    with pytest.raises(ValueError, match="object"):
        save_arrays(tmp_path / "o.npz", o=np.array([{"a": 1}], dtype=object))
    assert not (tmp_path / "o.npz").exists()
    np.savez(tmp_path / "evil.npz", ok=np.zeros(2), o=np.array([{"a": 1}, None], dtype=object))
    with pytest.raises(ValueError, match="'o'.*object"):
        load_arrays(tmp_path / "evil.npz")
    (tmp_path / "p.npz").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(ValueError, match="p.npz"):
        load_arrays(tmp_path / "p.npz")
    np.save(tmp_path / "single.npy", np.zeros(3))
    with pytest.raises(ValueError, match="npz"):
        load_arrays(tmp_path / "single.npy")


def test_json_round_trip_and_errors(tmp_path):
    obj = {"a": np.int64(3), "b": np.float32(0.5), "c": np.arange(3), "d": [None, True, "x"]}
    save_json(tmp_path / "m.json", obj)
    assert load_json(tmp_path / "m.json") == {"a": 3, "b": 0.5, "c": [0, 1, 2], "d": [None, True, "x"]}
    with pytest.raises(ValueError, match=r"m2.json.x\[1\]"):
        save_json(tmp_path / "m2.json", {"x": [1, object()]})
    assert not (tmp_path / "m2.json").exists()
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="bad.json"):
        load_json(tmp_path / "bad.json")


def test_atomic_write_leaves_old_file_on_failure(tmp_path):
    target = tmp_path / "f.bin"
    atomic_write(target, lambda fh: fh.write(b"old"))

    def fail(fh):
        fh.write(b"partial")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        atomic_write(target, fail)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.bin"]


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_torch_state_round_trip_and_refuses_pickles(tmp_path):
    state = {"w": torch.arange(6.0).reshape(2, 3), "step": 3, "meta": {"name": "rwae"}}
    save_torch_state(tmp_path / "s.pt", state)
    out = load_torch_state(tmp_path / "s.pt")
    torch.testing.assert_close(out["w"], state["w"])
    assert out["step"] == 3 and out["meta"] == {"name": "rwae"}
    torch.save({"evil": _Evil()}, tmp_path / "evil.pt")
    with pytest.raises(ValueError, match="evil.pt.*weights-only"):
        load_torch_state(tmp_path / "evil.pt")
    with pytest.raises(ValueError, match="mapping"):
        save_torch_state(tmp_path / "x.pt", [torch.zeros(1)])
