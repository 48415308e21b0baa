"""Every YAML under conf/ composes; a new configuration is one file."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from regen_bench.app import spec_from_config

CONF = Path(__file__).resolve().parents[1] / "conf"
GROUPS = ["data", "segmentation", "model", "bip", "gating", "tuning", "profile"]


def _compose(overrides):
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        return compose("config", overrides=overrides, return_hydra_config=True)


def _options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in _options(g)])
def test_every_option_composes(group, option):
    cfg = _compose([f"{group}={option}"])
    assert cfg[group] is not None
    if group not in ("data",):  # data configs with ??? paths need the user's value
        spec = spec_from_config(_strip_hydra(cfg))
        assert spec.cell


def _strip_hydra(cfg):
    c = OmegaConf.to_container(cfg, resolve=False)
    c.pop("hydra", None)
    return OmegaConf.create(c)


@pytest.mark.parametrize("sweep", sorted(p.stem for p in (CONF / "sweep").glob("*.yaml")))
def test_every_sweep_composes_as_multirun(sweep):
    cfg = _compose([f"+sweep={sweep}"])
    assert str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    params = cfg.hydra.sweeper.params
    assert set(params) >= {"segmentation", "model"}


def test_ablation_is_exactly_the_thesis_grid():
    cfg = _compose(["+sweep=ablation"])
    params = cfg.hydra.sweeper.params
    assert sorted(params.segmentation.split(",")) == ["noseg", "seg", "segw"]
    assert sorted(params.model.split(",")) == ["cl", "mtl_rwae", "rwae_cl"]


def test_defaults_are_the_thesis_values():
    cfg = _strip_hydra(_compose([]))
    assert cfg.gating.y_threshold == 0.6 and cfg.gating.delta_threshold == 0.95
    space = cfg.tuning.space
    assert (space.latent_dim.low, space.latent_dim.high) == (5, 20)
    assert (space.lam.low, space.lam.high) == (0.0, 10.0)
    # Table A.1 gives alpha in [1e-4, 1e-1] without a log scale: uniform by default
    assert (space.lr.low, space.lr.high, space.lr.get("log", False)) == (1e-4, 1e-1, False)
    assert (space.dropout.low, space.dropout.high) == (0.0, 0.75)
    thesis = _strip_hydra(_compose(["profile=thesis"])).profile
    assert (thesis.epochs, thesis.batch_size, thesis.n_trials, thesis.n_folds, thesis.test_fraction) == \
        (750, 40, 5, 3, 0.2)
    assert thesis.refit_seeds >= 3


def test_a_new_model_is_one_yaml_file_via_the_searchpath(tmp_path):
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "mtl_rwae_wide.yaml").write_text(
        "defaults:\n  - mtl_rwae\n  - _self_\nname: mtl_rwae_wide\nhidden: 128\n")
    cfg = _compose([f"hydra.searchpath=[file://{tmp_path}]", "model=mtl_rwae_wide"])
    spec = spec_from_config(_strip_hydra(cfg))
    assert (spec.model_name, spec.model_kind, spec.hidden) == ("mtl_rwae_wide", "mtl_rwae", 128)
    assert spec.cell == "mtl_rwae_wide-seg"


def test_bad_values_name_the_setting():
    cfg = _strip_hydra(_compose(["profile.n_folds=1"]))
    with pytest.raises(ValueError, match="profile.n_folds"):
        spec_from_config(cfg)
    cfg = _strip_hydra(_compose(["model.kind=transformer"]))
    with pytest.raises(ValueError, match="model.kind"):
        spec_from_config(cfg)


@pytest.mark.parametrize("launcher", sorted(p.stem for p in (CONF / "hydra" / "launcher").glob("*.yaml")))
def test_every_launcher_composes(launcher):
    cfg = _compose(["+sweep=ablation", f"hydra/launcher={launcher}"])
    assert "_target_" in cfg.hydra.launcher


def test_thesis_settings_are_defaults_and_variants_one_override_away():
    from regen_bench.stages import bip_config, role_space

    spec = spec_from_config(_strip_hydra(_compose([])))
    # BIP: the observed agent only (thesis); anchoring on the robot's pose is bip=anchored
    assert bip_config(spec).anchor is False
    assert bip_config(spec_from_config(_strip_hydra(_compose(["bip=anchored"])))).anchor is True
    # loss: squared error summed over DOFs (eq. 2.1), the thesis's literal IMQ constants
    assert (spec.recon, spec.imq_scale) == ("sum", "raw")
    mean = spec_from_config(_strip_hydra(_compose(["model.recon=mean", "model.imq_scale=dim"])))
    assert (mean.recon, mean.imq_scale) == ("mean", "dim")
    with pytest.raises(ValueError, match="model.recon"):
        spec_from_config(_strip_hydra(_compose(["model.recon=median"])))
    # learning rate: uniform by default, log-uniform as tuning=log_lr
    assert _strip_hydra(_compose(["tuning=log_lr"])).tuning.space.lr.log is True
    # the classifier's trials carry only what it reads
    assert sorted(role_space(spec, "classifier")) == ["dropout", "lr"]
    assert sorted(role_space(spec, "mtl")) == ["dropout", "lam", "latent_dim", "lr"]
    # the basis grid covers 5-12-step segments and 22-75-step whole interactions
    degrees = [int(c[1]) for c in spec.bip["candidates"]]
    assert min(degrees) <= 3 and max(degrees) >= 12
