"""Motion statistics (``regen-data stats``) and the synthetic set's realism against NuiSI.

The bands below hold the default synthetic set (seed 0, 192 recordings) near
the real NuiSI recordings; the NuiSI value of each statistic is in the
comment beside it (``regen-data stats data=nuisi data.allow_pickle=true``),
and ``test_nuisi_values_behind_the_bands`` checks those comments against the
shared file where it is available.
"""

import json

import numpy as np
import pytest

from regen_bench.data import InteractionDataset, Recording, load_nuisi, write_archive
from regen_bench.data.cli import main
from regen_bench.data.stats import format_stats, motion_stats

from _data_helpers import shared_file, synthetic

# NuiSI (observed agent's right wrist, torso frame), per class: wave, handshake, rocket, parachute.
NUISI = {
    "cycles": (6.5, 6.3, 1.9, 3.6),
    "amplitude_cm": (7.3, 7.6, 4.2, 7.2),
    "still_share": (0.11, 0.10, 0.13, 0.05),
    "high_frequency_share": (0.25, 0.21, 0.26, 0.34),
    "duration_s": (13.9, 9.0, 5.8, 8.5),
}
CLASSES = ("wave", "handshake", "rocket", "parachute")

# The bands are derived from the NuiSI values above: a relative tolerance around each class's value,
# or, for the shares (which NuiSI spreads over its classes: still 0.05-0.13, > 3 Hz 0.21-0.34), one
# band around NuiSI's range for every class. Measured on the synthetic default (seed 0, 192):
# cycles 6.8 5.9 1.9 3.9, amplitude 6.8 6.4 5.9 7.1 cm, still 0.09 0.15 0.07 0.09,
# > 3 Hz 0.28 0.30 0.37 0.31, duration 13.3 9.9 6.1 10.1 s.
RELATIVE = {"cycles": 0.3, "amplitude_cm": 0.45, "duration_s": 0.25}
SHARE_MARGIN = {"still_share": (0.01, 0.03), "high_frequency_share": (0.05, 0.05)}


def nuisi_bands() -> dict:
    """``{statistic: ((low, high) per class)}`` from ``NUISI``."""
    bands = {k: tuple((v * (1 - r), v * (1 + r)) for v in NUISI[k]) for k, r in RELATIVE.items()}
    for k, (below, above) in SHARE_MARGIN.items():
        bands[k] = ((min(NUISI[k]) - below, max(NUISI[k]) + above),) * len(CLASSES)
    return bands


BANDS = nuisi_bands()


def test_synthetic_statistics_lie_in_bands_around_nuisi():
    stats = motion_stats(synthetic())
    assert stats["frame"] == "torso, first frame"
    for key, bands in BANDS.items():
        for name, (lo, hi) in zip(CLASSES, bands):
            value = stats["classes"][name][key]
            assert lo <= value <= hi, (key, name, value, (lo, hi))
    for name in CLASSES:
        c = stats["classes"][name]
        # NuiSI has no subject ids (a second real two-person set: 0.51 per issue #12). The generator
        # before this revision drew the style per recording: 0.23-0.30 here, chance level 0.15.
        assert c["subject_share_chance"] == pytest.approx(7 / 47)
        assert 0.25 <= c["subject_share"] <= 0.8, (name, c["subject_share"])
        assert set(c["segment_s"]) >= {"return"}


def test_nuisi_values_behind_the_bands():
    ds = load_nuisi(shared_file("data", "nuisi", "traj_data.npz"), allow_pickle=True)
    stats = motion_stats(ds)
    assert stats["frame"] == "as recorded"
    for key, values in NUISI.items():
        decimals = 2 if key.endswith("share") else 1
        for name, expected in zip(CLASSES, values):
            got = stats["classes"][name][key]
            assert round(got, decimals) == pytest.approx(expected), (key, name, got)
    assert all(c["subject_share"] is None and c["segment_s"] == {} for c in stats["classes"].values())


def _sine_dataset(cycles: int, amplitude: float, fps: float = 40.0) -> InteractionDataset:
    """One recording: rest 1 s, ``cycles`` lateral sine cycles of 1 s around a raised pose, rest 1 s."""
    t = np.arange(int((cycles + 2) * fps)) / fps
    active = (t >= 1.0) & (t < 1.0 + cycles)
    wrist = np.zeros((t.size, 3))
    wrist[:, 2] = np.where(active, 0.4, 0.0)
    wrist[:, 1] = np.where(active, amplitude * np.sin(2 * np.pi * (t - 1.0)), 0.0)
    names = ("RightWrist_x", "RightWrist_y", "RightWrist_z")
    rec = Recording(observed=wrist, controlled=wrist.copy(), label=0, name="sine")
    return InteractionDataset(recordings=(rec,), label_names=("wave",), fps=fps, dof_names=names + names, source="sine")


def test_statistics_of_a_known_oscillation():
    c = motion_stats(_sine_dataset(6, 0.1))["classes"]["wave"]
    assert c["cycles"] == 6
    assert c["amplitude_cm"] == pytest.approx(100 * 0.1 / np.sqrt(2), rel=0.1)
    assert c["active_duration_s"] == pytest.approx(6.0, abs=0.1)
    assert c["high_frequency_share"] < 0.02  # a 1 Hz sine has no power above 3 Hz
    assert c["still_share"] < 0.1 and c["subject_share"] is None and c["segment_s"] == {}


def test_stats_need_a_right_wrist():
    ds = _sine_dataset(2, 0.1)
    bad = InteractionDataset(recordings=ds.recordings, label_names=ds.label_names, fps=ds.fps,
                             dof_names=("a_x", "a_y", "a_z") * 2, source="bad")
    with pytest.raises(ValueError, match="RightHand_x"):
        motion_stats(bad)


def test_stats_cli_table_json_and_archive(tmp_path, capsys):
    assert main(["stats", "data=synthetic", "data.n_recordings=8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["recordings"] == 8 and list(out["classes"]) == list(CLASSES)
    path = write_archive(synthetic(0, 8), tmp_path / "s.npz")
    # the archive loader's default frame is the robot's; the synthetic set's is as recorded
    assert main(["stats", "data=archive", f"data.path={path}", "data.frame=recorded", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["classes"] == out["classes"]
    assert main(["stats", "data=synthetic", "data.n_recordings=8"]) == 0
    table = capsys.readouterr().out
    assert "main-axis cycles" in table and table.strip() == format_stats(out).strip()
    assert main(["stats", "data=synthetic", "data.bogus=1"]) == 2
    assert "bogus" in capsys.readouterr().err
