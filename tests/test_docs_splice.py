"""The generated blocks of the README and the docs pages: filled from report/tables by the splice."""

import logging
import re
import shutil
from pathlib import Path

import pytest

from regen_bench.reporting.splice import BLOCK_RE, default_pages, main, render_block, splice_text

ROOT = Path(__file__).resolve().parents[1]
TABLES = ROOT / "report" / "tables"


def _emptied(text: str) -> str:
    return BLOCK_RE.sub(lambda m: f"<!-- generated:{m['name']} -->\n<!-- /generated:{m['name']} -->", text)


def _outside_blocks(text: str) -> str:
    return BLOCK_RE.sub(lambda m: f"[{m['name']}]", text)


def _blocks(text: str) -> dict[str, str]:
    return {m["name"]: m["body"] for m in BLOCK_RE.finditer(text)}


def test_committed_pages_are_spliced_from_the_committed_tables():
    pages = default_pages(ROOT)
    names = set()
    for page in pages:
        text = page.read_text(encoding="utf-8")
        names |= set(_blocks(text))
        assert splice_text(text, TABLES, where=str(page)) == text, \
            f"{page.relative_to(ROOT)} is stale: run python -m regen_bench.reporting.splice"
    # the README's headline and the reference pages' tables are all generated
    assert {"headline", "findings_summary", "nuisi_4_4", "buetepage_hr_findings"} <= names


def test_splice_fills_emptied_blocks_and_twice_gives_the_same_bytes():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    empty = _emptied(text)
    once = splice_text(empty, TABLES)
    assert once == splice_text(text, TABLES)
    assert splice_text(once, TABLES) == once
    assert "| 1. Segmenting improves BIP inference" in _blocks(once)["headline"]


def test_a_changed_table_changes_its_blocks_only(tmp_path):
    tables = tmp_path / "tables"
    shutil.copytree(TABLES, tables)
    path = tables / "table_4_4_nuisi.md"
    old_table = path.read_text(encoding="utf-8")
    first_row = next(line for line in old_table.splitlines() if line.startswith("| MTL RWAE"))
    path.write_text(old_table.replace(first_row, first_row.replace("MTL RWAE", "MTL RWAX", 1), 1),
                    encoding="utf-8")
    page = next(p for p in default_pages(ROOT) if "generated:nuisi_4_4" in p.read_text(encoding="utf-8"))
    before = page.read_text(encoding="utf-8")
    after = splice_text(before, tables)
    assert after != before
    assert _outside_blocks(after) == _outside_blocks(before)
    old, new = _blocks(before), _blocks(after)
    assert [name for name in old if old[name] != new[name]] == ["nuisi_4_4"]
    assert "| MTL RWAX" in new["nuisi_4_4"] and "| MTL RWAX" not in old["nuisi_4_4"]


def test_a_table_stem_is_a_block_of_the_whole_table():
    text = "intro\n<!-- generated:table_A_1_nuisi -->\nold\n<!-- /generated:table_A_1_nuisi -->\nend\n"
    out = splice_text(text, TABLES)
    table = (TABLES / "table_A_1_nuisi.md").read_text(encoding="utf-8")
    assert out == f"intro\n<!-- generated:table_A_1_nuisi -->\n{table}<!-- /generated:table_A_1_nuisi -->\nend\n"


def test_a_thesis_setting_block_keeps_only_the_thesis_rows():
    body = render_block("synthetic_4_3", TABLES)
    variants = {re.split(r"\s*\|\s*", line)[3] for line in body.splitlines()[4:]}
    assert variants == {"synthetic-thesis"}


@pytest.mark.parametrize("text, message", [
    ("<!-- generated:no_such_table -->\n<!-- /generated:no_such_table -->\n", "no table"),
    ("<!-- generated:headline -->\nnever closed\n", "never closed"),
    ("<!-- generated:headline -->\n<!-- generated:nuisi_4_3 -->\n", "opens inside"),
    ("<!-- /generated:headline -->\n", "not open"),
])
def test_bad_blocks_fail_naming_the_block(text, message):
    with pytest.raises((ValueError, FileNotFoundError), match=message):
        splice_text(text, TABLES, where="page.md")


def test_check_reports_a_stale_page_and_splice_fixes_it(tmp_path, caplog):
    caplog.set_level(logging.INFO)
    page = tmp_path / "page.md"
    page.write_text("# t\n\n<!-- generated:headline -->\n<!-- /generated:headline -->\n", encoding="utf-8")
    assert main([str(page), "--tables", str(TABLES), "--check"]) == 1
    assert "stale:" in caplog.text
    assert main([str(page), "--tables", str(TABLES)]) == 0
    assert main([str(page), "--tables", str(TABLES), "--check"]) == 0
    assert "| B2. Classifier beats linear baseline" in page.read_text(encoding="utf-8")
    assert main([str(page), "--tables", str(tmp_path / "none")]) == 2
