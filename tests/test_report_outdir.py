"""regen-report's output folder: a git-ignored default, ownership marker, no stale files, never foreign files."""

from __future__ import annotations

from pathlib import Path

from regen_bench.reporting.cli import main
from regen_bench.reporting.outdir import MARKER, default_out_dir

from _report_fixtures import write_fake_sweep


def _files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def test_default_out_is_under_sweeps_named_after_the_results(tmp_path, monkeypatch, capsys):
    sweep = write_fake_sweep(tmp_path / "results", sweep="synthetic-quick", models=("cl",),
                             segmentations=("seg",), failed=False, bench=False)
    monkeypatch.chdir(tmp_path)
    assert main([str(sweep), "--tables-only"]) == 0
    out = Path("sweeps") / "report" / "synthetic-quick"
    assert capsys.readouterr().out.strip() == str(out / "index.html")
    assert (tmp_path / out / "index.md").is_file() and (tmp_path / out / MARKER).is_file()
    assert not (tmp_path / "report").exists(), "the committed report folder must not be touched by default"
    assert default_out_dir(["results/reference", "results/x"]) == Path("sweeps/report/reference+x")


def test_rebuild_removes_the_files_of_the_previous_run(tmp_path):
    results = tmp_path / "results"
    write_fake_sweep(results, sweep="a", data="buetepage", models=("cl",), segmentations=("seg",),
                     failed=False, bench=False)
    write_fake_sweep(results, sweep="b", data="nuisi", models=("cl",), segmentations=("seg",),
                     failed=False, bench=False)
    out = tmp_path / "out"
    assert main([str(results), "--out", str(out), "--tables-only"]) == 0
    both = _files(out)
    assert any("nuisi" in f for f in both) and any("buetepage" in f for f in both)
    assert main([str(results / "a"), "--out", str(out), "--tables-only"]) == 0
    only_a = _files(out)
    assert not any("nuisi" in f for f in only_a), sorted(only_a)
    assert MARKER in only_a and "index.md" in only_a and "tables/table_4_3.csv" in only_a
    assert not [p for p in out.rglob("*") if p.is_dir() and not any(p.iterdir())], "emptied folders stay"


def test_a_nested_report_is_left_alone_by_the_outer_rebuild(tmp_path):
    """report/methods (the methods grid's own report) survives a rebuild of report/, and the
    outer report's stale files still go."""
    results = tmp_path / "results"
    write_fake_sweep(results, sweep="a", data="nuisi", models=("cl",), segmentations=("seg",),
                     failed=False, bench=False)
    out, inner = tmp_path / "out", tmp_path / "out" / "methods"
    assert main([str(results), "--out", str(out), "--tables-only"]) == 0
    assert main([str(results), "--out", str(inner), "--tables-only"]) == 0
    inner_files = _files(inner)
    (out / "stale.md").write_text("old\n")
    assert main([str(results), "--out", str(out), "--tables-only"]) == 0
    assert _files(inner) == inner_files and (inner / MARKER).is_file()
    assert not (out / "stale.md").exists()


def test_a_foreign_non_empty_folder_is_refused_and_left_alone(tmp_path, capsys):
    results = tmp_path / "results"
    write_fake_sweep(results, models=("cl",), segmentations=("seg",), failed=False, bench=False)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main([str(results), "--out", str(out), "--tables-only"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err and MARKER in err
    assert _files(out) == {"notes.txt"}


def test_the_committed_report_folder_is_marked_as_owned():
    root = Path(__file__).resolve().parents[1]
    assert (root / "report" / MARKER).is_file(), "regen-report results/reference --out report would be refused"


def test_one_results_folder_holds_both_the_reference_and_the_users_runs(tmp_path):
    from regen_bench.reporting.collect import load_results

    results = tmp_path / "results"
    write_fake_sweep(results / "reference", sweep="synthetic-quick", data="synthetic", models=("cl",),
                     segmentations=("seg",), failed=False, bench=False)
    write_fake_sweep(results, sweep="synthetic-quick", data="synthetic", models=("cl",), segmentations=("seg",),
                     failed=False, bench=False, seed=1)
    records = load_results(results).records
    assert sorted(records["cell_id"]) == ["reference/synthetic-quick/model=cl,segmentation=seg",
                                          "synthetic-quick/model=cl,segmentation=seg"]
    assert records["variant"].nunique() == 2, "the two runs of one configuration stay apart"
