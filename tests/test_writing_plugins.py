"""docs/writing_plugins.md's worked examples are excerpts of examples/acme-plugin, whose own tests run them."""

from __future__ import annotations

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOC = (ROOT / "docs" / "writing_plugins.md").read_text()
PACKAGE = "examples/acme-plugin/"
_BLOCK = re.compile(r"^```(?:python|toml)\n# (examples/\S+)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def _stale(doc: str) -> list[str]:
    """The files of the blocks of *doc* headed by a file name whose text is not in that file, verbatim."""
    return [path for path, text in _BLOCK.findall(doc) if text not in (ROOT / path).read_text()]


def test_every_worked_example_is_an_excerpt_of_the_example_package() -> None:
    assert _stale(DOC) == []
    assert _stale(DOC.replace("mu, fresh = search.population // 4", "mu, fresh = search.population // 3")) == [
        PACKAGE + "src/acme_curveplan/es.py"]


def test_there_is_a_worked_example_of_every_kind() -> None:
    shown = {path for path, _ in _BLOCK.findall(DOC)}
    modules = {f"{PACKAGE}src/acme_curveplan/{m}.py" for m in ("plugin", "es", "sine", "ellipse", "capsule",
                                                               "conic", "count", "outline")}
    assert modules | {PACKAGE + "pyproject.toml", PACKAGE + "tests/test_acme.py"} == shown
    plugin = "".join(text for path, text in _BLOCK.findall(DOC) if path.endswith("plugin.py"))
    assert len(re.findall(r"@curveplan.hookimpl\ndef curveplan_register_\w+\(\)", plugin)) == 7
