"""``index.md`` and a self-contained ``index.html`` linking every table and figure."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from regen_bench.reporting.tables import write_text

__all__ = ["Artifact", "write_index"]


@dataclass
class Artifact:
    """One report item: a table (csv/md/tex) or a figure (png/pdf) or an animation (gif).

    ``paths`` are relative to the report folder; ``html`` is the inline
    HTML of a table (figures are embedded from their PNG/GIF).
    """

    kind: str  # "table" | "figure" | "animation"
    title: str
    caption: str
    paths: list[str]
    html: str = ""
    section: str = ""
    extra: dict = field(default_factory=dict)


_STYLE = """body{font-family:sans-serif;max-width:75em;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:85%;margin:.5em 0}th,td{padding:.2em .5em;
border-bottom:1px solid #ccc;text-align:right}th{border-bottom:2px solid #444}
td:first-child,th:first-child,td:nth-child(2){text-align:left}td.failed{color:#a00;text-align:left}
img{max-width:100%;height:auto}figure{margin:1em 0}figcaption,.caption{font-size:90%;color:#444}
.links{font-size:85%}"""


def _links(paths: list[str]) -> str:
    return " · ".join(f"[{Path(p).suffix.lstrip('.')}]({p})" for p in paths)


#: Images are embedded in index.html (base64) until this many bytes; later ones are linked,
#: so a report of many configurations stays small enough to keep in the repository.
EMBED_BUDGET_BYTES = 1_200_000


def write_index(out: str | Path, artifacts: list[Artifact], *, title: str, summary: list[str],
                embed_budget: int = EMBED_BUDGET_BYTES) -> list[Path]:
    """Write ``index.md`` (links) and ``index.html`` (tables inline; images base64 while the
    embedded total stays under ``embed_budget`` bytes, linked after that); return both."""
    out = Path(out)
    embedded = 0
    md = [f"# {title}", ""] + [f"- {line}" for line in summary] + [""]
    body = [f"<h1>{html.escape(title)}</h1>", "<ul>" + "".join(
        f"<li>{html.escape(s)}</li>" for s in summary) + "</ul>"]
    section = None
    for art in artifacts:
        if art.section != section:
            section = art.section
            if md[-1] != "":
                md.append("")
            md += [f"## {section}", ""]
            body.append(f"<h2>{html.escape(section)}</h2>")
        main = next((p for p in art.paths if p.endswith((".md", ".png", ".gif"))), art.paths[0])
        md.append(f"- [{art.title}]({main}): {art.caption} ({_links(art.paths)})")
        links = " · ".join(f'<a href="{html.escape(p)}">{html.escape(Path(p).suffix.lstrip("."))}</a>'
                           for p in art.paths)
        if art.kind == "table":
            body.append(f'<section><h3>{html.escape(art.title)}</h3><p class="caption">'
                        f'{html.escape(art.caption)} <span class="links">({links})</span></p>'
                        f"\n{art.html}\n</section>")
        else:
            image = next((p for p in art.paths if p.endswith((".png", ".gif"))), None)
            img = ""
            if image is not None and (out / image).exists():
                raw = (out / image).read_bytes()
                if embedded + len(raw) <= embed_budget:
                    embedded += len(raw)
                    mime = "image/gif" if image.endswith(".gif") else "image/png"
                    data = base64.b64encode(raw).decode("ascii")
                    img = f'<img alt="{html.escape(art.title)}" src="data:{mime};base64,{data}">'
                else:
                    img = f'<img alt="{html.escape(art.title)}" src="{html.escape(image)}">'
            body.append(f"<figure>{img}<figcaption><b>{html.escape(art.title)}.</b> "
                        f'{html.escape(art.caption)} <span class="links">({links})</span>'
                        "</figcaption></figure>")
    md.append("")
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
    return [write_text(out / "index.md", "\n".join(md)), write_text(out / "index.html", page)]
