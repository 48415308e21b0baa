"""The code blocks of "Getting started" and "Adding a method" run, so documented commands cannot rot.

A block is marked by an HTML comment right above its fence (invisible on the page):

- ``<!-- docs-test: in-ci -->``: every command line must appear verbatim in ``.ci/run`` (install and
  tests: CI runs them itself; running them here would reinstall or recurse);
- ``<!-- docs-test: file PATH -->``: the block, which names ``PATH`` in a comment on one of its
  first two lines, is written to ``PATH`` in the scratch folder;
- ``<!-- docs-test: run; sub "A" "B" ... -->``: the block runs in bash in the scratch folder, with
  each ``A`` replaced by ``B`` first (the pages say which overrides the test adds, and why).

The scratch folder is empty but for ``.venv``, a link to the running interpreter's environment.
"""

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
BLOCK = re.compile(r"^<!-- docs-test: (?P<spec>.*?) -->\n```(?P<lang>[\w-]*)\n(?P<code>.*?)^```$",
                   re.MULTILINE | re.DOTALL)


def _blocks(page: Path) -> list[tuple[str, list[str], str]]:
    """``(kind, arguments, code)`` of every marked block of ``page``, in page order."""
    out = []
    for match in BLOCK.finditer(page.read_text(encoding="utf-8")):
        kind, *rest = [part.strip() for part in match["spec"].split(";")]
        if kind.startswith("file "):
            out.append(("file", [kind[5:].strip()], match["code"]))
        elif kind == "in-ci" and not rest:
            out.append(("in-ci", [], match["code"]))
        elif kind == "run":
            subs = [shlex.split(part) for part in rest]
            if any(len(s) != 3 or s[0] != "sub" for s in subs):
                raise ValueError(f"{page}: bad docs-test spec {match['spec']!r}")
            out.append(("run", [(s[1], s[2]) for s in subs], match["code"]))
        else:
            raise ValueError(f"{page}: unknown docs-test spec {match['spec']!r}")
    return out


def _commands(code: str) -> list[str]:
    return [re.sub(r"\s+#.*$", "", line).strip() for line in code.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def _run_page(page: Path, scratch: Path) -> None:
    (scratch / ".venv").symlink_to(Path(sys.prefix), target_is_directory=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    for kind, args, code in _blocks(page):
        if kind == "file":
            path = scratch / args[0]
            assert f"# {args[0]}" in code.splitlines()[:2], f"{page.name}: the block does not name {args[0]}"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(code, encoding="utf-8")
        elif kind == "run":
            for old, new in args:
                assert old in code, f"{page.name}: {old!r} is not in the block it should change"
                code = code.replace(old, new)
            proc = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=scratch, env=env,
                                  capture_output=True, text=True, timeout=900)
            assert proc.returncode == 0, f"{page.name} block failed:\n{code}\n{proc.stderr[-4000:]}"


def _done(results: Path) -> set[str]:
    return {p.parent.name for p in results.glob("*/status.json")
            if json.loads(p.read_text())["status"] == "done"}


def test_the_marked_blocks_parse_and_unknown_specs_fail(tmp_path):
    kinds = {page: [k for k, _, _ in _blocks(DOCS / page)]
             for page in ("getting-started.md", "methods/adding.md")}
    assert kinds["getting-started.md"] == ["in-ci", "run"]
    assert kinds["methods/adding.md"] == ["file", "file", "run"]
    bad = tmp_path / "bad.md"
    bad.write_text("<!-- docs-test: runn -->\n```bash\ntrue\n```\n", encoding="utf-8")
    with pytest.raises(ValueError, match="unknown docs-test spec"):
        _blocks(bad)


def test_the_install_and_test_commands_are_run_verbatim_by_ci_and_the_readme_shows_them():
    ci = {line.strip() for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()}
    readme = _commands((ROOT / "README.md").read_text(encoding="utf-8").split("```bash\n", 1)[1].split("```")[0])
    (_, _, code), = [b for b in _blocks(DOCS / "getting-started.md") if b[0] == "in-ci"]
    for command in _commands(code):
        assert command in ci, f".ci/run does not run {command!r}"
        assert command in readme, f"the README's three commands lack {command!r}"
    assert len(_commands(code)) == 2


@pytest.mark.slow
def test_getting_started_runs(tmp_path):
    _run_page(DOCS / "getting-started.md", tmp_path)
    cells = {f"{m}-{s}" for m in ("mtl_rwae", "rwae_cl", "cl") for s in ("seg", "segw", "noseg")}
    assert _done(tmp_path / "results" / "synthetic-smoke") == cells
    report = tmp_path / "sweeps" / "report" / "synthetic-smoke"
    assert (report / "index.html").is_file() and (report / "tables" / "table_4_3.md").is_file()


@pytest.mark.slow
def test_adding_a_method_runs(tmp_path):
    _run_page(DOCS / "methods" / "adding.md", tmp_path)
    cells = {f"{m}-{s}" for m in ("mtl_rwae", "mtl_rwae_wide") for s in ("seg", "segw", "noseg")}
    assert _done(tmp_path / "results" / "synthetic-smoke") == cells
    record = json.loads((tmp_path / "results" / "synthetic-smoke" / "mtl_rwae_wide-seg" / "record.json").read_text())
    assert record["config"]["model"]["hidden"] == 128
    table = (tmp_path / "sweeps" / "report" / "synthetic-smoke" / "tables" / "table_4_3.md").read_text()
    assert sum(line.startswith("| mtl_rwae_wide ") for line in table.splitlines()) == 3  # Seg, SegW, No Seg
