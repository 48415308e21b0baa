"""Fail fast: every value a cell reads is checked before data are loaded; errors name key, allowed, given."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_module

from regen_bench import app
from regen_bench.validation import CHECKS, ConfigError, config_problems, number, one_of, resolve_config


def _cfg(*overrides):
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        return compose("config", overrides=list(overrides))


def _error(*overrides) -> str:
    with pytest.raises(ConfigError) as info:
        app.spec_from_config(_cfg(*overrides))
    return str(info.value)


@pytest.mark.parametrize("override,key,allowed,given", [
    ("gating.y_threshold=2", "gating.y_threshold", "[0, 1]", "2"),
    ("gating.delta_threshold=-0.1", "gating.delta_threshold", "[0, 1]", "-0.1"),
    ("bip.criterion=foo", "bip.criterion", "aic, bic", "'foo'"),
    ("bip.mode=fast", "bip.mode", "robust, reference", "'fast'"),
    ("bip.noise_scale=0", "bip.noise_scale", "> 0", "0"),
    ("bip.candidates=[[spline,3,0.1]]", "bip.candidates[0]", "gaussian", "'spline'"),
    ("bip.candidates=[[gaussian,0,0.1]]", "bip.candidates[0]", "integer >= 1", "0"),
    ("bip.candidates=[[gaussian,3,null]]", "bip.candidates[0]", "> 0", "None"),
    ("bip.candidates=[]", "bip.candidates", "non-empty list", "[]"),
    ("tuning=log_lr tuning.space.lr.low=0", "tuning.space.lr", "low > 0", "0"),
    ("tuning.space.lr.low=0", "tuning.space.lr.low", "> 0", "0"),  # uniform (the default) too
    ("tuning.space.dropout.high=1.5", "tuning.space.dropout.high", "< 1", "1.5"),
    ("tuning.space.lam.low=20", "tuning.space.lam", "low 20.0 > high 10.0", "20"),
    ("tuning.sampler=tpe", "tuning.sampler", "random", "'tpe'"),
    ("profile.test_fraction=1.0", "profile.test_fraction", "(0, 1)", "1.0"),
    ("profile.epochs=0", "profile.epochs", ">= 1", "0"),
    ("profile.n_folds=1", "profile.n_folds", ">= 2", "1"),
    ("profile.batch_size=2.5", "profile.batch_size", "an integer", "2.5"),
    ("model.kind=transformer", "model.kind", "mtl_rwae, rwae_cl, cl", "'transformer'"),
    ("segmentation.setting=seg2", "segmentation.setting", "seg, segw, noseg", "'seg2'"),
    ("segmentation.segment_source=guess", "segmentation.segment_source", "annotations", "'guess'"),
    ("segmentation.zcv_threshold=-1", "segmentation.zcv_threshold", "> 0", "-1"),
    ("device=gpu", "device", "cuda", "'gpu'"),
    ("sweep_name=a/b", "sweep_name", "folder name", "'a/b'"),
    ("data.target_fps=0", "data.target_fps", "> 0", "0"),
    ("data.seed=-1", "data.seed", ">= 0", "-1"),
    ("data.n_recordings=1", "data.n_recordings", ">= 2", "1"),
    ("data.observed_dofs=[]", "data.observed_dofs", "non-empty list", "[]"),
    ("+data.path=x.npz", "data.path", "not an option of loader 'synthetic'", "path"),
    ("data=archive", "data.path", "no value given", "???"),
    ("data=archive data.path=missing.npz", "data.path", "an existing file", "'missing.npz'"),
    ("data.frame=camera", "data.frame", "recorded, agent, robot", "'camera'"),
    ("data.up_axis=w", "data.up_axis", "x, y, z", "'w'"),
    ("data.label_map=[a]", "data.label_map", "a mapping", "['a']"),
    ("segmentation.zcv_method=pelt", "segmentation.zcv_method", "motion, all_dofs", "'pelt'"),
    ("segmentation.label_file=missing.csv", "segmentation.label_file", "an existing label file", "'missing.csv'"),
])
def test_bad_value_names_key_allowed_and_given(override, key, allowed, given):
    message = _error(*override.split())
    assert key in message and allowed in message and given in message, message


def test_every_problem_is_listed_in_one_error():
    message = _error("gating.y_threshold=2", "bip.criterion=foo", "profile.epochs=0")
    assert "3 problems" in message
    assert all(k in message for k in ("gating.y_threshold", "bip.criterion", "profile.epochs"))


def test_the_defaults_validate():
    assert config_problems(resolve_config(_cfg())) == []


def test_validation_runs_before_any_data_is_loaded(monkeypatch):
    def no_loading(*args, **kwargs):
        raise AssertionError("data were loaded before the configuration was validated")

    monkeypatch.setattr("regen_bench.cell.load_prepared", no_loading)
    monkeypatch.setattr("regen_bench.data.load_dataset", no_loading)
    with pytest.raises(ConfigError, match="gating.y_threshold"):
        app.run_cell(_cfg("gating.y_threshold=2"))


def test_a_group_table_extends_in_one_line():
    checks = {"bip": [one_of("filter", ("ekf", "enkf", "pf"), optional=True),
                      number("ensemble_size", low=2, integer=True, optional=True)]}
    assert config_problems({"bip": {}}, checks) == []
    problems = config_problems({"bip": {"filter": "ukf", "ensemble_size": 1}}, checks)
    assert problems == ["bip.filter: expected one of ekf, enkf, pf, got 'ukf'",
                        "bip.ensemble_size: expected an integer >= 2, got 1"]
    assert set(CHECKS) >= {"", "paths", "profile", "model", "segmentation", "bip", "gating", "tuning", "data"}


#: keys checked by a cross-key function of their group instead of a one-key rule
_FUNCTION_CHECKED = {("bip", "candidates"), ("tuning", "space"), ("data", "path"), ("data", "root")}


def _rule_keys(group: str) -> set[str]:
    return {c.key for c in CHECKS[group] if hasattr(c, "key")}


def test_every_key_of_every_option_has_a_check():
    """A new option in conf/ without a check in regen_bench.validation.CHECKS fails here."""
    from pathlib import Path

    conf = Path(__file__).resolve().parents[1] / "conf"
    unchecked = set()
    groups = [g for g in CHECKS if g and (conf / g).is_dir()]
    for group in groups:
        for option in sorted(p.stem for p in (conf / group).glob("*.yaml")):
            composed = resolve_config(_cfg(f"{group}={option}")) if group != "data" else None
            values = composed[group] if composed else _data_group(option)
            unchecked |= {(group, k) for k in values if k not in _rule_keys(group)
                          and (group, k) not in _FUNCTION_CHECKED}
    top = {k for k, v in resolve_config(_cfg()).items() if not isinstance(v, dict)}
    unchecked |= {("", k) for k in top - _rule_keys("")}
    assert not unchecked, f"keys without a check in regen_bench.validation.CHECKS: {sorted(unchecked)}"


def _data_group(option: str) -> dict:
    from omegaconf import OmegaConf

    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        cfg = compose("config", overrides=[f"data={option}"])
    return OmegaConf.to_container(cfg.data, resolve=False)  # ??? paths stay unresolved here
