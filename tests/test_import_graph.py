"""No import cycles among curveplan's and the built-ins' modules (issue 21).

A module's imports are the ones it runs when it is imported: at module level, in ``if``/``try`` blocks, not
under ``if TYPE_CHECKING`` and not inside functions (those run later, when every module is loaded). An import
of a package's submodule (``from . import anytime``, ``from .fit import refine``) is an edge to that module;
an import of a name defined in a package's ``__init__`` is an edge to the package. The cycles are the
strongly connected components of that graph (scipy's ``connected_components``).
"""

from __future__ import annotations

import ast
import pathlib

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGES = (ROOT / "core" / "curveplan", ROOT / "plugins" / "curveplan_builtins")


def _modules(packages: tuple[pathlib.Path, ...]) -> dict[str, pathlib.Path]:
    """Dotted module name -> file, for every .py file under the package folders."""
    found = {}
    for package in packages:
        for path in sorted(package.rglob("*.py")):
            parts = list(path.relative_to(package.parent).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _imports(name: str, path: pathlib.Path, known: dict[str, pathlib.Path]) -> set[str]:
    """The modules of *known* that importing *name* (from *path*) imports at once."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    edges: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If):
                if "TYPE_CHECKING" not in ast.unparse(node.test):
                    visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                for block in (node.body, node.orelse, node.finalbody, *(h.body for h in node.handlers)):
                    visit(block)
            elif isinstance(node, ast.Import):
                edges.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parent + ([base] if base else []))
                submodules = {f"{base}.{alias.name}" for alias in node.names} & known.keys()
                edges.update(submodules)
                if len(submodules) < len(node.names):
                    edges.add(base)

    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    return (edges & known.keys()) - {name}


def import_cycles(packages: tuple[pathlib.Path, ...]) -> list[list[str]]:
    """The groups of modules (each sorted) that import one another, directly or through others."""
    known = _modules(packages)
    names = sorted(known)
    index = {n: i for i, n in enumerate(names)}
    pairs = [(index[a], index[b]) for a in names for b in _imports(a, known[a], known)]
    rows, cols = (np.array(side, dtype=int) for side in zip(*pairs, strict=True)) if pairs else ([], [])
    graph = csr_matrix((np.ones(len(pairs)), (rows, cols)), shape=(len(names), len(names)))
    _, label = connected_components(graph, directed=True, connection="strong")
    groups = [[names[i] for i in np.flatnonzero(label == group)] for group in np.unique(label)]
    return [group for group in groups if len(group) > 1]


def test_no_module_imports_itself_through_others() -> None:
    assert import_cycles(PACKAGES) == []


@pytest.mark.parametrize(("a_text", "cycle"), [
    ("from .b import f\n", [["pkg.a", "pkg.b"]]),                   # a -> b -> a
    ("from . import b\n", [["pkg.a", "pkg.b"]]),                    # a submodule imported by name
    ("if TYPE_CHECKING:\n    from .b import f\n", []),             # for the type checker only
    ("def g():\n    from .b import f\n", []),                      # at call time
    ("try:\n    from .b import f\nexcept ImportError:\n    pass\n", [["pkg.a", "pkg.b"]]),
])
def test_a_cycle_is_found_where_python_would_run_it(tmp_path: pathlib.Path, a_text: str, cycle: list) -> None:
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text(a_text)
    (package / "b.py").write_text("from .a import g\n")
    assert import_cycles((package,)) == cycle
