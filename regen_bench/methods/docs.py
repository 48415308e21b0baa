"""Code blocks of the documentation, so a test can run what the docs show (docs/methods/adding.md "Adding a method")."""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["extract_code_block"]


def extract_code_block(markdown: str | Path, title: str) -> str:
    """The body of the fenced block whose info string has ``title="<title>"`` in the markdown file
    ``markdown`` (e.g. docs/methods/adding.md); ValueError when there is none or
    several, naming the file."""
    text = Path(markdown).read_text(encoding="utf-8")
    pattern = re.compile(r"^(`{3,})[^\n]*title=\"" + re.escape(title) + r"\"[^\n]*\n(.*?)^\1\s*$",
                         re.MULTILINE | re.DOTALL)
    found = pattern.findall(text)
    if len(found) != 1:
        raise ValueError(f"{markdown}: expected one code block titled {title!r}, found {len(found)}")
    return found[0][1]
