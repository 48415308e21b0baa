"""Fill the generated blocks of the README and the documentation pages from the report's tables.

A page marks a block with two HTML comments, invisible on the repository host and in the site::

    <!-- generated:NAME -->
    ... (replaced on every splice)
    <!-- /generated:NAME -->

``NAME`` is a key of :data:`BLOCKS` (a view of one table: some rows, with or without its
caption, optionally transposed) or the file stem of any Markdown table under ``report/tables``
(the whole table). The splice is a pure function of the page and the tables: splicing twice
gives the same bytes, and a changed table changes only the blocks that show it. Run it after
regenerating the report::

    python -m regen_bench.reporting.splice            # README.md and docs/**/*.md
    python -m regen_bench.reporting.splice --check    # exit 1 naming the stale pages
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tabulate import tabulate

__all__ = ["Block", "BLOCKS", "MarkdownTable", "read_table", "render_block", "splice_text",
           "splice_files", "default_pages", "main"]

logger = logging.getLogger(__name__)

BLOCK_RE = re.compile(r"^<!-- generated:(?P<name>[\w.-]+) -->\n(?P<body>.*?)^<!-- /generated:(?P=name) -->$",
                      re.MULTILINE | re.DOTALL)
OPEN_RE = re.compile(r"^<!-- (/?)generated:([\w.-]+) -->$", re.MULTILINE)
DATASETS = ("synthetic", "nuisi", "buetepage_hr")


@dataclass(frozen=True)
class MarkdownTable:
    """One table file of ``regen-report``: caption paragraph, header, alignment row, body rows.

    ``rows`` holds the body lines verbatim, ``cells`` the same rows as ``{column: text}``.
    """

    caption: str
    header: str
    align: str
    rows: tuple[str, ...]
    cells: tuple[dict[str, str], ...]

    @property
    def columns(self) -> list[str]:
        return _split_row(self.header)


@dataclass(frozen=True)
class Block:
    """A view of one table: ``table`` (file stem), a row filter, the caption or not, a transpose.

    ``transpose`` names the column whose values become the columns of the rendered table; the
    other columns (except ``drop`` and those that are "-" in every kept row) become its rows,
    under the heading ``first``.
    """

    table: str
    rows: Callable[[dict[str, str]], bool] | None = None
    caption: bool = True
    transpose: str | None = None
    drop: tuple[str, ...] = ()
    first: str = ""


def _split_row(line: str) -> list[str]:
    return [cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def _thesis_setting(data: str) -> Callable[[dict[str, str]], bool]:
    return lambda row: row.get("Variant", "") in ("", f"{data}-thesis")


def _thesis_findings(data: str) -> Callable[[dict[str, str]], bool]:
    return lambda row: row["Data"] == data and (row["Run"] == f"{data}-thesis"
                                                or row["Finding"].startswith("6"))


def _registry() -> dict[str, Block]:
    blocks = {
        "findings_summary": Block("findings_summary"),
        # the README's headline: the thesis-setting run of each data set, findings as rows
        "headline": Block("findings_summary", rows=lambda row: row["Run"] == f"{row['Data']}-thesis",
                          caption=False, transpose="Data", drop=("Run", "BIP"), first="Finding"),
    }
    for data in DATASETS:
        blocks[f"{data}_4_3"] = Block(f"table_4_3_{data}", rows=_thesis_setting(data))
        blocks[f"{data}_4_4"] = Block(f"table_4_4_{data}", rows=_thesis_setting(data))
        blocks[f"{data}_findings"] = Block("findings", rows=_thesis_findings(data), caption=False)
        # the methods grid's leaderboard: report/methods, rendered from results/methods (its own report)
        blocks[f"methods_{data}_leaderboard"] = Block(f"../methods/tables/leaderboard_{data}")
    return blocks


BLOCKS: dict[str, Block] = _registry()


def read_table(path: Path) -> MarkdownTable:
    """Parse a ``regen-report`` Markdown table file (caption, blank line, pipe table)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("|")), None)
    if start is None or start + 1 >= len(lines) or not lines[start + 1].startswith("|:"):
        raise ValueError(f"{path}: no Markdown pipe table (header and alignment row) found")
    caption = "\n".join(lines[:start]).strip()
    header, align = lines[start], lines[start + 1]
    body = tuple(line for line in lines[start + 2:] if line.startswith("|"))
    columns = _split_row(header)
    cells = tuple(dict(zip(columns, _split_row(line), strict=True)) for line in body)
    return MarkdownTable(caption, header, align, body, cells)


def _render_transposed(table: MarkdownTable, rows: list[dict[str, str]], block: Block) -> str:
    keys = [row[block.transpose] for row in rows]
    measures = [c for c in table.columns if c != block.transpose and c not in block.drop
                and any(row[c] != "-" for row in rows)]  # findings none of the rows has
    body = [[measure] + [row[measure] for row in rows] for measure in measures]
    return tabulate(body, headers=[block.first] + keys, tablefmt="pipe", disable_numparse=True)


def render_block(name: str, tables_dir: Path) -> str:
    """The text between a block's two markers (``name`` from :data:`BLOCKS` or a table stem)."""
    block = BLOCKS.get(name, Block(name))
    path = Path(tables_dir) / f"{block.table}.md"
    if not path.is_file():
        raise FileNotFoundError(f"generated:{name}: no table {path} (known blocks: {', '.join(BLOCKS)}, "
                                "or the stem of a Markdown table there)")
    table = read_table(path)
    keep = [i for i, row in enumerate(table.cells) if block.rows is None or block.rows(row)]
    if not keep:
        raise ValueError(f"generated:{name}: no row of {path} matches the block's filter")
    if block.transpose:
        text = _render_transposed(table, [table.cells[i] for i in keep], block)
    else:
        text = "\n".join([table.header, table.align] + [table.rows[i] for i in keep])
    head = f"{table.caption}\n\n" if block.caption else "\n"
    return f"{head}{text}\n"


def _check_markers(text: str, where: str) -> None:
    stack = []
    for match in OPEN_RE.finditer(text):
        closing, name = match.group(1) == "/", match.group(2)
        if not closing:
            if stack:
                raise ValueError(f"{where}: generated:{name} opens inside generated:{stack[-1]}")
            stack.append(name)
        elif not stack or stack.pop() != name:
            raise ValueError(f"{where}: /generated:{name} closes a block that is not open")
    if stack:
        raise ValueError(f"{where}: generated:{stack[-1]} is never closed")


def splice_text(text: str, tables_dir: Path, where: str = "<text>") -> str:
    """``text`` with every generated block refilled from ``tables_dir`` (pure; idempotent)."""
    _check_markers(text, where)
    return BLOCK_RE.sub(lambda m: f"<!-- generated:{m['name']} -->\n{render_block(m['name'], tables_dir)}"
                                  f"<!-- /generated:{m['name']} -->", text)


def default_pages(root: Path) -> list[Path]:
    """The README and every Markdown page of the documentation under ``root``."""
    root = Path(root)
    return [root / "README.md"] + sorted((root / "docs").rglob("*.md"))


def splice_files(paths: list[Path], tables_dir: Path, check: bool = False) -> list[Path]:
    """Refill the blocks of ``paths`` in place (or, with ``check``, only compare): the changed ones."""
    changed = []
    for path in paths:
        old = Path(path).read_text(encoding="utf-8")
        new = splice_text(old, tables_dir, where=str(path))
        if new != old:
            changed.append(Path(path))
            if not check:
                Path(path).write_text(new, encoding="utf-8")
    return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m regen_bench.reporting.splice", description=__doc__.split("\n")[0])
    parser.add_argument("pages", nargs="*", type=Path, help="Markdown files (default: README.md, docs/**/*.md)")
    parser.add_argument("--tables", type=Path, default=Path("report/tables"), help="default: report/tables")
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a page is stale")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        changed = splice_files(args.pages or default_pages(Path.cwd()), args.tables, check=args.check)
    except (OSError, ValueError) as err:
        logger.error("splice: %s", err)
        return 2
    for path in changed:
        logger.info("%s %s", "stale:" if args.check else "spliced:", path)
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
