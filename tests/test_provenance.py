"""A record names the git revision of its code and whether that code had uncommitted changes."""

import subprocess
from pathlib import Path

import pandas as pd
import pytest

import regen_bench
from regen_bench.reporting.provenance import git_revisions, revision_statement
from regen_bench.tracking.cell_record import capture_environment, git_state


def _git(cwd, *args):
    subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@t", "HOME": str(cwd), "PATH": "/usr/bin:/bin"})


@pytest.fixture
def checkout(tmp_path):
    pkg = tmp_path / "regen_bench"
    pkg.mkdir()
    (pkg / "core.py").write_text("x = 1\n")
    (tmp_path / "README.md").write_text("readme\n")
    (tmp_path / ".gitignore").write_text("results/\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "commit", "-q", "-m", "one")
    return tmp_path


def test_a_clean_checkout_is_not_dirty_whatever_lies_beside_the_code(checkout):
    rev, dirty = git_state(checkout / "regen_bench")
    assert len(rev) == 40 and dirty is False
    (checkout / "README.md").write_text("edited docs\n")  # not code
    (checkout / "results").mkdir()
    (checkout / "results" / "r.csv").write_text("1\n")  # ignored output
    (checkout / "regen_bench" / "new_untracked.py").write_text("y = 2\n")  # not part of any revision
    assert git_state(checkout / "regen_bench") == (rev, False)


def test_an_edited_tracked_code_file_makes_the_checkout_dirty(checkout):
    rev, _ = git_state(checkout / "regen_bench")
    (checkout / "regen_bench" / "core.py").write_text("x = 2\n")
    assert git_state(checkout / "regen_bench") == (rev, True)


def test_outside_git_there_is_no_revision(tmp_path):
    assert git_state(tmp_path) == (None, None)


def _git_out(cwd, *args) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout


def test_this_process_records_its_state(checkout):
    env = capture_environment(checkout / "regen_bench")
    assert env["git_revision"] == _git_out(checkout, "rev-parse", "HEAD").strip()
    assert env["git_dirty"] is False
    (checkout / "regen_bench" / "core.py").write_text("x = 3\n")
    assert _git_out(checkout, "status", "--porcelain").strip() == "M regen_bench/core.py"
    env = capture_environment(checkout / "regen_bench")
    assert env["git_revision"] == _git_out(checkout, "rev-parse", "HEAD").strip() and env["git_dirty"] is True
    _git(checkout, "commit", "-q", "-am", "two")
    env = capture_environment(checkout / "regen_bench")
    assert env["git_revision"] == _git_out(checkout, "rev-parse", "HEAD").strip() and env["git_dirty"] is False
    # the default reads the checkout this package lies in, as git itself does
    pkg = Path(regen_bench.__file__).resolve().parent
    top = subprocess.run(["git", "rev-parse", "HEAD"], cwd=pkg, capture_output=True, text=True)
    assert capture_environment()["git_revision"] == (top.stdout.strip() or None)


def test_the_report_flags_records_of_uncommitted_code():
    rev = "a" * 40
    rows = [{"sweep": "s", "data": "d", "record": {"environment": {"git_revision": rev, "git_dirty": d}}}
            for d in (False, False)]
    assert revision_statement(pd.DataFrame(rows)) == f"All records of this report come from git revision {rev}."
    rows[1]["record"]["environment"]["git_dirty"] = True
    records = pd.DataFrame(rows)
    assert git_revisions(records) == {"s": [rev, rev + "+uncommitted"]}
    text = revision_statement(records)
    assert text.startswith("WARNING") and "s: aaaaaaaa, aaaaaaaa+uncommitted" in text
    assert "uncommitted changes against that revision" in text
    only_dirty = pd.DataFrame(rows[1:])
    assert revision_statement(only_dirty).startswith("WARNING")  # one revision, but not its code
