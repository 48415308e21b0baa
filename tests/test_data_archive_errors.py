"""A damaged or foreign .npz is one line naming the file and the actual problem; archives are written atomically."""

from __future__ import annotations

import numpy as np
import pytest

from regen_bench.data import DataError, generate_synthetic, load_archive, write_archive
from regen_bench.data.cli import main


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    path = tmp_path_factory.mktemp("arch") / "small.npz"
    write_archive(generate_synthetic(seed=0, n_recordings=4), path)
    return path


def _cli_error(capsys, path) -> str:
    assert main(["describe", "data=archive", f"data.path={path}"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.startswith("regen-data: error: "), captured.err
    assert str(path) in captured.err
    return captured.err


@pytest.mark.parametrize("keep", [10, 0.5, -40])
def test_a_truncated_archive_is_one_line_naming_the_file(archive, tmp_path, capsys, keep):
    data = archive.read_bytes()
    n = keep if isinstance(keep, int) and keep >= 0 else (int(len(data) * keep) if isinstance(keep, float)
                                                          else len(data) + keep)
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(data[:n])
    err = _cli_error(capsys, bad)
    assert "truncated or corrupt" in err and "pickle" not in err


def test_a_corrupt_member_is_one_line_naming_the_file(archive, tmp_path, capsys):
    data = bytearray(archive.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = bytes(64)  # zero a run inside the compressed frames
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    err = _cli_error(capsys, bad)
    assert "truncated or corrupt" in err


def test_a_text_file_named_npz_is_not_an_npz_archive(tmp_path, capsys):
    bad = tmp_path / "notes.npz"
    bad.write_text("frames,lengths\n1,2\n")
    err = _cli_error(capsys, bad)
    assert "not an npz archive" in err and "pickle" not in err


def _arrays(path) -> dict:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("key,value", [
    ("labels", lambda a: a.astype(np.float64)),
    ("frames", lambda a: a.astype(str)),
    ("fps", lambda a: np.array("forty")),
    ("lengths", lambda a: a.astype(np.float64)),
    ("observed_dims", lambda a: np.array(45.0)),
])
def test_a_wrong_dtype_is_reported_as_a_wrong_dtype(archive, tmp_path, key, value):
    arrays = _arrays(archive)
    arrays[key] = value(arrays[key])
    bad = tmp_path / f"bad_{key}.npz"
    np.savez(bad, **arrays)
    with pytest.raises(DataError) as info:
        load_archive(bad)
    message = str(info.value)
    assert f"key {key!r} has dtype" in message and "pickle" not in message, message


def test_an_object_array_is_reported_as_needing_pickle(archive, tmp_path):
    arrays = _arrays(archive)
    arrays["labels"] = np.array([1, "x", None, 2.0], dtype=object)
    bad = tmp_path / "object.npz"
    np.savez(bad, **arrays)
    with pytest.raises(DataError, match="key 'labels' is an object array, which needs pickle"):
        load_archive(bad)


def test_write_archive_is_atomic(archive, tmp_path, monkeypatch):
    target = tmp_path / "out.npz"
    target.write_bytes(archive.read_bytes())
    before = target.read_bytes()

    def broken(fh, **arrays):
        fh.write(b"PK partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(OSError, match="disk full"):
        write_archive(generate_synthetic(seed=1, n_recordings=4), target)
    assert target.read_bytes() == before, "a failed write touched the existing archive"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz"], "a temporary file was left behind"
