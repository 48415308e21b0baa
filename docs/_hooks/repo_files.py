"""MkDocs hook: serve the repository files a page links to outside ``docs/`` (the report's figures).

A page links a figure by its path in the repository, relative to the page's own file, e.g.
``../../report/figures/fig_3_2_zcv_nuisi.png`` from ``docs/data/segmentation.md``, so the link works
on the repository host as written. MkDocs serves only files under ``docs/``: this hook adds each
such file to the site as ``_repo/<path in the repository>`` (copied at build time, never committed
twice) and rewrites the link to it. Only files under :data:`SERVED` are added; any other link is
left as it is, so ``mkdocs build --strict`` still fails on a link to a missing file.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File

SERVED = ("report/figures/", "report/animations/")
PREFIX = "_repo"
LINK = re.compile(r"(\]\()([^)\s#]+)((?:#[^)\s]*)?\))")  # a Markdown link or image target


def _repo_path(src_uri: str, target: str) -> str | None:
    """The repository path a page's relative link points to, if it is one this hook serves."""
    if "://" in target or target.startswith(("/", "mailto:")):
        return None
    joined = posixpath.normpath(posixpath.join("docs", posixpath.dirname(src_uri), target))
    return joined if joined.startswith(SERVED) else None


def on_files(files, config):
    root = Path(config.config_file_path).parent
    for page in list(files.documentation_pages()):
        text = Path(page.abs_src_path).read_text(encoding="utf-8")
        for match in LINK.finditer(text):
            rel = _repo_path(page.src_uri, match.group(2))
            if rel is None or not (root / rel).is_file():
                continue
            if files.get_file_from_path(f"{PREFIX}/{rel}") is None:
                files.append(File.generated(config, f"{PREFIX}/{rel}", abs_src_path=str(root / rel)))
    return files


def on_page_markdown(markdown, page, config, files):
    def rewrite(match: re.Match) -> str:
        rel = _repo_path(page.file.src_uri, match.group(2))
        if rel is None or files.get_file_from_path(f"{PREFIX}/{rel}") is None:
            return match.group(0)
        target = posixpath.relpath(f"{PREFIX}/{rel}", posixpath.dirname(page.file.src_uri) or ".")
        return f"{match.group(1)}{target}{match.group(3)}"

    return LINK.sub(rewrite, markdown)
