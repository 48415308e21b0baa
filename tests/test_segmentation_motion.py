"""ZCV on what moves, structure repair, quality, interaction names, the review loop, NuiSI."""

import csv
from dataclasses import replace

import numpy as np
import pytest

from regen_bench.data import DataError, load_dataset, prepare_dataset, write_archive
from regen_bench.data.cli import main
from regen_bench.data.frames import apply_frame
from regen_bench.data.loaders import rename_interactions
from regen_bench.data.vocabulary import canonical_interaction, interaction_structure, segment_vocabulary
from regen_bench.segmentation import is_valid_structure, segment_by_motion
from regen_bench.segmentation.motion import hysteresis_boundaries, merge_close, repair_structure

from _data_helpers import shared_file, synthetic
from test_data_frames import repose


def test_hysteresis_cuts_where_the_speed_leaves_the_band():
    s = np.array([0.0, 0.0, 1, 1, 0.05, 0.05, 0.05, 0.15, 1, 1, 0.15, 0.3, 0.05, 1])
    # one boundary per pause, at the first step out of the band (0.15 >= low) before the rise past high;
    # the dip to 0.15 at step 10 is never inside the band; stillness at the start gives none
    assert hysteresis_boundaries(s, 0.1, 0.2).tolist() == [7, 13]
    assert hysteresis_boundaries(s, 0.1, 0.2, min_still=2).tolist() == [7]
    assert merge_close([3, 4, 9, 11], 14, 2).tolist() == [3, 9, 11]
    assert merge_close([1, 5, 13], 14, 2).tolist() == [5]  # too close to the ends


def test_repair_gives_initiation_main_return():
    speed = np.concatenate([np.linspace(1, 0.05, 6), np.linspace(0.05, 1, 6), np.linspace(1, 0.02, 6),
                            np.linspace(0.02, 1, 6)])
    b = repair_structure([], speed, speed.size + 1, 2)
    assert b.size == 2 and 2 <= b[0] <= 12 < b[1] <= 23


def test_names_aliases_label_map_and_generic_structure():
    assert [canonical_interaction(n) for n in ("Waving", "hand-shake", "rocket_fistbump", "hug")] == \
        ["wave", "handshake", "rocket", "hug"]
    assert interaction_structure("hug") == ("reach", "hug", "return")
    names, cyclic = segment_vocabulary(("wave", "hug"))
    assert names[-1] == "hug" and cyclic[-1] is False and len(names) == 8
    ds = synthetic(0, 8)
    ds = replace(ds, label_names=("parachute_fistbump", "shaking", "hug", "waving"))
    out = rename_interactions(ds, {"hug": "embrace"})
    assert out.label_names == ("wave", "handshake", "parachute", "embrace")
    assert [out.label_names[r.label] for r in out.recordings[:4]] == ["parachute", "handshake", "embrace", "wave"]
    with pytest.raises(DataError, match=r"data\.label_map: unknown label\(s\) \['cuddle'\]"):
        rename_interactions(ds, {"cuddle": "hug"})
    with pytest.raises(DataError, match=r"data\.label_map: interaction name\(s\) \['return'\]"):
        rename_interactions(ds, {"hug": "return"})
    prep = prepare_dataset(out, setting="seg", n_folds=0, test_fraction=0.25, segment_source="zcv")
    assert "embrace" in prep.class_names and prep.segmentation["valid_share"] == 1.0
    assert is_valid_structure(["reach", "embrace", "return"], "embrace")
    assert not is_valid_structure(["reach", "rocket", "return"], "embrace")


def test_review_loop_round_trip(tmp_path, capsys):
    ds = replace(synthetic(0, 12), label_names=("waving", "hand_shake", "rocket", "parachute"))
    arch = write_archive(ds.with_recordings(replace(r, segments=()) for r in ds.recordings), tmp_path / "a.npz")
    labels, figs = tmp_path / "labels.csv", tmp_path / "figs"
    assert main(["segment", "data=archive", f"data.path={arch}", "--out", str(labels), "--figures", str(figs)]) == 0
    assert len(list(figs.glob("*.png"))) == 12
    loaded = load_dataset("archive", path=str(arch))
    zcv = prepare_dataset(loaded, setting="seg", n_folds=0, segment_source="zcv")
    back = prepare_dataset(loaded, setting="seg", n_folds=0, label_file=labels)
    assert back.segment_source == "label_file"
    assert [[(s.start, s.stop, back.class_names[s.label], s.missing) for s in segs] for segs in back.segments] == \
        [[(s.start, s.stop, zcv.class_names[s.label], s.missing) for s in segs] for segs in zcv.segments]
    # a person's correction: relabel one segment, shorten a recording's rows -> errors name file and recording
    rows = list(csv.DictReader(open(labels)))
    rows[0]["label"] = "reach"
    rows[-1]["stop"] = str(int(rows[-1]["stop"]) + 5)  # longer than the recording
    with open(labels, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with pytest.raises(DataError, match=r"segmentation\.label_file: .*labels\.csv:\d+: segment .* outside recording"):
        prepare_dataset(loaded, setting="seg", n_folds=0, label_file=labels)


def test_describe_reports_segmentation_quality(capsys):
    assert main(["describe", "data.n_recordings=8", "prep.segment_source=zcv", "--preprocessed"]) == 0
    out = capsys.readouterr().out
    import json

    d = json.loads(out)
    seg = d["preprocessed"]["segmentation"]
    assert set(seg) == {"source", "method", "recordings", "valid", "valid_share", "missing_main",
                        "segments_per_recording"} and seg["method"] == "motion" and seg["recordings"] == 8
    assert d["frame"]["frame"] == "recorded"  # the synthetic set's default (lab-frame motion capture)


def _nuisi(**opts):
    return load_dataset("nuisi", path=str(shared_file("data", "nuisi", "traj_data.npz")), allow_pickle=True, **opts)


def test_nuisi_segmentation_quality():
    """44 recordings; the thesis's all-DOF rule left 12 without a main segment (valid share <= 0.73)."""
    prep = prepare_dataset(_nuisi(), setting="seg", n_folds=0)
    q = prep.segmentation
    assert q["source"] == "zcv" and q["recordings"] == 44
    assert q["valid_share"] >= 0.95 and not q["missing_main"], q
    counts = np.bincount(np.concatenate([prep.targets[i] for i in prep.test_idx]), minlength=len(prep.class_names))
    assert counts[list(prep.class_names).index("raise")] > 0  # the test split has every class of its waves


def test_nuisi_reposed_robot_frame_recovers_the_geometry():
    base = _nuisi()
    moved = repose(base, seed=11)
    a, b = _nuisi(frame="robot"), apply_frame(moved, "robot", "z")
    for ra, rb in zip(a.recordings, b.recordings):
        np.testing.assert_allclose(rb.observed, ra.observed, atol=1e-6)
        np.testing.assert_allclose(rb.controlled, ra.controlled, atol=1e-6)
    default = prepare_dataset(base, setting="seg", n_folds=0).segmentation["valid_share"]
    assert prepare_dataset(b, setting="seg", n_folds=0).segmentation["valid_share"] >= default
