import json

import pytest

from regen_bench.data import load_archive
from regen_bench.data.cli import main, parse_overrides

from _data_helpers import shared_file


def test_parse_overrides():
    loader, data, prep = parse_overrides(["data=nuisi", "data.allow_pickle=true", "data.path=x.npz",
                                          "prep.setting=noseg", "data.target_fps=10"])
    assert loader == "nuisi" and data == {"allow_pickle": True, "path": "x.npz"}
    assert prep == {"setting": "noseg", "target_fps": 10}
    with pytest.raises(ValueError, match="key=value"):
        parse_overrides(["oops"])


def test_describe_synthetic(capsys):
    assert main(["describe", "data=synthetic", "data.n_recordings=8", "--preprocessed"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["recordings"] == 8 and out["fps"] == 40.0 and out["observed_dims"] == 45
    assert out["label_counts"] == {"wave": 2, "handshake": 2, "rocket": 2, "parachute": 2}
    assert out["segment_counts"]["return"] == 8 and out["min_length"] <= out["max_length"]
    pre = out["preprocessed"]
    assert pre["fps"] == 5.0 and pre["recordings"] == 8 and pre["max_length"] < out["max_length"]


def test_synth_and_convert(tmp_path, capsys):
    assert main(["synth", "--out", str(tmp_path / "a"), "--recordings", "8", "--seed", "2"]) == 0
    arch = tmp_path / "a" / "synthetic.npz"
    assert load_archive(arch).observed_dims == 45
    assert main(["synth", "--out", str(tmp_path / "b"), "--recordings", "4", "--format", "buetepage"]) == 0
    assert main(["convert", "data=buetepage", f"data.root={tmp_path / 'b'}", "--out", str(tmp_path / "c.npz")]) == 0
    assert len(load_archive(tmp_path / "c.npz").recordings) == 4
    assert main(["convert", "data=archive", f"data.path={arch}", "--out", str(tmp_path / "d.npz")]) == 0
    assert load_archive(tmp_path / "d.npz").fingerprint() == load_archive(arch).fingerprint()


def test_errors_are_one_line_on_stderr(tmp_path, capsys):
    assert main(["describe", "data=archive", f"data.path={tmp_path / 'none.npz'}"]) != 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none.npz" in err and "not found" in err
    assert main(["describe", "data=synthetic", "data.colour=red"]) != 0
    assert "colour" in capsys.readouterr().err
    assert main(["describe", "data=unknown"]) != 0


def test_describe_nuisi_needs_pickle(capsys):
    path = shared_file("data", "nuisi", "traj_data.npz")
    assert main(["describe", "data=nuisi", f"data.path={path}"]) != 0
    assert "allow_pickle" in capsys.readouterr().err
    assert main(["describe", "data=nuisi", f"data.path={path}", "data.allow_pickle=true"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["recordings"] == 44 and out["segment_counts"] == {}
