"""The documentation site: it builds strictly, every README section has a home, links resolve."""

import re
from pathlib import Path

import pytest
import yaml

from _docs_fixtures import build_site

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return build_site(tmp_path_factory)[0]


def _nav_pages(nav) -> list[str]:
    out = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        out += _nav_pages(value) if isinstance(value, list) else [value]
    return out


def test_every_page_is_in_the_nav_and_built(site):
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    nav = _nav_pages(config["nav"])
    pages = sorted(str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md"))
    assert sorted(nav) == pages
    for page in pages:
        assert (site / page.replace(".md", ".html")).is_file(), page
    api = (site / "api" / "pipeline.html").read_text(encoding="utf-8")
    assert 'id="regen_bench.pipeline.regen.ReGenPipeline"' in api  # mkdocstrings rendered the class
    assert "returns a <code>StepOutput</code>" in api and ":class:" not in api  # roles as code


def test_repository_figures_are_served_not_committed_twice(site):
    page = (site / "methods" / "pipeline.html").read_text(encoding="utf-8")
    src = re.search(r'<img[^>]+src="([^"]*examples_rwae_cl_noseg[^"]*)"', page)[1]
    served = (site / "methods" / src).resolve()
    assert served.is_file() and served.is_relative_to(site.resolve())
    assert served.read_bytes() == (ROOT / "report" / "figures" / served.name).read_bytes()
    assert not list((ROOT / "docs").rglob("*.png"))


def test_the_readme_is_short_and_its_relative_links_resolve():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 150
    targets = [t for t in LINK.findall(text) if "://" not in t and not t.startswith("#")]
    assert any(t.startswith("docs/") for t in targets)
    for target in targets:
        assert (ROOT / target.split("#")[0]).is_file(), f"README links to a missing file: {target}"
