"""docs/writing_plugins.md's worked examples are excerpts of examples/acme-plugin, whose own tests run them."""

from __future__ import annotations

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "writing_plugins.md").read_text()
PACKAGE = "examples/acme-plugin/"
_BLOCK = re.compile(r"^```(?:python|toml)\n# (examples/\S+)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


_ELISION = re.compile(r"^# \.\.\.\n", re.MULTILINE)


def _excerpt_of(text: str, source: str) -> bool:
    """Whether *text* is in *source* verbatim, or its parts between ``# ...`` lines (the file's import block,
    ``# ...``, a class) are, each verbatim and in the file's order."""
    at = 0
    for part in _ELISION.split(text):
        part = part.strip("\n")  # the blank lines around `# ...` stand for the file's
        found = source.find(part, at)
        if found < 0:
            return False
        at = found + len(part)
    return True


def _stale(doc: str) -> list[str]:
    """The files of the blocks of *doc* headed by a file name whose text is not an excerpt of that file."""
    return [path for path, text in _BLOCK.findall(doc) if not _excerpt_of(text, (ROOT / path).read_text())]


def test_every_worked_example_is_an_excerpt_of_the_example_package() -> None:
    assert _stale(DOC) == []
    assert _stale(DOC.replace("mu, fresh = search.population // 4", "mu, fresh = search.population // 3")) == [
        PACKAGE + "src/acme_curveplan/es.py"]
    # the imports are checked too, and the parts around a `# ...` line must come in the file's order
    assert _stale(DOC.replace("from curveplan.plugin import require_range\n",
                              "from curveplan.plugin import check_point, require_range\n")) == [
        PACKAGE + "src/acme_curveplan/es.py"]
    assert not _excerpt_of("b = 2\n# ...\na = 1\n", "a = 1\nb = 2\n")


def test_the_python_excerpts_show_their_imports() -> None:
    for path, text in _BLOCK.findall(DOC):
        if path.endswith(".py"):
            assert text.startswith("from __future__ import annotations\n"), path
            head = _ELISION.split(text)[0]
            assert re.search(r"^(import|from) curveplan", head, re.MULTILINE), path


def test_there_is_a_worked_example_of_every_kind() -> None:
    shown = {path for path, _ in _BLOCK.findall(DOC)}
    modules = {f"{PACKAGE}src/acme_curveplan/{m}.py" for m in ("plugin", "es", "sine", "ellipse", "capsule",
                                                               "conic", "count", "outline")}
    assert modules | {PACKAGE + "pyproject.toml", PACKAGE + "tests/test_acme.py"} == shown
    plugin = "".join(text for path, text in _BLOCK.findall(DOC) if path.endswith("plugin.py"))
    assert len(re.findall(r"@curveplan.hookimpl\ndef curveplan_register_\w+\(\)", plugin)) == 7


def test_the_pyproject_is_shown_whole_and_pointed_to() -> None:
    (text,) = [text for path, text in _BLOCK.findall(DOC) if path == PACKAGE + "pyproject.toml"]
    assert text == (ROOT / PACKAGE / "pyproject.toml").read_text()
    opening = DOC[: DOC.index("## The plugin API")]
    assert "whole `pyproject.toml`" in opening and '"Worked\nexamples" below' in opening


def test_the_search_box_is_given_in_2d_and_3d() -> None:
    text = " ".join(DOC.split())
    assert "`(xmin, xmax, ymin, ymax)` in 2-D, six `(xmin, xmax, ymin, ymax, zmin, zmax)` in 3-D" in text
