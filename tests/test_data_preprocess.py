import json

import numpy as np
import pytest

from regen_bench.data import (Normalizer, PreparedData, pad_sequences, prepare_dataset, resample_trajectory,
                              split_train_test, stratified_kfold)
from regen_bench.data.preprocess import map_segments, resampled_length
from regen_bench.data.types import Segment

from _data_helpers import shared_file, synthetic


def test_resampling_is_anti_aliased_and_keeps_slow_motion():
    t = np.arange(400) / 40.0
    slow = np.sin(2 * np.pi * 0.5 * t)
    fast = 0.5 * np.sin(2 * np.pi * 7.5 * t)  # above the 2.5 Hz Nyquist rate of 5 Hz
    y = resample_trajectory(np.stack([slow + fast, slow], 1), 40.0, 5.0)
    assert y.shape == (resampled_length(400, 40.0, 5.0), 2) == (50, 2)
    ref = np.sin(2 * np.pi * 0.5 * np.arange(50) / 5.0)
    assert np.abs(y[3:-3, 1] - ref[3:-3]).max() < 0.02
    assert np.abs(y[3:-3, 0] - ref[3:-3]).max() < 0.1  # the 7.5 Hz part is filtered, not aliased
    y2 = resample_trajectory(np.stack([slow, slow], 1), 30.0, 4.0)  # a non-integer ratio
    assert y2.shape[0] == resampled_length(400, 30.0, 4.0)


def test_map_segments_keeps_them_contiguous_and_non_empty():
    segs = (Segment(0, 10, 0), Segment(10, 12, 1), Segment(12, 14, 2), Segment(14, 80, 3))
    out = map_segments(segs, 80, 10, 40.0, 5.0)
    assert out[0].start == 0 and out[-1].stop == 10
    assert all(s.n_steps >= 1 for s in out) and all(a.stop == b.start for a, b in zip(out[:-1], out[1:]))
    assert [s.label for s in out] == [0, 1, 2, 3]


def test_normalizer_round_trip_and_json():
    rng = np.random.default_rng(0)
    arrays = [rng.normal(3.0, 2.0, size=(n, 4)) for n in (5, 9)]
    arrays[0][:, 3] = 1.0
    arrays[1][:, 3] = 1.0
    norm = Normalizer.fit(arrays)
    z = norm.transform(np.concatenate(arrays))
    assert np.allclose(z[:, :3].mean(0), 0) and np.allclose(z[:, :3].std(0), 1)
    assert norm.std[3] == 1e-8
    back = Normalizer.from_dict(json.loads(json.dumps(norm.to_dict())))
    np.testing.assert_allclose(back.inverse_transform(z), np.concatenate(arrays))
    with pytest.raises(ValueError, match="last dimension"):
        norm.transform(np.zeros((2, 3)))


def test_pad_sequences():
    batch, mask = pad_sequences([np.ones((3, 2)), np.ones((5, 2))])
    assert batch.shape == (2, 5, 2) and batch.dtype == np.float64 and mask.sum() == 8
    assert not mask[0, 3:].any() and batch[0, 3:].sum() == 0
    t, m = pad_sequences([np.array([1, 2]), np.array([3])], pad_value=-1)
    assert t.dtype.kind == "i" and t.tolist() == [[1, 2], [3, -1]]


def test_splits_are_stratified_grouped_and_seeded():
    labels = np.repeat(np.arange(4), 25)
    tr, te = split_train_test(labels, 0.2, np.random.default_rng(0))
    assert np.bincount(labels[te]).tolist() == [5] * 4 and len(np.intersect1d(tr, te)) == 0
    tr2, te2 = split_train_test(labels, 0.2, np.random.default_rng(0))
    assert np.array_equal(te, te2)
    groups = np.tile(np.arange(10), 10)
    tr, te = split_train_test(labels, 0.2, np.random.default_rng(1), groups=groups)
    assert not set(groups[tr]) & set(groups[te]) and 0.1 <= te.size / 100 <= 0.3
    folds = stratified_kfold(labels, tr, 3, np.random.default_rng(0))
    assert len(folds) == 3
    vals = np.concatenate([v for _, v in folds])
    assert sorted(vals.tolist()) == sorted(tr.tolist())
    for fit, val in folds:
        assert not set(fit) & set(val)
        assert np.ptp(np.bincount(labels[val], minlength=4)) <= 2


@pytest.fixture(scope="module")
def prepared():
    ds = synthetic()
    return ds, {s: prepare_dataset(ds, setting=s) for s in ("seg", "segw", "noseg")}


def test_prepare_dataset_shapes(prepared):
    ds, preps = prepared
    p = preps["seg"]
    assert isinstance(p, PreparedData) and p.fps == 5.0 and p.n_recordings == 192
    assert p.class_names == ds.segment_names and p.class_cyclic == ds.segment_cyclic
    for o, c, raw, t, segs in zip(p.observed, p.controlled, p.raw_observed, p.targets, p.segments):
        assert o.shape[1] == 45 and c.shape == (o.shape[0], 45) and raw.shape == o.shape
        assert t.shape == (o.shape[0],) and t.dtype == np.int64
        assert segs[0].start == 0 and segs[-1].stop == o.shape[0]
        assert all(a.stop == b.start and b.n_steps > 0 for a, b in zip(segs[:-1], segs[1:]))
    train = np.concatenate([p.observed[i] for i in p.train_idx])
    assert np.allclose(train.mean(0), 0, atol=1e-9) and np.allclose(train.std(0), 1)
    np.testing.assert_allclose(p.norm_observed.inverse_transform(p.observed[7]), p.raw_observed[7])
    groups = np.array([r.group for r in ds.recordings])
    assert not set(groups[p.train_idx]) & set(groups[p.test_idx])
    assert all(set(v) <= set(p.train_idx) for _, v in p.folds) and len(p.folds) == 3
    assert np.all(p.class_weights == 1)
    bo, bc, bt, mask = p.padded(p.train_idx[:4])
    assert bo.shape[:2] == bt.shape == mask.shape and (bt[~mask] == -1).all()


def test_settings_targets_and_weights(prepared):
    _, preps = prepared
    noseg = preps["noseg"]
    assert noseg.class_names == ("wave", "handshake", "rocket", "parachute")
    assert all(len(s) == 1 and (t == lab).all() for s, t, lab in zip(noseg.segments, noseg.targets, noseg.interaction))
    segw = preps["segw"]
    w = segw.class_weights
    counts = np.bincount(np.concatenate([segw.targets[i] for i in segw.train_idx]), minlength=7)
    assert w.mean() == pytest.approx(1.0)
    np.testing.assert_allclose(w * counts, (w * counts)[0])  # eq. 3.2: inverse proportion
    assert segw.fingerprint != preps["seg"].fingerprint
    assert prepare_dataset(synthetic(), setting="seg").fingerprint == preps["seg"].fingerprint


def test_prepare_rejects_bad_arguments(prepared):
    ds, _ = prepared
    with pytest.raises(ValueError, match="setting"):
        prepare_dataset(ds, setting="both")
    with pytest.raises(ValueError, match="segment_source"):
        prepare_dataset(ds, segment_source="magic")
    with pytest.raises(ValueError, match="unknown DOF"):
        prepare_dataset(ds, observed_dofs=["Nose_x"])


def test_prepare_selects_dofs():
    p = prepare_dataset(synthetic(1, 8), setting="noseg", n_folds=0,
                        observed_dofs=["RightHand_x", "RightHand_y", "RightHand_z"], controlled_dofs=[42, 43, 44])
    assert p.observed[0].shape[1] == 3 and p.dof_names_controlled == ("RightHand_x", "RightHand_y", "RightHand_z")


def test_prepare_real_data_uses_publisher_split_and_zcv():
    path = shared_file("data", "nuisi", "traj_data.npz")
    from regen_bench.data import load_dataset
    ds = load_dataset("nuisi", path=str(path), allow_pickle=True)
    p = prepare_dataset(ds, setting="segw")
    assert p.segment_source == "zcv" and p.test_idx.size == 11 and p.fps == 5.0
    assert all(t.shape == (o.shape[0],) for t, o in zip(p.targets, p.observed))
    with pytest.raises(ValueError, match="annotations"):
        prepare_dataset(ds, segment_source="annotations")


def test_cv_folds_keep_subject_pairs_apart():
    """Thesis-like protocol: no pair in a fold's training and validation parts (StratifiedGroupKFold)."""
    labels = np.repeat(np.arange(4), 30)
    groups = np.tile(np.arange(12), 10)
    tr, _ = split_train_test(labels, 0.2, np.random.default_rng(1), groups=groups)
    folds = stratified_kfold(labels, tr, 3, np.random.default_rng(0), groups=groups)
    assert sorted(np.concatenate([v for _, v in folds]).tolist()) == sorted(tr.tolist())
    for fit, val in folds:
        assert not set(groups[fit]) & set(groups[val])
        assert set(labels[val]) == set(range(4))
    again = stratified_kfold(labels, tr, 3, np.random.default_rng(0), groups=groups)
    assert all(np.array_equal(a[1], b[1]) for a, b in zip(folds, again))
    with pytest.raises(ValueError, match="subject pairs"):
        stratified_kfold(labels, tr[groups[tr] < 2], 3, np.random.default_rng(0), groups=groups)


def test_prepared_synthetic_folds_are_grouped_by_pair():
    from regen_bench.data import load_dataset, prepare_dataset

    ds = load_dataset("synthetic", seed=0, n_recordings=48)
    prep = prepare_dataset(ds, setting="noseg", seed=0, n_folds=2)
    groups = np.array([r.group for r in ds.recordings])
    for fit, val in prep.folds:
        assert not set(groups[fit]) & set(groups[val])
