from dataclasses import replace

import numpy as np
import pytest

from regen_bench.data import (DataError, load_archive, load_buetepage, load_dataset, write_archive,
                              write_buetepage)
from regen_bench.data.validation import fill_gaps

from _data_helpers import shared_file, synthetic


@pytest.fixture(scope="module")
def small():
    return synthetic(1, 8)


@pytest.fixture(scope="module")
def bp_root(small, tmp_path_factory):
    return write_buetepage(small, tmp_path_factory.mktemp("bp"))


def test_synthetic_via_load_dataset_and_unknown_options():
    ds = load_dataset("synthetic", seed=1, n_recordings=8, interpolate_gaps=0)  # default frame: as recorded
    assert ds.fingerprint() == synthetic(1, 8).fingerprint() and ds.meta["frame"]["frame"] == "recorded"
    robot = load_dataset("synthetic", seed=1, n_recordings=8, frame="robot")
    assert robot.meta["frame"]["frame"] == "robot" and robot.fingerprint() != ds.fingerprint()
    with pytest.raises(ValueError, match="bogus.*synthetic"):
        load_dataset("synthetic", bogus=1)
    with pytest.raises(ValueError, match="unknown loader"):
        load_dataset("nope")
    with pytest.raises(ValueError, match="path"):
        load_dataset("archive")


def test_archive_round_trip(small, tmp_path):
    ds = replace(small, recordings=tuple(replace(r, split="train" if i % 2 else "test")
                                         for i, r in enumerate(small.recordings)))
    p = write_archive(ds, tmp_path / "a.npz")
    back = load_dataset("archive", path=str(p), frame="recorded")
    assert back.fingerprint() == ds.fingerprint()
    assert [r.segments for r in back.recordings] == [r.segments for r in ds.recordings]
    assert [r.name for r in back.recordings] == [r.name for r in ds.recordings]
    with np.load(p, allow_pickle=False) as z:  # pickle-free by construction
        assert z["frames"].shape == (ds.n_frames, 90) and int(z["observed_dims"]) == 45


def test_buetepage_round_trip_gives_back_the_frames(small, bp_root):
    files = sorted(p.name for p in (bp_root / "hh" / "p1").iterdir())
    assert "hand_wave_s1_1.csv" in files and (bp_root / "hh" / "segmentation" / "rocket_2.npy").is_file()
    header = (bp_root / "hh" / "p1" / "rocket_s1_1.csv").read_text().splitlines()[0].split(",")
    assert len(header) == 1 + 26 * 7 and sum(h[-3] == "Q" for h in header) == 26 * 4
    back = load_dataset("buetepage", root=str(bp_root), frame="recorded")
    assert back.fps == pytest.approx(40.0) and back.observed_dims == 45 and back.controlled_dims == 45
    orig = sorted(small.recordings, key=lambda r: r.label)  # the writer groups by action, in label order
    order = {"hand_wave": 0, "hand_shake": 1, "rocket": 2, "parachute": 3}
    got = sorted(back.recordings, key=lambda r: order[r.name.rsplit("_", 2)[0]])
    assert [r.label for r in got] == [r.label for r in orig]
    for a, b in zip(orig, got):
        np.testing.assert_allclose(b.observed, a.observed, atol=1e-6)
        np.testing.assert_allclose(b.controlled, a.controlled, atol=1e-6)


def _rewrite(path, fn):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")


def test_buetepage_bad_inputs(bp_root, tmp_path):
    import shutil
    with pytest.raises(DataError, match="not found"):
        load_buetepage(tmp_path / "missing")
    root = tmp_path / "bad"
    shutil.copytree(bp_root, root)
    f = root / "hh" / "p1" / "rocket_s1_1.csv"
    keep = f.read_text()
    _rewrite(f, lambda ls: [ls[0]] + [ls[1].replace(",", ",abc,", 1)] + ls[2:])
    with pytest.raises(DataError, match="rocket_s1_1.csv.*non-numeric"):
        load_buetepage(root)
    _rewrite(f, lambda ls: [ls[0].replace("Hips_P_x", "Hips_X_x")] + ls[1:])
    f.write_text(keep.replace("Hips_P_x", "Hips_X_x", 1))
    with pytest.raises(DataError, match="position columns"):
        load_buetepage(root)
    f.write_text(keep)
    _rewrite(f, lambda ls: ls[:-3])
    with pytest.raises(DataError, match="same length"):
        load_buetepage(root)
    f.write_text(keep)
    seg = root / "hh" / "segmentation" / "rocket_1.npy"
    s = np.load(seg)
    np.save(seg, s + 10_000)
    with pytest.raises(DataError, match="rocket_1.npy.*outside"):
        load_buetepage(root)
    seg.unlink()
    with pytest.raises(DataError, match="rocket_1.npy.*not found"):
        load_buetepage(root)
    np.save(seg, s)
    # a NaN frame: an error unless gaps may be filled
    lines = keep.splitlines()
    cells = lines[5].split(",")
    cells[8] = "nan"  # Hips_P_x
    f.write_text("\n".join(lines[:5] + [",".join(cells)] + lines[6:]) + "\n")
    with pytest.raises(DataError, match="NaN"):
        load_buetepage(root)
    assert len(load_buetepage(root, interpolate_gaps=2).recordings) == 8


def _archive_arrays(ds):
    return {
        "frames": np.concatenate([r.frames() for r in ds.recordings]),
        "lengths": np.array([r.n_steps for r in ds.recordings]),
        "observed_dims": np.array(45), "labels": np.array([r.label for r in ds.recordings]),
        "label_names": np.array(ds.label_names), "fps": np.array(40.0),
    }


@pytest.mark.parametrize("change, message", [
    (lambda a: a.pop("labels"), "missing key"),
    (lambda a: a.update(lengths=a["lengths"] + 1), "lengths sum"),
    (lambda a: a.update(labels=a["labels"] + 7), "unknown label"),
    (lambda a: a.update(frames=np.where(np.arange(len(a["frames"]))[:, None] == 3, np.inf, a["frames"])), "NaN/inf"),
    (lambda a: a.update(lengths=np.array([2] + [0] * 6 + [a["lengths"].sum() - 2])), "at least"),
    (lambda a: a.update(segments=np.array([[0, 0, 10 ** 6]]), segment_labels=np.array([0]),
                        segment_names=np.array(["x"])), "outside"),
    (lambda a: a.update(segments=np.array([[0, 0, 5]]), segment_labels=np.array([3]),
                        segment_names=np.array(["x"])), "unknown label"),
    (lambda a: a.update(observed_dims=np.array(0)), "observed_dims"),
    (lambda a: a.update(frames=a["frames"].astype(str)), "dtype"),
])
def test_archive_bad_inputs(small, tmp_path, change, message):
    arrays = _archive_arrays(small)
    change(arrays)
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    with pytest.raises(DataError, match=message) as info:
        load_archive(p)
    assert "bad.npz" in str(info.value)


def test_archive_missing_and_pickled(tmp_path):
    with pytest.raises(DataError, match="not found"):
        load_archive(tmp_path / "nope.npz")
    p = tmp_path / "obj.npz"
    np.savez(p, frames=np.array([np.zeros((3, 2))], dtype=object), lengths=np.array([3]),
             observed_dims=np.array(1), labels=np.array([0]), label_names=np.array(["a"]), fps=np.array(5.0))
    with pytest.raises(DataError, match="pickle"):
        load_archive(p)


def test_fill_gaps_interpolates_short_runs_only():
    x = np.arange(10.0)[:, None].repeat(2, axis=1)
    x[3:5, 1] = np.nan
    y = fill_gaps(x, 2, "here")
    np.testing.assert_allclose(y, np.arange(10.0)[:, None].repeat(2, axis=1))
    with pytest.raises(DataError, match="here.*DOF 1, frames 3..4"):
        fill_gaps(x, 1, "here")


def test_nuisi():
    path = shared_file("data", "nuisi", "traj_data.npz")
    with pytest.raises(DataError, match="allow_pickle=True"):
        load_dataset("nuisi", path=str(path))
    ds = load_dataset("nuisi", path=str(path), allow_pickle=True)
    assert len(ds.recordings) == 44 and ds.observed_dims == 9 and ds.controlled_dims == 9
    assert [r.split for r in ds.recordings].count("test") == 11
    assert not ds.has_segments and ds.fps == 30.0
    assert np.bincount([r.label for r in ds.recordings]).tolist() == [12, 11, 12, 9]


def test_buetepage_hr():
    path = shared_file("data", "buetepage_hr", "traj_data.npz")
    with pytest.raises(DataError, match="pickle"):
        load_dataset("buetepage_hr", path=str(path))
    ds = load_dataset("buetepage_hr", path=str(path), allow_pickle=True)
    assert len(ds.recordings) == 41 and ds.observed_dims == 9 and ds.controlled_dims == 7
    assert [r.split for r in ds.recordings].count("train") == 32
    assert sorted(set(r.label for r in ds.recordings)) == [0, 1, 2, 3]
    fc = ds.meta["frame_classes"]
    assert all(c.shape == (r.n_steps,) for c, r in zip(fc, ds.recordings))
    assert ds.meta["frame_class_names"][4] == "not active"


def test_legacy_missing_file(tmp_path):
    with pytest.raises(DataError, match="not found"):
        load_dataset("nuisi", path=str(tmp_path / "x.npz"), allow_pickle=True)
