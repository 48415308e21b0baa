"""model.input: the displacement input is causal, offset-invariant, and streams as it batches."""

import numpy as np
import pytest
import torch

from regen_bench.data import load_dataset, prepare_dataset
from regen_bench.evaluation import run_interaction, stream_interaction
from regen_bench.nets import RWAE, Classifier, limit_threads
from regen_bench.nets.inputs import InputStream, input_width, restore_absolute, transform_input
from regen_bench.pipeline import (BipConfig, GateConfig, MtlPerception, RawPerception, ReGenPipeline,
                                  SeparatePerception, build_library, collect_demos)

CANDIDATES = (("gaussian", 3, 0.08), ("polynomial", 3, None))


@pytest.fixture(scope="module")
def prep():
    limit_threads(1)
    return prepare_dataset(load_dataset("synthetic", seed=0, n_recordings=24), setting="seg", seed=0)


def test_transform_values_and_widths():
    x = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(transform_input(x, "absolute"), x)
    d = transform_input(x, "displacement")
    np.testing.assert_array_equal(d, x - x[0])
    both = transform_input(x, "both")
    assert both.shape == (4, 6) and input_width(3, "both") == 6 and input_width(3, "displacement") == 3
    np.testing.assert_array_equal(both, np.hstack([x, x - x[0]]))
    # the online transform remembers the first frame after reset
    s = InputStream("both")
    np.testing.assert_array_equal(np.stack([s.step(r) for r in x]), both)
    s.reset()
    np.testing.assert_array_equal(s.step(x[2]), np.r_[x[2], 0.0, 0.0, 0.0])
    # the decoder's output back to absolute poses
    np.testing.assert_array_equal(restore_absolute(d, x[0], "displacement"), x)
    np.testing.assert_array_equal(restore_absolute(both, x[0], "both"), x)
    with pytest.raises(ValueError, match="model.input"):
        transform_input(x, "relative")


def _nets(prep, mode, seed=0):
    torch.manual_seed(seed)
    d_o = input_width(prep.observed[0].shape[1], mode)
    k = len(prep.class_names)
    clf = Classifier(d_o, k, hidden=16, dropout=0.0).eval()
    mtl = RWAE(d_o, latent_dim=5, hidden=16, n_classes=k, dropout=0.0).eval()
    rwae = RWAE(d_o, latent_dim=5, hidden=16, dropout=0.0).eval()
    return {"cl": RawPerception(clf, mode), "mtl": MtlPerception(mtl, mode),
            "sep": SeparatePerception(rwae, clf, mode)}


@pytest.mark.parametrize("mode", ["displacement", "both"])
def test_changing_the_future_leaves_past_outputs_unchanged(prep, mode):
    x = prep.observed[int(prep.test_idx[0])]
    t = x.shape[0] // 2
    changed = x.copy()
    changed[t:] += np.random.default_rng(0).normal(size=changed[t:].shape)
    for name, perception in _nets(prep, mode).items():
        rep_a, p_a = perception.run(x)
        rep_b, p_b = perception.run(changed)
        np.testing.assert_allclose(p_a[:t], p_b[:t], atol=1e-6, err_msg=name)
        np.testing.assert_allclose(rep_a[:t], rep_b[:t], atol=1e-6, err_msg=name)
        assert not np.allclose(p_a[t:], p_b[t:], atol=1e-6), name


def test_a_constant_offset_changes_nothing_under_displacement(prep):
    x = prep.observed[int(prep.test_idx[0])]
    offset = np.random.default_rng(1).normal(size=x.shape[1])  # where a person stands, their posture
    for mode, invariant in (("displacement", True), ("absolute", False)):
        for name, perception in _nets(prep, mode).items():
            p_a, p_b = perception.run(x)[1], perception.run(x + offset)[1]
            assert np.allclose(p_a, p_b, atol=1e-6) == invariant, (mode, name)
            if perception.latent:
                z_a, z_b = perception.run(x)[0], perception.run(x + offset)[0]
                assert np.allclose(z_a, z_b, atol=1e-6) == invariant, (mode, name)


@pytest.mark.parametrize("mode", ["displacement", "both"])
def test_streaming_equals_batch_under_the_input_variants(prep, mode):
    perceptions = _nets(prep, mode, seed=3)
    for name in ("cl", "mtl"):
        perception = perceptions[name]
        if perception.latent:
            net = perception.encoder
            obs = [net.encode(perception.network_input(x)) for x in prep.observed]
            ctl = [net.encode(perception.network_input(x)) for x in prep.controlled]
        else:
            obs, ctl = list(prep.observed), list(prep.controlled)
        demos, offsets = collect_demos(prep.segments, obs, ctl, prep.train_idx, len(prep.class_names))
        lib = build_library(demos, offsets, prep.class_names, prep.class_cyclic, obs[0].shape[1],
                            BipConfig(candidates=CANDIDATES, criterion="bic"))
        pipe = ReGenPipeline(perception, lib, GateConfig(y_threshold=0.0), prep.norm_observed,
                             prep.norm_controlled)
        for i in list(prep.test_idx)[:2]:
            batch = run_interaction(pipe, prep.observed[i], prep.controlled[i][0])
            cmds, prims, phases, _ = stream_interaction(pipe, prep.raw_observed[i], prep.raw_controlled[i][0])
            np.testing.assert_array_equal(batch.primitives, prims, err_msg=name)
            np.testing.assert_allclose(batch.commands, cmds, rtol=0, atol=1e-4, err_msg=name)
            np.testing.assert_allclose(batch.phases, phases, rtol=0, atol=2e-3, equal_nan=True)


def test_latent_commands_are_absolute_poses_under_displacement(prep):
    """The RWAE decodes the controlled agent's displacement; the command adds the robot's start pose."""
    perception = _nets(prep, "displacement")["mtl"]
    start = prep.controlled[int(prep.test_idx[0])][0]
    rep0 = perception.represent_controlled(start)
    raw = perception.encoder.decode_sequence(np.stack([rep0, rep0]), agent=1)[-1]
    np.testing.assert_allclose(perception.decode(rep0, rep0), raw + start, atol=1e-12)
    moved = perception.represent_controlled(start + 1.0)  # the same displacement, another start pose
    np.testing.assert_allclose(moved, rep0, atol=1e-12)
    np.testing.assert_allclose(perception.decode(rep0, rep0), raw + start + 1.0, atol=1e-12)
