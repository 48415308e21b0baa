"""The ReGen pipeline on synthetic data: BIP vs hold-still, streaming == batch, artifacts round trip."""

import numpy as np
import pytest
import torch

from regen_bench.data import load_dataset, prepare_dataset
from regen_bench.evaluation import evaluate_pipeline, run_interaction, stream_interaction
from regen_bench.nets import Classifier, RWAE, limit_threads
from regen_bench.pipeline import (BipConfig, GateConfig, MtlPerception, RawPerception, ReGenPipeline,
                                  build_library, collect_demos)
from regen_bench.pipeline.artifacts import save_library, save_pipeline
from regen_bench.pipeline.regen import load_pipeline

CANDIDATES = (("gaussian", 3, 0.08), ("gaussian", 4, 0.05), ("polynomial", 3, None))


@pytest.fixture(scope="module")
def prep():
    limit_threads(1)
    return prepare_dataset(load_dataset("synthetic", seed=0, n_recordings=96), setting="seg", seed=0)


def _anchor_of(option: str) -> bool:
    """``bip.anchor`` of a conf/bip option, as a cell reads it."""
    from hydra import compose, initialize_config_module

    from regen_bench.app import spec_from_config
    from regen_bench.library_stage import bip_config

    with initialize_config_module(version_base="1.3", config_module="regen_bench.conf"):
        cfg = compose("config", overrides=[f"bip={option}"])
    return bip_config(spec_from_config(cfg)).anchor


def _library(prep, observed, controlled, anchor=False):
    demos, offsets = collect_demos(prep.segments, observed, controlled, prep.train_idx, len(prep.class_names))
    cfg = BipConfig(candidates=CANDIDATES, criterion="bic", anchor=anchor)
    return build_library(demos, offsets, prep.class_names, prep.class_cyclic, observed[0].shape[1], cfg), \
        demos, offsets, cfg


def _untrained_classifier(prep, seed=0):
    torch.manual_seed(seed)
    return Classifier(prep.observed[0].shape[1], len(prep.class_names), hidden=16, dropout=0.0).eval()


def _hold_mse(prep):
    return float(np.mean(np.concatenate([((prep.controlled[i][0] - prep.controlled[i]) ** 2).ravel()
                                         for i in prep.test_idx])))


@pytest.fixture(scope="module")
def prep_robot():
    limit_threads(1)
    ds = load_dataset("synthetic", seed=0, n_recordings=96, frame="robot")
    return prepare_dataset(ds, setting="seg", seed=0)


def _anchored_optimal_bip_mse(prep) -> float:
    lib, *_ = _library(prep, list(prep.observed), list(prep.controlled), anchor=_anchor_of("anchored"))
    pipe = ReGenPipeline(RawPerception(_untrained_classifier(prep)), lib, GateConfig(),
                         prep.norm_observed, prep.norm_controlled)
    test = list(prep.test_idx)
    res, _ = evaluate_pipeline(pipe, [prep.observed[i] for i in test], [prep.controlled[i] for i in test],
                               [prep.raw_controlled[i] for i in test], [prep.raw_observed[i] for i in test],
                               [prep.targets[i] for i in test], fps=prep.fps, stream=False)
    assert res["optimal"]["coverage"] == 1.0
    return float(res["optimal"]["bip_mse"])


def test_anchored_raw_bip_with_optimal_classification_beats_holding_still(prep, prep_robot):
    # The default (recorded, world) coordinates: measured 0.098 vs 0.42 hold-still (seed 0, 96
    # recordings; 0.02 vs 0.22 with the generator before the continuous-cycle revision).
    bip, hold = _anchored_optimal_bip_mse(prep), _hold_mse(prep)
    assert bip < 0.5 * hold, (bip, hold)
    # The robot-frame variant: measured 1.06 vs 1.63 (0.33 vs 0.81 with the previous generator): the
    # anchored BIP still beats holding still, by a smaller margin on the longer, jittered cycles.
    bip, hold = _anchored_optimal_bip_mse(prep_robot), _hold_mse(prep_robot)
    assert bip < 0.8 * hold, (bip, hold)


def _latent_pipeline(prep):
    """An untrained tiny MTL RWAE (seeded by the caller) and a latent BIP library -> a pipeline."""
    net = RWAE(prep.observed[0].shape[1], latent_dim=6, hidden=16, n_classes=len(prep.class_names),
               dropout=0.0).eval()
    obs = [net.encode(x).astype(np.float64) for x in prep.observed]
    ctl = [net.encode(x).astype(np.float64) for x in prep.controlled]
    lib, *_ = _library(prep, obs, ctl)
    pipe = ReGenPipeline(MtlPerception(net), lib, GateConfig(y_threshold=0.0), prep.norm_observed,
                         prep.norm_controlled)
    return pipe


def test_streaming_equals_batch_step_by_step(prep):
    torch.manual_seed(1)
    pipe = _latent_pipeline(prep)
    for i in list(prep.test_idx)[:4]:
        batch = run_interaction(pipe, prep.observed[i], prep.controlled[i][0])
        cmds, prims, phases, secs = stream_interaction(pipe, prep.raw_observed[i], prep.raw_controlled[i][0])
        np.testing.assert_array_equal(batch.primitives, prims)
        # the networks run in float32: whole-sequence and step-wise passes round differently, and over
        # the long continuous-cycle recordings (up to 90 steps) the filter amplifies that rounding in the
        # phase (measured up to 7e-4, seed 0; 2.6e-3 with the partial demos' prior fill-in of library
        # stage 3, 5.9e-3 on the synthetic set with wrist tremor) and the commands (measured up to
        # 4.7e-4, 1.7e-3 with the tremor); a non-causal or wrongly fed step differs by 0.1 or more
        np.testing.assert_allclose(batch.phases, phases, rtol=0, atol=1e-2, equal_nan=True)
        np.testing.assert_allclose(batch.commands, cmds, rtol=0, atol=3e-3)
        assert (secs > 0).all()
    assert (prims >= 0).any(), "with y_threshold 0 the gate infers at every step"


def test_step_output_is_in_metres_and_reset_restores_the_start(prep):
    # anchored: the first command starts from the robot's own pose (bip=anchored)
    lib, demos, offsets, cfg = _library(prep, list(prep.observed), list(prep.controlled),
                                        anchor=_anchor_of("anchored"))
    pipe = ReGenPipeline(RawPerception(_untrained_classifier(prep)), lib, GateConfig(y_threshold=0.0),
                         prep.norm_observed, prep.norm_controlled)
    i = int(prep.test_idx[0])
    start = prep.raw_controlled[i][0]
    pipe.reset(start)
    outs = [pipe.step(x) for x in prep.raw_observed[i][:5]]
    assert outs[0].primitive is not None and outs[0].controlled.shape == start.shape
    assert np.abs(outs[0].controlled - start).max() < 0.5  # metres, near the robot's own pose
    assert all(o.bip_seconds > 0 and o.step_seconds >= o.bip_seconds for o in outs)
    pipe.reset(start)
    again = pipe.step(prep.raw_observed[i][0])
    np.testing.assert_allclose(again.controlled, outs[0].controlled, atol=1e-12)


def test_pipeline_round_trips_through_its_artifacts(prep, tmp_path):
    lib, demos, offsets, cfg = _library(prep, list(prep.observed), list(prep.controlled))
    save_library(tmp_path / "lib", demos, offsets, prep.class_names, prep.class_cyclic,
                 prep.observed[0].shape[1], cfg, lib)
    clf = _untrained_classifier(prep)
    save_pipeline(tmp_path / "run", kind="cl", library_dir=tmp_path / "lib", nets={"classifier": clf},
                  observed_norm=prep.norm_observed, controlled_norm=prep.norm_controlled,
                  gate=GateConfig())
    a = ReGenPipeline(RawPerception(clf), lib, GateConfig(), prep.norm_observed, prep.norm_controlled)
    b = load_pipeline(tmp_path / "run")
    i = int(prep.test_idx[1])
    for p in (a, b):
        p.reset(prep.raw_controlled[i][0])
    for x in prep.raw_observed[i]:
        oa, ob = a.step(x), b.step(x)
        assert oa.primitive == ob.primitive
        np.testing.assert_allclose(oa.controlled, ob.controlled, atol=1e-9)
    with pytest.raises(ValueError, match="manifest"):
        load_pipeline(tmp_path)


def test_thesis_bip_reads_only_the_robots_start_pose_of_the_controlled_agent(prep):
    """Default (thesis) BIP: the recorded controlled agent enters only as the robot's start pose."""
    assert _anchor_of("default") is False
    torch.manual_seed(2)
    pipe = _latent_pipeline(prep)
    test = list(prep.test_idx)[:3]
    rng = np.random.default_rng(0)
    scrambled = [np.vstack([c[:1], rng.normal(size=c[1:].shape)]) for c in (prep.controlled[i] for i in test)]
    args = dict(observed=[prep.observed[i] for i in test], controlled_m=[prep.raw_controlled[i] for i in test],
                observed_m=[prep.raw_observed[i] for i in test], targets=[prep.targets[i] for i in test],
                fps=prep.fps, stream=False)
    _, gen_a = evaluate_pipeline(pipe, controlled=[prep.controlled[i] for i in test], **args)
    _, gen_b = evaluate_pipeline(pipe, controlled=scrambled, **args)
    for mode in ("optimal", "nn"):
        for a, b in zip(gen_a[mode], gen_b[mode]):
            np.testing.assert_array_equal(a, b)
    # a different start pose does change what the robot does
    other = run_interaction(pipe, prep.observed[test[0]], prep.controlled[test[0]][0] + 1.0)
    first = run_interaction(pipe, prep.observed[test[0]], prep.controlled[test[0]][0])
    assert not np.allclose(other.commands, first.commands)


def test_basis_candidates_keep_each_demo_fit_overdetermined():
    from regen_bench.pipeline.library import SAMPLES_PER_BASIS, fittable_candidates

    grid = [("gaussian", 3, 0.08), ("gaussian", 8, 0.015), ("gaussian", 24, 0.002), ("polynomial", 5, None)]
    short = [np.zeros((n, 2)) for n in (6, 8, 10)]          # 5 Hz segments: median 8 steps
    assert fittable_candidates(grid, short) == [("gaussian", 3, 0.08)]
    long = [np.zeros((n, 2)) for n in (40, 50, 60)]         # whole NoSeg interactions
    assert fittable_candidates(grid, long) == [tuple(c) for c in grid]
    tiny = [np.zeros((3, 2))] * 2                           # nothing fits: the smallest candidate
    assert fittable_candidates(grid, tiny) == [("gaussian", 3, 0.08)]
    assert SAMPLES_PER_BASIS >= 2


def test_cache_off_cell_computes_optimal_although_it_is_cached(prep, tmp_path):
    """Issue 23: with cache=false and the optimal entry published by a cached run, the cell failed
    with KeyError 'optimal' (StageCache.lookup ignored ``enabled``)."""
    from types import SimpleNamespace

    from regen_bench.cache import StageCache
    from regen_bench.evaluation.cell_metrics import evaluate_pipeline_cached

    lib, *_ = _library(prep, list(prep.observed), list(prep.controlled))
    pipe = ReGenPipeline(RawPerception(_untrained_classifier(prep)), lib, GateConfig(),
                         prep.norm_observed, prep.norm_controlled)
    spec = SimpleNamespace(gate={"y_threshold": 0.6, "delta_threshold": 0.95}, level="segment", seed=0)
    test = list(prep.test_idx)[:3]
    out = {}
    for enabled in (True, False):
        with StageCache(tmp_path, enabled=enabled) as cache:
            stages = []
            res, _ = evaluate_pipeline_cached(cache, spec, pipe, prep, test, "lib-key", stages, 0)
            assert set(res) == {"optimal", "nn"} and not stages[-1]["reused"]
            out[enabled] = res
    assert out[True]["optimal"]["bip_mse"] == out[False]["optimal"]["bip_mse"]
    # per-recording values: one per test recording, pooled MSE = their step-weighted mean
    for mode in ("optimal", "nn"):
        m, per = out[False][mode], out[False][mode]["per_recording"]
        assert all(len(v) == len(test) for v in per.values())
        steps = np.array([len(prep.targets[i]) for i in test])
        assert np.isclose(np.sum(np.array(per["bip_mse"]) * steps) / steps.sum(), m["bip_mse"])
        assert np.isclose(m["bip_mse_median"], np.median(per["bip_mse"]))
        assert m["locked"] == sum(per["locked"])
        assert 0 <= m["phase_mae"] <= 1 if m["coverage"] > 0 else np.isnan(m["phase_mae"])
