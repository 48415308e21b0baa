"""bip.filter (ekf | enkf | pf) and bip.library (per_class | single) through the pipeline:
configuration errors, cache keys, the library's filters, determinism, the single library."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_module

from regen_bench import app
from regen_bench.bip import BipFilter, EnsembleFilter, ParticleFilter
from regen_bench.bip.options import FILTER_DEFAULTS, validate_bip_config
from regen_bench.data import load_dataset, prepare_dataset
from regen_bench.evaluation import evaluate_pipeline
from regen_bench.nets import Classifier, limit_threads
from regen_bench.pipeline import BipConfig, GateConfig, RawPerception, ReGenPipeline, build_library, collect_demos
from regen_bench.pipeline.artifacts import load_library, save_library
from regen_bench.pipeline.library import SINGLE_CLASS, collect_single
from regen_bench.library_stage import library_key
from regen_bench.validation import ConfigError

CANDIDATES = (("gaussian", 3, 0.08), ("polynomial", 3, None))


def _cfg(*overrides):
    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        return compose("config", overrides=list(overrides))


@pytest.mark.parametrize("overrides,key,given", [
    (["bip.filter=enkf", "bip.ensemble_size=1"], "bip.ensemble_size", "1"),
    (["bip.filter=pf", "bip.n_particles=0"], "bip.n_particles", "0"),
    (["bip.filter=ukf"], "bip.filter", "'ukf'"),
    (["bip.library=single", "segmentation=seg"], "bip.library", "'seg'"),
    (["bip.library=single", "segmentation=segw"], "bip.library", "'segw'"),
    (["bip.filter=pf", "bip.resample_ratio=1.5"], "bip.resample_ratio", "1.5"),
])
def test_bad_filter_options_fail_at_configuration_time(overrides, key, given):
    with pytest.raises(ConfigError) as info:
        app.spec_from_config(_cfg(*overrides))
    msg = str(info.value)
    assert key in msg and given in msg, msg


def test_good_filter_options_validate():
    for o in (["bip.filter=enkf", "bip.ensemble_size=30", "bip.ensemble_init=prior"],
              ["bip.filter=pf", "bip.n_particles=200"], ["bip.library=single", "segmentation=noseg"]):
        app.spec_from_config(_cfg(*o))
    with pytest.raises(ValueError, match="bip.library"):
        validate_bip_config({"library": "single"}, "seg")


def _key(bip: dict) -> str:
    spec = SimpleNamespace(bip=bip, level="segment", zcv_threshold=None, segment_source="auto", seed=0)
    return library_key(spec, "raw", "data-abc")


def test_library_key_includes_the_filter_and_only_the_settings_it_reads():
    from omegaconf import OmegaConf

    bip = OmegaConf.to_container(_cfg().bip, resolve=True)
    legacy = {k: v for k, v in bip.items() if k not in FILTER_DEFAULTS and k != "selection"}
    assert _key(bip) == _key(legacy)  # the thesis setting keeps the key it had before these options
    assert _key({**bip, "selection": "cv"}) != _key(bip) != _key({**bip, "selection": "bic"})
    enkf = {**bip, "filter": "enkf"}
    assert _key(enkf) != _key(bip)
    assert _key({**enkf, "ensemble_size": 40}) != _key(enkf)
    assert _key({**enkf, "ensemble_init": "prior"}) != _key(enkf)
    assert _key({**bip, "ensemble_size": 40}) == _key(bip)          # the EKF does not read it
    assert _key({**enkf, "n_particles": 40}) == _key(enkf)          # nor does the EnKF read this
    pf = {**bip, "filter": "pf"}
    assert len({_key(pf), _key({**pf, "n_particles": 300}), _key({**pf, "roughening": 0.0}), _key(enkf)}) == 4
    assert _key({**bip, "library": "single"}) != _key(bip)


@pytest.fixture(scope="module")
def prep():
    limit_threads(1)
    return prepare_dataset(load_dataset("synthetic", seed=0, n_recordings=60), setting="noseg", seed=0)


def _pipeline(prep, **cfg):
    demos, offsets = collect_demos(prep.segments, prep.observed, prep.controlled, prep.train_idx,
                                   len(prep.class_names))
    names, cyclic = prep.class_names, prep.class_cyclic
    config = BipConfig(candidates=CANDIDATES, criterion="bic", seed=5, **cfg)
    if config.library == "single":
        demos, offsets = collect_single(demos, offsets)
        names, cyclic = (SINGLE_CLASS,), (False,)
    lib = build_library(demos, offsets, names, cyclic, prep.observed[0].shape[1], config)
    torch.manual_seed(0)
    clf = Classifier(prep.observed[0].shape[1], len(prep.class_names), hidden=8, dropout=0.0).eval()
    return ReGenPipeline(RawPerception(clf), lib, GateConfig(), prep.norm_observed, prep.norm_controlled), \
        (demos, offsets, names, cyclic, config, lib)


def _evaluate(pipe, prep):
    t = list(prep.test_idx)
    res, _ = evaluate_pipeline(pipe, [prep.observed[i] for i in t], [prep.controlled[i] for i in t],
                               [prep.raw_controlled[i] for i in t], [prep.raw_observed[i] for i in t],
                               [prep.targets[i] for i in t], fps=prep.fps, stream=False)
    return res


def _hold_mse(prep):
    return float(np.mean(np.concatenate([((prep.controlled[i][0] - prep.controlled[i]) ** 2).ravel()
                                         for i in prep.test_idx])))


@pytest.mark.parametrize("kind,cls,extra", [
    ("ekf", BipFilter, {}), ("enkf", EnsembleFilter, {"ensemble_init": "prior", "ensemble_size": 100}),
    ("pf", ParticleFilter, {})])
def test_library_builds_the_chosen_filter_and_is_reproducible(prep, kind, cls, extra, tmp_path):
    # The margin over holding still is a claim about the anchored variant (bip=anchored): with the
    # thesis setting (observed agent only) a raw-joint BIP does not see the controlled person's offsets
    # and scores about as holding still does (README, "Thesis defaults").
    pipe, (demos, offsets, names, cyclic, config, lib) = _pipeline(prep, filter=kind, anchor=True, **extra)
    assert isinstance(lib.make_filter(0), cls)
    a, b = _evaluate(pipe, prep), _evaluate(pipe, prep)
    assert a["optimal"]["bip_mse"] == b["optimal"]["bip_mse"]  # same command, same numbers
    assert a["optimal"]["coverage"] == 1.0 and np.isfinite(a["nn"]["bip_mse"])
    if kind != "pf":  # the PF with as many particles as demos (12 here) degenerates: no claim
        assert a["optimal"]["bip_mse"] < _hold_mse(prep), (kind, a["optimal"]["bip_mse"], _hold_mse(prep))
    save_library(tmp_path, demos, offsets, names, cyclic, prep.observed[0].shape[1], config, lib)
    loaded = load_library(tmp_path)
    assert loaded.config == config and isinstance(loaded.make_filter(0), cls)


def test_particle_count_below_the_demos_fails_naming_the_option(prep):
    with pytest.raises(ValueError, match=r"bip\.n_particles: .*demonstrations"):
        _pipeline(prep, filter="pf", n_particles=2)
    _pipeline(prep, filter="pf", n_particles=2, ensemble_init="prior")  # fine from the prior


def test_single_library_needs_no_classifier(prep):
    pipe, (*_, lib) = _pipeline(prep, filter="enkf", library="single", anchor=True)
    assert lib.class_names == (SINGLE_CLASS,) and len(lib.primitives) == 1
    assert lib.n_demos[0] == len(prep.train_idx)  # every training interaction, whole
    res = _evaluate(pipe, prep)
    for mode in ("optimal", "nn"):
        assert res[mode]["coverage"] == 1.0
    assert res["optimal"]["bip_mse"] == res["nn"]["bip_mse"]  # no classification to differ
    # Whether one multimodal eBIP beats holding still is a finding, not an invariant: on the revised
    # synthetic set (60 recordings, whole interactions with 5-9 repetitions) it does in the default
    # recorded frame (measured 0.167 vs 0.375 anchored) and does not in the robot frame (1.47 vs 1.24);
    # the report shows it beside the gated library and the hold baseline.
    assert np.isfinite(res["nn"]["bip_mse"]) and res["nn"]["bip_mse"] > 0
