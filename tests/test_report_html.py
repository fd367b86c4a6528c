"""report.html (curveplan.studies.html): report.md as one self-contained page. Read back by the standard
library's HTML parser everywhere (every table of report.md with the same rows, every image embedded, nothing
loaded from outside), and, where Debian's ``chromium`` is installed (CI installs it and fails the browser tests
without it), rendered as a reader sees it: a screenshot, the DOM's tables, sorting by a click, no console
error and no request leaving the page."""

from __future__ import annotations

import base64
import os
import re
import shutil
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest

import curveplan
from curveplan.studies.html import render_html, write_html

#: This module on one worker (xdist group): its module fixtures, the study and the browser, are computed once.
pytestmark = pytest.mark.xdist_group("report-html")

#: Four cells of three seeds on one circle (about 3 s with the report).
STUDY = {
    "scenario": {"name": "test/circle", "bounds": [0.0, 10.0, 0.0, 10.0], "start": [0.5, 0.5], "goal": [9.5, 9.5],
                 "obstacles": [{"kind": "circle", "center": [5.0, 5.0], "radius": 1.5}]},
    "path": {"samples": 100},
    "optimizer": {"name": "gwo", "population": 10, "iterations": 4},
    "study": {"seeds": 3, "grid": {"optimizer.name": ["ga", "gwo"]},
              "variants": [{"label": "bezier", "path.family": "bezier"},
                           {"label": "bspline-5", "path.family": "bspline", "path.control_points": 5}]},
}


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("study")
    curveplan.study(STUDY, out)
    return out


class _Page(HTMLParser):
    """The tables (rows of cell texts, header row first), the images' sources and every URL-valued attribute
    of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self.images: list[str] = []
        self.urls: list[tuple[str, str, str]] = []
        self.scripts: list[dict[str, str | None]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        for name, value in attrs:
            if name in ("src", "href", "action", "poster", "data", "srcset") and value is not None:
                self.urls.append((tag, name, value))
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "img":
            self.images.append(values.get("src") or "")
        elif tag == "script":
            self.scripts.append(values)

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


def _page(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    page.close()
    return page


def _markdown_tables(text: str) -> list[list[list[str]]]:
    """The pipe tables of a markdown text, read line by line (header row first, the separator row dropped)."""
    tables: list[list[list[str]]] = []
    block: list[str] = []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            block.append(line)
            continue
        if len(block) >= 2 and re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", block[1].replace(" ", "")):
            rows = [block[0], *block[2:]]
            tables.append([[cell.strip() for cell in row.strip().strip("|").split("|")] for row in rows])
        block = []
    return tables


def _markdown_images(text: str) -> list[str]:
    return re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text)


def test_report_html_has_report_md_s_tables_and_embeds_its_figures(folder: Path) -> None:
    markdown = (folder / "report.md").read_text()
    page = _page((folder / "report.html").read_text())
    expected = _markdown_tables(markdown)
    assert len(expected) >= 3  # summary, pairwise tests, ranks and whatever else the report adds
    assert page.tables == expected
    names = _markdown_images(markdown)
    assert "routes.png" in names and len(page.images) == len(names)
    for src, name in zip(page.images, names):
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix)
        assert base64.b64decode(src[len(prefix):]) == (folder / name).read_bytes()
    for tag, attribute, url in page.urls:  # nothing that would load, or link, outside the folder
        parts = urlsplit(url)
        assert not parts.netloc and parts.scheme in ("", "data"), (tag, attribute, url)
        assert parts.scheme != "data" or (tag, attribute) == ("img", "src")
    assert page.scripts == [{}]  # one inline script, none from a file


def test_report_html_follows_whatever_report_md_says(tmp_path: Path) -> None:
    from PIL import Image

    Image.new("RGB", (3, 2), "teal").save(tmp_path / "new figure.png")
    png = (tmp_path / "new figure.png").read_bytes()
    (tmp_path / "report.md").write_text("# Study x\n\n## A section another report adds\n\n| a | b |\n|---|---|\n"
                                        "| 1 | `x` |\n\n![new](new%20figure.png)\n\n<b>raw</b> [runs](runs.csv)\n")
    page_text = write_html(tmp_path).read_text()
    page = _page(page_text)
    assert "<title>Study x</title>" in page_text and "<h2>A section another report adds</h2>" in page_text
    assert page.tables == [[["a", "b"], ["1", "x"]]]
    assert page.images == ["data:image/png;base64," + base64.b64encode(png).decode()]
    assert "&lt;b&gt;raw&lt;/b&gt;" in page_text  # raw HTML is shown, never passed through
    assert ("a", "href", "runs.csv") in page.urls


@pytest.mark.parametrize("src", ["https://example.org/x.png", "//example.org/x.png", "/etc/x.png", "missing.png"])
def test_an_image_that_is_not_a_file_of_the_folder_is_refused(tmp_path: Path, src: str) -> None:
    with pytest.raises(ValueError, match="cannot be embedded"):
        render_html(f"# r\n\n![x]({src})\n", tmp_path)


# -- in a browser ------------------------------------------------------------------------------------------------

#: A table whose columns sort differently as numbers and as text; blanks ("-", "") go last.
SORTING = """# Sorting

| name | value | note |
|---|---|---|
| b | 10 | x |
| a | 9 | - |
| c | - | y |
| d | 1.5e1 | z |
| e | 2 (0.1) | w |
"""


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Headless Chromium (Debian's package) driven by Playwright, which downloads no browser of its own here."""
    chromium = shutil.which("chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if chromium is None or sync_playwright is None:
        missing = "chromium (apt-get install chromium)" if chromium is None else "playwright (the test extra)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{missing} is missing; .ci/run installs it")
        pytest.skip(f"{missing} is missing")
    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=chromium)
        yield launched
        launched.close()


def _open(browser: Any, path: Path) -> tuple[Any, list[str]]:
    """A page showing *path*; the list that collects its console errors, uncaught exceptions and every
    request that is not the page itself or a data: URI."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("request", lambda r: problems.append(f"request: {r.url}")
            if not (r.url.startswith("data:") or r.url == path.as_uri()) else None)
    page.goto(path.as_uri())
    page.wait_for_load_state("load")
    return page, problems


def _column(page: Any, table: int, column: int) -> list[str]:
    return page.evaluate("([t, c]) => Array.from(document.querySelectorAll('table')[t].tBodies[0].rows)"
                         ".map(r => r.cells[c].textContent.trim())", [table, column])


def test_report_html_in_chromium(browser: Any, folder: Path, tmp_path: Path) -> None:
    page, problems = _open(browser, folder / "report.html")
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    from PIL import Image

    with Image.open(shot) as image:
        width, height = image.size
        colours = image.convert("RGB").getcolors(maxcolors=1 << 20)
    assert width >= 1280 and height > 2000 and (colours is None or len(colours) > 50)  # text, tables, figures
    expected = _markdown_tables((folder / "report.md").read_text())
    shown = page.evaluate("Array.from(document.querySelectorAll('table')).map(t => Array.from(t.rows)"
                          ".map(r => Array.from(r.cells).map(c => c.textContent.trim())))")
    assert shown == expected
    assert page.evaluate("Array.from(document.images).every(i => i.complete && i.naturalWidth > 100)")
    # the summary: sort by the median seconds, numerically, then the other way
    header = expected[0][0]
    column = header.index("seconds (median)")
    before = _column(page, 0, column)
    page.locator("table").nth(0).locator("th").nth(column).click()
    ascending = _column(page, 0, column)
    assert sorted(ascending) == sorted(before) and [float(v) for v in ascending] == sorted(float(v) for v in before)
    page.locator("table").nth(0).locator("th").nth(column).click()
    descending = _column(page, 0, column)
    assert [float(v) for v in descending] == sorted((float(v) for v in before), reverse=True)
    assert page.locator("table").nth(0).locator("th").nth(column).get_attribute("aria-sort") == "descending"
    assert problems == []
    page.close()


def test_sorting_is_numeric_with_blanks_last(browser: Any, tmp_path: Path) -> None:
    path = tmp_path / "sorting.html"
    path.write_text(render_html(SORTING, tmp_path))
    page, problems = _open(browser, path)
    header = page.locator("th")
    header.nth(1).click()
    assert _column(page, 0, 0) == ["e", "a", "b", "d", "c"]  # 2, 9, 10, 15, blank (as text: 10 < 1.5e1 < 2 < 9)
    header.nth(1).click()
    assert _column(page, 0, 0) == ["d", "b", "a", "e", "c"]  # the blank still last
    header.nth(2).press("Enter")  # the keyboard sorts too
    assert _column(page, 0, 2) == ["w", "x", "y", "z", "-"]
    header.nth(0).click()
    assert _column(page, 0, 0) == ["a", "b", "c", "d", "e"]
    assert [header.nth(i).get_attribute("aria-sort") for i in range(3)] == ["ascending", None, None]
    assert problems == []
    page.close()
