"""report.html: a study's report.md as one self-contained page to share.

The page is report.md rendered by markdown-it-py (CommonMark with GitHub's pipe tables), so it follows whatever
report.md says: every figure report.md references is embedded as a ``data:`` URI, every table sorts by a click
on its header (an inline script: numbers numerically, text naturally, blank cells last either way), and a
Content-Security-Policy lets the page load nothing from anywhere (no fonts, scripts or styles from outside).
Links to the study's other files (runs.csv, ...) stay relative: they work beside the folder's files and load
nothing.
"""

from __future__ import annotations

import base64
import html
import mimetypes
import os
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import unquote, urlsplit

from ..output import write_atomic

if TYPE_CHECKING:
    from markdown_it import MarkdownIt
    from markdown_it.token import Token

__all__ = ["render_html", "write_html"]

#: The page's policy: nothing but its own inline style and script and its embedded images.
_POLICY = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'"

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "Liberation Sans", sans-serif; margin: 2em auto;
       max-width: 80em; padding: 0 1em; line-height: 1.45; color: #1b1b1b; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; display: block; max-width: 100%;
        overflow-x: auto; }
th, td { border: 1px solid #c8c8c8; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
thead th { background: #eef1f5; cursor: pointer; user-select: none; }
thead th:hover, thead th:focus { background: #dde3ea; }
thead th::after { content: " \\2195"; color: #8a8a8a; }
thead th[aria-sort="ascending"]::after { content: " \\25B2"; color: #1b1b1b; }
thead th[aria-sort="descending"]::after { content: " \\25BC"; color: #1b1b1b; }
tbody tr:nth-child(even) { background: #f8f9fb; }
img { max-width: 100%; height: auto; display: block; margin: 0.5em 0 1.5em; }
code { background: #f2f2f2; padding: 0 0.2em; }
"""

#: Makes every table sortable by its header row. A column is numeric when each of its non-blank cells starts
#: with a number ("0.93 (0.02)", "3/5 [0.23, 0.88]" sort by 0.93 and 3); blank cells ("", "-", "nan") go last
#: in both directions; ties keep their order (Array.prototype.sort is stable).
_SCRIPT = r"""
(function () {
  "use strict";
  var NUMBER = /^[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?/i;
  function blank(text) { return text === "" || text === "-" || text === "\u2013" || text === "\u2014" ||
                                /^nan$/i.test(text); }
  function sortBy(table, column, header) {
    var body = table.tBodies[0];
    if (!body) { return; }
    var rows = Array.prototype.slice.call(body.rows);
    var texts = rows.map(function (row) {
      return row.cells[column] ? row.cells[column].textContent.trim() : "";
    });
    var numeric = texts.every(function (t) { return blank(t) || NUMBER.test(t); });
    var descending = header.getAttribute("aria-sort") === "ascending";
    Array.prototype.forEach.call(header.parentNode.cells, function (th) { th.removeAttribute("aria-sort"); });
    header.setAttribute("aria-sort", descending ? "descending" : "ascending");
    var order = rows.map(function (_, i) { return i; });
    order.sort(function (a, b) {
      var x = texts[a], y = texts[b], bx = blank(x), by = blank(y);
      if (bx || by) { return bx === by ? 0 : (bx ? 1 : -1); }
      var c = numeric ? parseFloat(x.match(NUMBER)[0]) - parseFloat(y.match(NUMBER)[0])
                      : x.localeCompare(y, undefined, {numeric: true});
      return descending ? -c : c;
    });
    order.forEach(function (i) { body.appendChild(rows[i]); });
  }
  Array.prototype.forEach.call(document.querySelectorAll("table"), function (table) {
    if (!table.tHead || !table.tHead.rows.length) { return; }
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, column) {
      th.tabIndex = 0;
      th.title = "Sort by this column (click again to reverse)";
      th.addEventListener("click", function () { sortBy(table, column, th); });
      th.addEventListener("keydown", function (event) {
        if (event.key === "Enter" || event.key === " ") { event.preventDefault(); sortBy(table, column, th); }
      });
    });
  });
})();
"""


def _parser() -> MarkdownIt:
    """CommonMark with pipe tables; raw HTML in the markdown is shown as text, never passed through."""
    from markdown_it import MarkdownIt  # here, not at the top: importing curveplan should not load it

    return MarkdownIt("commonmark", {"html": False}).enable("table")


def _data_uri(src: str, folder: Path) -> str:
    """The file *src* (relative to *folder*, as report.md references it) as a ``data:`` URI.

    :raises ValueError: *src* is not a file of the folder (a URL, an absolute path or a missing file): the
        report's writer referenced a figure it did not write."""
    parts = urlsplit(src)
    path = Path(unquote(parts.path))
    if parts.scheme or parts.netloc or path.is_absolute() or not (folder / path).is_file():
        raise ValueError(f"{folder / 'report.md'}: image {src!r} is not a file of the study's folder, so it "
                             "cannot be embedded in report.html")
    mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    return f"data:{mime};base64,{base64.b64encode((folder / path).read_bytes()).decode('ascii')}"


def _images(tokens: list[Token]) -> list[Token]:
    """Every image token of a parsed document (images live among the inline tokens' children)."""
    out: list[Token] = []
    for token in tokens:
        if token.type == "image":
            out.append(token)
        if token.children:
            out += _images(token.children)
    return out


def render_html(markdown: str, folder: str | os.PathLike[str], title: str | None = None) -> str:
    """*markdown* (a report.md) as one self-contained HTML page: its images, files of *folder*, embedded as
    ``data:`` URIs, its tables sortable. *title* defaults to the text of the first heading."""
    md = _parser()
    tokens = md.parse(markdown)
    base = Path(folder)
    for image in _images(tokens):
        image.attrSet("src", _data_uri(str(image.attrGet("src") or ""), base))
    if title is None:
        title = next((tokens[i + 1].content for i, t in enumerate(tokens[:-1]) if t.type == "heading_open"),
                     "report")
    body = md.renderer.render(tokens, md.options, {})
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<meta http-equiv=\"Content-Security-Policy\" content=\"{_POLICY}\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n{body}"
            f"<script>{_SCRIPT}</script>\n</body>\n</html>\n")


def write_html(folder: str | os.PathLike[str]) -> Path:
    """Write *folder*/report.html from *folder*/report.md (:func:`render_html`); its path."""
    base = Path(folder)
    path = base / "report.html"
    write_atomic(path, render_html((base / "report.md").read_text(encoding="utf-8"), base))
    return path
