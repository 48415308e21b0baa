"""stage_key: every input the stage reads changes the key; formatting does not."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from regen_bench.cache import canonical_json, stage_key

BASE = dict(stage="rwae", version="1",
            config={"hidden": 32, "lr": 0.001, "layers": [64, 32],
                    "opt": {"name": "adam", "betas": [0.9, 0.999]}},
            inputs={"data": "prep-0123456789abcdef0123"},
            fingerprint="abc123", seed=7)


def _key(**changes):
    args = {**BASE, **changes}
    return stage_key(**args)


def test_key_format_is_stage_prefixed_hex():
    key = _key()
    stage, digest = key.split("-", 1)
    assert stage == "rwae"
    assert re.fullmatch(r"[0-9a-f]{20}", digest), digest
    assert _key() == key  # deterministic


@pytest.mark.parametrize("changes", [
    {"stage": "rwae2"},
    {"version": "2"},
    {"config": {**BASE["config"], "hidden": 33}},
    {"config": {**BASE["config"], "lr": 0.0011}},
    {"config": {**BASE["config"], "layers": [32, 64]}},
    {"config": {**BASE["config"], "opt": {"name": "adam", "betas": [0.9, 0.99]}}},
    {"config": {**BASE["config"], "extra": None}},
    {"inputs": {"data": "prep-0123456789abcdef0124"}},
    {"inputs": {"other": "prep-0123456789abcdef0123"}},
    {"inputs": {}},
    {"fingerprint": "abc124"},
    {"fingerprint": ""},
    {"seed": 8},
    {"seed": None},
])
def test_any_change_changes_key(changes):
    assert _key(**changes) != _key()


def test_true_is_not_one():
    assert _key(config={"flag": True}) != _key(config={"flag": 1})


def test_order_and_number_spelling_do_not_matter():
    reordered = {"opt": {"betas": (0.9, 0.999), "name": "adam"},
                 "layers": [64.0, 32], "lr": 1e-3, "hidden": 32.0}
    assert _key(config=reordered) == _key()
    assert _key(config={"x": 1}) == _key(config={"x": 1.0})
    assert _key(config={"x": -0.0}) == _key(config={"x": 0})
    assert _key(seed=np.int64(7)) == _key()


def test_numpy_values_hash_like_python_values():
    cfg = {"hidden": np.int32(32), "lr": np.float64(0.001),
           "layers": np.array([64, 32]), "opt": {"name": np.str_("adam"),
                                                  "betas": np.array([0.9, 0.999])}}
    assert _key(config=cfg) == _key()
    assert _key(config={"w": np.array([1.0, 2.0])}) == _key(config={"w": [1, 2]})
    assert _key(config={"b": np.bool_(True)}) == _key(config={"b": True})


def test_non_finite_floats_are_distinct_and_stable():
    keys = {_key(config={"x": v}) for v in (math.nan, math.inf, -math.inf, 1e308)}
    assert len(keys) == 4
    assert _key(config={"x": float("nan")}) == _key(config={"x": np.nan})
    assert canonical_json({"b": 1.5, "a": [1.0, None]}) == '{"a":[1,null],"b":1.5}'


@pytest.mark.parametrize("config, path", [
    ({"a": {"b": {1, 2}}}, "config.a.b"),
    ({"p": Path("data")}, "config.p"),
    ({"a": [1, object()]}, r"config.a\[1\]"),
    ({"a": {1: "x"}}, "config.a"),
    ({"c": 1 + 2j}, "config.c"),
    ({"d": np.array(["2020-01-01"], dtype="datetime64[D]")}, "config.d"),
])
def test_unsupported_types_raise_naming_the_path(config, path):
    with pytest.raises(ValueError, match=path):
        _key(config=config)


def test_cycles_and_bad_arguments_raise():
    cyclic: dict = {}
    cyclic["self"] = cyclic
    with pytest.raises(ValueError, match="cycle"):
        _key(config=cyclic)
    with pytest.raises(ValueError, match="stage"):
        _key(stage="bad/name")
    with pytest.raises(ValueError, match="version"):
        _key(version="")
    with pytest.raises(ValueError, match="seed"):
        _key(seed=True)
    with pytest.raises(ValueError, match="seed"):
        _key(seed=1.5)
    with pytest.raises(ValueError, match="inputs"):
        _key(inputs={"data": 3})
    with pytest.raises(ValueError, match="config"):
        _key(config=[1, 2])


def test_omegaconf_containers_are_rejected():
    omegaconf = pytest.importorskip("omegaconf")
    cfg = omegaconf.OmegaConf.create({"a": {"b": 1}})
    with pytest.raises(ValueError, match="to_container"):
        _key(config={"model": cfg})
    with pytest.raises(ValueError, match="to_container"):
        _key(config=cfg)
    plain = omegaconf.OmegaConf.to_container(cfg, resolve=True)
    assert _key(config={"model": plain}) == _key(config={"model": {"a": {"b": 1.0}}})
