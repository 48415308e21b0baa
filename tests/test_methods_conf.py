"""The recognizer and generator groups: aliases of model=, validated keys, cell names, the methods grid."""

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from regen_bench.app import spec_from_config
from regen_bench.methods.options import method_cell_name
from regen_bench.stages import search_key
from regen_bench.validation import ConfigError


def _spec(overrides):
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        cfg = compose("config", overrides=overrides)
    return spec_from_config(cfg)


@pytest.mark.parametrize("name", ["mtl_rwae", "rwae_cl", "cl"])
def test_recognizer_is_the_model_group_with_the_same_keys_and_cells(name):
    a, b = _spec([f"recognizer={name}"]), _spec([f"model={name}"])
    assert a.cell == b.cell == f"{name}-seg"
    cfg_a = {k: v for k, v in a.extra["config"].items() if k != "recognizer"}
    assert cfg_a == b.extra["config"] and a.model_name == b.model_name and a.hidden == b.hidden
    role = {"mtl_rwae": "mtl", "rwae_cl": "rwae", "cl": "classifier"}[name]
    assert search_key(a, role, "d", "p") == search_key(b, role, "d", "p")  # cache keys do not move


def test_linear_recognizer_and_the_generators_name_their_cells():
    assert _spec(["recognizer=linear"]).cell == "logreg-seg"
    assert _spec(["recognizer=linear", "generator=promp", "segmentation=noseg"]).cell == "logreg+promp-noseg"
    assert _spec(["model=cl", "generator=regressor"]).cell == "cl+regressor-seg"
    assert _spec([]).generator == {"name": "bip"} and _spec([]).cell == "mtl_rwae-seg"
    assert method_cell_name("cl", "bip", "segw") == "cl-segw"


@pytest.mark.parametrize("overrides,key", [
    (["model=cl", "recognizer=rwae_cl"], "recognizer.name"),
    (["generator=promp", "generator.n_speeds=0"], "generator.n_speeds"),
    (["generator=promp", "generator.prior_reg=0"], "generator.prior_reg"),
    (["generator=promp", "generator.candidates=[[gaussian,0,0.1]]"], "generator.candidates"),
    (["generator=bip", "generator.name=transformer"], "generator.name"),
    (["generator=bip", "+generator.factory=not a path"], "generator.factory"),
    (["generator=promp", "bip.library=single", "segmentation=noseg"], "bip.library"),
])
def test_bad_method_settings_name_the_key(overrides, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        _spec(overrides)


def test_the_methods_sweep_is_the_recognizer_by_generator_grid_on_seg_and_noseg():
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        cfg = compose("config", overrides=["+sweep=methods", "data=nuisi"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert sorted(params.recognizer.split(",")) == ["cl", "linear", "mtl_rwae", "rwae_cl"]
    assert sorted(params.generator.split(",")) == ["bip", "promp", "regressor"]
    assert sorted(params.segmentation.split(",")) == ["noseg", "seg"]
    assert OmegaConf.select(cfg, "sweep_name") == "nuisi-quick-methods"
