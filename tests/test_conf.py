"""Every YAML under conf/ composes; a new configuration is one file."""

import os
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from regen_bench.app import spec_from_config
from regen_bench.validation import ConfigError

CONF = Path(__file__).resolve().parents[1] / "conf"
GROUPS = ["data", "segmentation", "model", "bip", "gating", "tuning", "profile"]


def _compose(overrides):
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        return compose("config", overrides=overrides, return_hydra_config=True)


def _options(group):
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def _own_values(group, option) -> dict:
    """The keys an option's YAML sets itself (its defaults list aside), as composed alone."""
    own = OmegaConf.to_container(OmegaConf.load(CONF / group / f"{option}.yaml")) or {}
    own.pop("defaults", None)
    return own


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in _options(g)])
def test_every_option_composes(group, option):
    cfg = _compose([f"{group}={option}"])
    composed = OmegaConf.to_container(cfg[group], resolve=False)
    for key, value in _own_values(group, option).items():
        assert composed[key] == value, (group, option, key)
    if group == "data" and option in ("archive", "buetepage"):  # ??? paths need the user's value
        with pytest.raises(ConfigError, match=r"data\.(path|root): no value given"):
            spec_from_config(_strip_hydra(cfg))
    elif group == "data" and "path" in cfg.data and not Path(str(cfg.data.path)).is_file():
        with pytest.raises(ConfigError, match=r"data\.path: expected an existing file"):
            spec_from_config(_strip_hydra(cfg))  # ../shared/ absent here: named, not a crash later
    else:
        spec = spec_from_config(_strip_hydra(cfg))
        assert spec.cell == f"{cfg.model.name}-{cfg.segmentation.name}"
        assert spec.extra["config"][group] == OmegaConf.to_container(cfg[group], resolve=True)


def _strip_hydra(cfg):
    c = OmegaConf.to_container(cfg, resolve=False)
    c.pop("hydra", None)
    return OmegaConf.create(c)


@pytest.mark.parametrize("sweep", sorted(p.stem for p in (CONF / "sweep").glob("*.yaml")))
def test_every_sweep_composes_as_multirun(sweep):
    cfg = _compose([f"+sweep={sweep}"])
    assert str(cfg.hydra.mode) == "RunMode.MULTIRUN"
    params = cfg.hydra.sweeper.params
    assert "segmentation" in params and {"model", "recognizer"} & set(params)  # recognizer=X is model=X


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
    own = _own_values("hydra/launcher", launcher)
    for key, value in own.items():
        if "${" not in str(value):
            assert cfg.hydra.launcher[key] == value, (launcher, key)


def test_the_slurm_launcher_instantiates_with_parameters_submitit_accepts(tmp_path, monkeypatch):
    import submitit
    from hydra.core.hydra_config import HydraConfig
    from hydra.utils import instantiate
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher

    cfg = _compose(["+sweep=ablation", "hydra/launcher=slurm_cells", f"paths.sweeps={tmp_path}"])
    monkeypatch.setattr(HydraConfig.instance(), "cfg", None)  # restored after the test: no leak into others
    HydraConfig.instance().set_config(cfg)
    launcher = instantiate(cfg.hydra.launcher)
    assert isinstance(launcher, SlurmLauncher)
    assert launcher.params["submitit_folder"] == f"{tmp_path}/synthetic-quick/submitit/%j"
    # submitit's Slurm executor checks every parameter name and unit (srun faked: no cluster here)
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "srun").write_text("#!/bin/sh\nexit 0\n")
    (tmp_path / "bin" / "srun").chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}:{os.environ['PATH']}")
    executor = submitit.AutoExecutor(cluster="slurm", folder=str(tmp_path / "submitit"))
    generic = set(OmegaConf.structured(BaseQueueConf).keys())
    executor.update_parameters(**{k if k in generic else f"slurm_{k}": v for k, v in launcher.params.items()
                                  if k not in ("submitit_folder", "max_num_timeout")})
    params = executor._executor.parameters
    assert (params["time"], params["cpus_per_task"], params["mem"], params["array_parallelism"]) == \
        (720, 2, "8GB", 9)


def test_thesis_settings_are_defaults_and_variants_one_override_away():
    from regen_bench.library_stage import bip_config
    from regen_bench.stages import role_space

    spec = spec_from_config(_strip_hydra(_compose([])))
    # BIP: the observed agent only (thesis); anchoring on the robot's pose is bip=anchored
    assert bip_config(spec).anchor is False
    assert bip_config(spec_from_config(_strip_hydra(_compose(["bip=anchored"])))).anchor is True
    # BIP basis and noise: intprim's recipe (criterion with a fixed 0.05 variance, noise x 1); bip=tuned
    # chooses both by CV, bip.selection=bic estimates the variance, bip.noise_scale multiplies the noise
    assert (bip_config(spec).selection, bip_config(spec).noise_scale) == ("intprim", 1.0)
    assert bip_config(spec_from_config(_strip_hydra(_compose(["bip=tuned"])))).selection == "cv"
    assert bip_config(spec_from_config(_strip_hydra(_compose(["bip.selection=bic"])))).selection == "bic"
    assert bip_config(spec_from_config(_strip_hydra(_compose(["bip.noise_scale=10"])))).noise_scale == 10.0
    with pytest.raises(ValueError, match="bip.selection"):
        spec_from_config(_strip_hydra(_compose(["bip.selection=aic"])))
    # loss: squared error summed over DOFs (eq. 2.1), the thesis's literal IMQ constants
    assert (spec.recon, spec.imq_scale) == ("sum", "raw")
    mean = spec_from_config(_strip_hydra(_compose(["model.recon=mean", "model.imq_scale=dim"])))
    assert (mean.recon, mean.imq_scale) == ("mean", "dim")
    with pytest.raises(ValueError, match="model.recon"):
        spec_from_config(_strip_hydra(_compose(["model.recon=median"])))
    # RWAE: shared input/output layers where the agents' DOFs agree (thesis 3.2.2); model.agent_layers=always
    assert spec.extra["config"]["model"]["agent_layers"] == "auto"
    assert _strip_hydra(_compose(["model.agent_layers=always"])).model.agent_layers == "always"
    # learning rate: uniform by default, log-uniform as tuning=log_lr
    assert _strip_hydra(_compose(["tuning=log_lr"])).tuning.space.lr.log is True
    # networks read the pose (thesis); the displacement since the first frame is model.input=displacement
    from regen_bench.stages import model_input, refit_mode
    assert model_input(spec) == "absolute"
    assert model_input(spec_from_config(_strip_hydra(_compose(["model.input=displacement"])))) == "displacement"
    with pytest.raises(ValueError, match="model.input"):
        spec_from_config(_strip_hydra(_compose(["model.input=relative"])))
    # the MTL RWAE's loss weighs the CEL 1 (eq. 3.2); model.cls_weight=W tips it towards the head
    assert _strip_hydra(_compose(["model=mtl_rwae"])).model.cls_weight == 1.0
    # the refit stops where the search did (Table A.1 note); tuning.refit_epochs=full trains to the end
    assert refit_mode(spec) == "search" == refit_mode(spec_from_config(_strip_hydra(_compose(["tuning=log_lr"]))))
    assert refit_mode(spec_from_config(_strip_hydra(_compose(["tuning.refit_epochs=full"])))) == "full"
    with pytest.raises(ValueError, match="tuning.refit_epochs"):
        spec_from_config(_strip_hydra(_compose(["tuning.refit_epochs=last"])))
    # the classifier's trials carry only what it reads
    assert sorted(role_space(spec, "classifier")) == ["dropout", "lr"]
    assert sorted(role_space(spec, "mtl")) == ["dropout", "lam", "latent_dim", "lr"]
    # the basis grid covers 5-12-step segments and 22-75-step whole interactions
    degrees = [int(c[1]) for c in spec.bip["candidates"]]
    assert min(degrees) <= 3 and max(degrees) >= 12
