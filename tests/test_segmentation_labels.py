import numpy as np
import pytest

from regen_bench.data import DataError, SEGMENT_CYCLIC, SEGMENT_NAMES, prepare_dataset
from regen_bench.data.types import Segment
from regen_bench.data.vocabulary import segment_vocabulary
from regen_bench.segmentation import (class_weights, frame_targets, label_by_structure, read_label_file,
                                      segment_phase, write_label_file)

from _data_helpers import synthetic


def test_structure_rule():
    segs = label_by_structure([(0, 5), (5, 9), (9, 14), (14, 16), (16, 22)], "wave")
    names = [SEGMENT_NAMES[s.label] for s in segs]
    assert names == ["raise", "wave", "wave", "wave", "return"]
    assert segs[3].missing == "last" and segs[1].complete
    rocket = label_by_structure([(0, 5), (5, 9), (9, 14), (14, 20)], "rocket")
    assert [SEGMENT_NAMES[s.label] for s in rocket] == ["reach", "rocket", "return"]
    assert (rocket[1].start, rocket[1].stop) == (5, 14)
    assert [SEGMENT_NAMES[s.label] for s in label_by_structure([(0, 4), (4, 9)], "handshake")] == ["reach", "return"]
    with pytest.raises(ValueError, match="structure rule for 'hug' needs segment 'hug'"):
        label_by_structure([(0, 3)], "hug")  # the canonical 7 classes lack the generic main class
    names, cyclic = segment_vocabulary(["hug"])
    hug = label_by_structure([(0, 3), (3, 6), (6, 9), (9, 12)], "hug", names, cyclic)
    assert [names[s.label] for s in hug] == ["reach", "hug", "return"]
    assert [names[s.label] for s in label_by_structure([(0, 3), (3, 8)], "Waving")] == ["raise", "return"]


def test_targets_weights_and_phase():
    t = frame_targets([Segment(0, 3, 2), Segment(3, 5, 0)], 5)
    assert t.tolist() == [2, 2, 2, 0, 0]
    w = class_weights([np.array([0, 0, 0, 1]), np.array([2, 2])], 4)
    assert w[3] == 0 and w[:3].mean() == pytest.approx(1.0)
    assert w[0] * 3 == pytest.approx(w[1] * 1) == pytest.approx(w[2] * 2)
    assert segment_phase(Segment(0, 5, 2, complete=False, missing="first"))[[0, -1]].tolist() == [0.5, 1.0]
    assert segment_phase(Segment(0, 5, 2, complete=False, missing="last"))[[0, -1]].tolist() == [0.0, 0.5]
    assert segment_phase(Segment(0, 3, 2)).tolist() == [0.0, 0.5, 1.0]


def test_label_file_round_trip_and_prepare(tmp_path):
    ds = synthetic(1, 8)
    path = write_label_file(tmp_path / "labels.csv", [r.name for r in ds.recordings],
                            [r.segments for r in ds.recordings], SEGMENT_NAMES, SEGMENT_CYCLIC)
    segs, names, cyclic = read_label_file(path, [r.name for r in ds.recordings], [r.n_steps for r in ds.recordings])
    assert names == SEGMENT_NAMES and cyclic == SEGMENT_CYCLIC
    assert list(segs) == [r.segments for r in ds.recordings]
    a = prepare_dataset(ds, setting="seg", n_folds=0, label_file=path)
    b = prepare_dataset(ds, setting="seg", n_folds=0)
    assert a.segment_source == "label_file"
    assert all((x == y).all() for x, y in zip(a.targets, b.targets))


@pytest.mark.parametrize("row, message", [
    ("nope,0,5,reach,false,true", "unknown recording"),
    ("0,0,x,reach,false,true", "integers"),
    ("0,0,100000,reach,false,true", "outside"),
    ("0,0,5,hug,false,true", "unknown label"),
    ("0,0,5,reach,maybe,true", "boolean"),
])
def test_label_file_bad_rows(tmp_path, row, message):
    ds = synthetic(1, 8)
    p = tmp_path / "bad.csv"
    p.write_text("recording,start,stop,label,cyclic,complete\n" + row + "\n")
    with pytest.raises(DataError, match=f"bad.csv:2.*{message}|{message}"):
        read_label_file(p, [r.name for r in ds.recordings], [r.n_steps for r in ds.recordings], SEGMENT_NAMES)


def test_label_file_missing_columns(tmp_path):
    p = tmp_path / "cols.csv"
    p.write_text("recording,start,stop\n0,0,5\n")
    with pytest.raises(DataError, match="missing column"):
        read_label_file(p, ["a"], [10])
