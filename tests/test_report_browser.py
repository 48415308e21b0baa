"""The smoke report opened in a real browser (headless Chromium through chromedriver).

Chromium and chromedriver come from the system (Debian: ``apt-get install chromium
chromium-driver``; ``.ci/run`` installs them). Without them the test skips, except under
``CI=true``, where it fails (``_shared.skip_or_fail``).
"""

import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pandas as pd
import pytest

from _shared import skip_or_fail

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--window-size=1400,1000")


def _missing(what: str):
    skip_or_fail(what, "install it with: apt-get install -y chromium chromium-driver")


@pytest.fixture
def browser(tmp_path):
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _missing("selenium is not installed (pip install -e '.[test]')")
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if binary is None or driver_path is None:
        _missing(f"no Chromium browser ({binary}) or chromedriver ({driver_path}) on PATH")
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'chromium-profile'}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(executable_path=driver_path))
    driver.set_page_load_timeout(120)
    try:
        yield driver
    finally:
        driver.quit()


_IMAGES = """return Array.from(document.images).map(i => [
    i.getAttribute('src').slice(0, 60), i.complete, i.naturalWidth, i.alt]);"""
_LINKS = "return Array.from(document.querySelectorAll('a[href]')).map(a => a.href);"
_TABLES = """return Array.from(document.querySelectorAll('section')).map(s => [
    s.querySelector('h3') ? s.querySelector('h3').textContent : '',
    Array.from(s.querySelectorAll('a[href$=".csv"]')).map(a => a.getAttribute('href')),
    s.querySelector('table') ? s.querySelector('table').tBodies[0].rows.length : -1,
    s.querySelector('table') ? s.querySelector('table').innerText : '']);"""


def test_report_renders_in_chromium(smoke_report, browser, tmp_path):
    index = Path(smoke_report) / "index.html"
    browser.get(index.resolve().as_uri())
    assert browser.execute_script("return document.readyState") == "complete"
    assert browser.title == "ReGen benchmark report"

    images = browser.execute_script(_IMAGES)
    assert len(images) >= 9 + 5  # an example figure and a GIF per configuration, 5 summary figures
    broken = [(src, alt) for src, complete, width, alt in images if not complete or width <= 0]
    assert not broken, f"images that did not load: {broken}"

    links = browser.execute_script(_LINKS)
    assert links
    for href in links:
        url = urlparse(href)
        assert url.scheme == "file", f"the report links outside itself: {href}"
        target = Path(unquote(url.path))
        assert target.is_file(), f"broken link {href}"
        assert target.resolve().is_relative_to(Path(smoke_report).resolve()), href

    tables = browser.execute_script(_TABLES)
    rendered = [t for t in tables if t[2] >= 0]
    assert len(rendered) >= 4, [t[0] for t in tables]  # Tables 4.3, 4.4, A.1, thesis comparison
    for title, csvs, n_rows, _ in rendered:
        assert len(csvs) == 1, title
        expected = len(pd.read_csv(Path(smoke_report) / csvs[0]))
        assert n_rows == expected, f"{title}: {n_rows} rows in the page, {expected} in {csvs[0]}"
    text = {title: body for title, _, _, body in rendered}
    t43 = next(body for title, body in text.items() if title.startswith("Table 4.3")).splitlines()
    for model in ("MTL RWAE", "RWAE + CL", "CL"):
        for segmentation in ("Seg", "SegW", "No Seg"):
            assert any(line.startswith(f"{model}\t{segmentation}\t") for line in t43), \
                (model, segmentation, t43)

    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, f"console errors: {errors}"

    height = browser.execute_script("return document.documentElement.scrollHeight")
    browser.set_window_size(1400, min(int(height), 16000))
    shot = tmp_path / "report.png"
    assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 10_000


# --- the documentation site (mkdocs build --strict), served over HTTP as a reader gets it ---

@pytest.fixture(scope="module")
def docs_url(tmp_path_factory):
    """``http://127.0.0.1:<port>/`` serving the built site (search runs a web worker: not from file://)."""
    import functools
    import http.server
    import threading

    from _docs_fixtures import build_site

    site = build_site(tmp_path_factory)[0]

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


_DOC_TABLES = """return Array.from(document.querySelectorAll('article table')).map(t =>
    [t.tHead ? t.tHead.innerText : '', t.tBodies[0].rows.length]);"""


def _open_without_errors(browser, url: str) -> None:
    browser.get(url)
    assert browser.execute_script("return document.readyState") == "complete"
    browser.execute_script("return new Promise(r => setTimeout(r, 300))")  # let the theme's scripts run
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, f"console errors on {url}: {errors}"


def test_docs_site_renders_in_chromium(docs_url, browser):
    from regen_bench.reporting.splice import render_block

    tables_dir = Path(__file__).resolve().parents[1] / "report" / "tables"

    _open_without_errors(browser, docs_url + "index.html")
    assert browser.title.startswith("regen_bench")
    text = browser.find_element("css selector", "article").text
    assert "Does the thesis hold?" in text and "Getting started" in text
    headline = next(rows for head, rows in browser.execute_script(_DOC_TABLES) if "synthetic" in head)
    assert headline == len(render_block("headline", tables_dir).strip().splitlines()) - 2

    _open_without_errors(browser, docs_url + "reference/nuisi.html")
    tables = browser.execute_script(_DOC_TABLES)
    expected = len(render_block("nuisi_4_4", tables_dir).strip().splitlines()) - 4  # caption, blank, head, align
    assert any("MSE / hold" in head and rows == expected for head, rows in tables), (tables, expected)

    _open_without_errors(browser, docs_url + "api/pipeline.html")
    heading = browser.find_element("id", "regen_bench.pipeline.regen.ReGenPipeline")
    assert "ReGenPipeline" in heading.text
    assert "One observation" in browser.find_element("css selector", "article").text  # step's docstring

    _open_without_errors(browser, docs_url + "methods/pipeline.html")
    images = browser.execute_script(_IMAGES)
    assert images and all(complete and width > 0 for _, complete, width, _ in images), images
