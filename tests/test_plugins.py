"""The plugin architecture: registration, lookup errors, third-party plugins, and the rules core/ keeps."""

from __future__ import annotations

import ast
import dataclasses
import functools
import importlib.metadata
import inspect
import json
import os
import pathlib
import re
import subprocess
import sys
import textwrap

import numpy as np
import pluggy
import pytest

import curveplan
import curveplan_builtins
from curveplan import hookspecs
from curveplan.manager import get_plugin_manager

ROOT = pathlib.Path(__file__).resolve().parent.parent
HOOKS = sorted(n for n in hookspecs.__all__ if n.startswith("curveplan_"))


def _python_files(folder: str) -> list[pathlib.Path]:
    return sorted((ROOT / folder).rglob("*.py"))


@functools.cache
def _tree(path: pathlib.Path) -> ast.Module:
    """The parsed source of *path*, parsed once for the rules below (which only read the trees; they are one
    xdist group, "code-rules", so one worker parses each file once)."""
    return ast.parse(path.read_text())


# ------------------------------------------------------------------------------------------------------------
# Rules of the code base


@pytest.mark.xdist_group("code-rules")
def test_core_never_imports_a_plugin_module() -> None:
    for path in _python_files("core"):
        for node in ast.walk(_tree(path)):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")]
            for name in names:
                assert not name.startswith("curveplan_builtins"), f"{path}: imports {name}"


_ALLOWED_NP_RANDOM = {"default_rng", "Generator", "SeedSequence", "PCG64", "BitGenerator"}


@pytest.mark.xdist_group("code-rules")
def test_no_global_random_state_anywhere() -> None:
    for path in _python_files("core") + _python_files("plugins"):
        for node in ast.walk(_tree(path)):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert "random" not in mods, f"{path}: imports the random module"
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute):
                if node.value.attr == "random" and node.attr not in _ALLOWED_NP_RANDOM:
                    pytest.fail(f"{path}:{node.lineno}: uses np.random.{node.attr} (global state)")


@pytest.mark.xdist_group("code-rules")
def test_no_eval_or_exec_on_anything() -> None:
    for path in _python_files("core") + _python_files("plugins"):
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in ("eval", "exec", "compile"), f"{path}:{node.lineno}: {node.func.id}()"


def test_builtins_are_listed_once() -> None:
    """Every module of curveplan_builtins that implements a hook is in PLUGINS, and nothing else lists them:
    curveplan declares no entry points of its own."""
    eps = importlib.metadata.distribution("curveplan").entry_points.select(group="curveplan")
    assert list(eps) == []
    with_hooks = set()
    for path in _python_files("plugins"):
        if "@curveplan.hookimpl" in path.read_text():
            parts = path.relative_to(ROOT / "plugins").with_suffix("").parts
            with_hooks.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    assert with_hooks == set(curveplan_builtins.PLUGINS)


#: The plugin API: the only curveplan modules a plugin may import from, and of each only its ``__all__``.
PLUGIN_API = ("curveplan", "curveplan.plugin", "curveplan.testing")

#: The plugins the API rule reads: (source root, top-level package). The built-ins could be a third party's.
PLUGIN_SOURCES = (("plugins", "curveplan_builtins"), ("examples/acme-plugin/src", "acme_curveplan"))

#: Violations the rule knows of, each with where it is tracked (none left). The test fails when one of them is
#: gone too, so that this list cannot outlive the violation.
PENDING: dict[str, list[str]] = {}


def _public(module: str) -> set[str]:
    return set(getattr(importlib.import_module(module), "__all__", ()))


def _private_imports(tree: ast.AST, module: str, is_package: bool = False) -> list[str]:
    """What the plugin module *module* (a package's ``__init__`` when *is_package*) imports beyond the plugin
    API. The rule:

    - from curveplan, only the modules of :data:`PLUGIN_API`, and of each only the names in its ``__all__``
      (``import curveplan.run`` and ``curveplan.options.require_range`` are violations as much as
      ``from curveplan.options import require_range``);
    - from its own distribution (``curveplan_builtins`` for a built-in), relative or absolute:

      - never a name with a leading underscore, even from a sibling: such a name is private to its module;
      - from its own package (its sibling modules, the package's ``__init__``), any other name, and the
        package's private modules (``checkers/_broad.py`` is shared by the checkers beside it);
      - from another package (``..solids`` from ``checkers/``), only names in the module's ``__all__``, and
        never from a private module (a ``_name`` module is its own package's helper).
    """
    package = module if is_package else module.rpartition(".")[0]
    root = module.split(".")[0]
    found: list[str] = []

    def check(target: str, names: list[str]) -> None:
        if target.split(".")[0] == "curveplan":
            if target not in PLUGIN_API:
                found.append(target)
            else:
                found.extend(f"{target}.{n}" for n in names if n not in _public(target))
            return
        if target.split(".")[0] != root:
            return  # numpy, shapely, ...
        found.extend(f"{target}.{n}" for n in names if n.startswith("_"))
        if target == package or target.rpartition(".")[0] == package:
            return  # its own package
        if any(part.startswith("_") for part in target.split(".")):
            found.append(target)
        else:
            found.extend(f"{target}.{n}" for n in names if not n.startswith("_") and n not in _public(target))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                check(a.name, [])
        elif isinstance(node, ast.ImportFrom):
            base = package if node.level <= 1 else package.rsplit(".", node.level - 1)[0]
            target = (base + "." + node.module if node.module else base) if node.level else node.module or ""
            names = [a.name for a in node.names]
            if node.level and not node.module:  # from . import sibling: the siblings are what is imported
                for name in names:
                    check(f"{target}.{name}", [])
            else:
                check(target, names)
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "curveplan":
            if node.attr not in _public("curveplan") and f"curveplan.{node.attr}" not in PLUGIN_API:
                found.append(f"curveplan.{node.attr}")
        elif (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute)
              and isinstance(node.value.value, ast.Name) and node.value.value.id == "curveplan"
              and f"curveplan.{node.value.attr}" in PLUGIN_API[1:] and node.attr not in _public(
                  f"curveplan.{node.value.attr}")):
            found.append(f"curveplan.{node.value.attr}.{node.attr}")
    return sorted(found)


def _plugin_modules() -> list[tuple[pathlib.Path, str, bool]]:
    """Every module of the built-ins and of the example plugin: (path, module name, is a package)."""
    out = []
    for folder, package in PLUGIN_SOURCES:
        for path in sorted((ROOT / folder / package).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            is_package = parts[-1] == "__init__"
            out.append((path, ".".join(parts[:-1] if is_package else parts), is_package))
    return out


@pytest.mark.xdist_group("code-rules")
def test_plugins_use_only_the_plugin_api() -> None:
    """Every name a built-in (or the example plugin) imports from curveplan is in the plugin API, and every
    name it imports from another of its modules is allowed by :func:`_private_imports`'s rule: the built-ins
    could be a third party's plugin, and a plugin module can change what it does not export."""
    modules = _plugin_modules()
    assert len(modules) > 30 and any(m.startswith("acme_curveplan") for _, m, _ in modules)
    found = {m: v for path, m, pkg in modules if (v := _private_imports(_tree(path), m, pkg))}
    assert found == PENDING


def test_the_plugin_api_is_documented_name_for_name() -> None:
    """docs/writing_plugins.md's table of ``curveplan.plugin`` lists exactly its ``__all__``."""
    import curveplan.plugin

    doc = (ROOT / "docs" / "writing_plugins.md").read_text()
    table = doc.split("`curveplan.plugin` holds:", 1)[1].split("\n\n", 2)[1]
    names = {n for row in table.splitlines()[2:] for n in re.findall(r"`(\w+)`", row.split("|")[2])}
    assert names == set(curveplan.plugin.__all__)
    assert len(curveplan.plugin.__all__) == len(set(curveplan.plugin.__all__))


def test_the_plugin_api_rule_catches_private_imports() -> None:
    def rule(source: str, module: str = "curveplan_builtins.checkers.analytic", is_package: bool = False):
        return _private_imports(ast.parse(textwrap.dedent(source)), module, is_package)

    # curveplan: only its face, curveplan.plugin and curveplan.testing, and of those only __all__
    assert rule("""
        import curveplan
        import curveplan.plugin
        from curveplan import Checker, hookimpl
        from curveplan.plugin import ToleranceOptions, require_range, near_segment
        from curveplan.testing import check_checker
        x = curveplan.hookimpl, curveplan.plugin.dumps, curveplan.ConfigError
        """) == []
    assert rule("""
        import curveplan._x
        import curveplan.run
        from curveplan.options import require_range
        from curveplan import hookimpl, _secret
        from curveplan.plugin import parse_options
        x = curveplan.options.require_range, curveplan.geometry, curveplan.plugin.finite
        """) == ["curveplan._secret", "curveplan._x", "curveplan.geometry", "curveplan.options", "curveplan.options",
                 "curveplan.plugin.finite", "curveplan.plugin.parse_options", "curveplan.run"]
    # its own package: siblings and the package's private modules, but no private names
    assert rule("from ._broad import BoxGrid\nfrom . import _convex, fcl_checker\n"
                "from curveplan_builtins.checkers.fcl_checker import FclModel\n") == []
    assert rule("from .fcl_checker import _convex_pieces, FclChecker\nfrom ._broad import _helper\n",
                "curveplan_builtins.checkers._fcl3d") == ["curveplan_builtins.checkers._broad._helper",
                                                          "curveplan_builtins.checkers.fcl_checker._convex_pieces"]
    # another package: only its __all__, never its private modules
    assert rule("from ..solids import Box, Sphere\nfrom curveplan_builtins.optimizers.gwo import rank_leaders\n") == []
    assert rule("from ..optimizers.ga import decode\nfrom ..checkers._broad import BoxGrid\n"
                "from .checkers import _convex\nimport curveplan_builtins.checkers._fields\n",
                "curveplan_builtins.paper") == [
        "curveplan_builtins.checkers._broad", "curveplan_builtins.checkers._convex",
        "curveplan_builtins.checkers._fields", "curveplan_builtins.optimizers.ga.decode"]
    # a package's __init__ is in its own package; the example plugin's siblings alike
    assert rule("from ._broad import BoxGrid\n", "curveplan_builtins.checkers", is_package=True) == []
    assert rule("from .ellipse import Ellipse\n", "acme_curveplan.conic") == []


# ------------------------------------------------------------------------------------------------------------
# Lookup and registration


def test_unknown_names_list_the_known_ones(plugins) -> None:
    with pytest.raises(curveplan.UnknownPluginError) as err:
        plugins.optimizers.get("gwo2")
    message = str(err.value)
    assert "unknown optimizer 'gwo2'; did you mean 'gwo'?" in message
    assert "'ga', 'gwo'" in message and "curveplan plugins" in message
    with pytest.raises(curveplan.UnknownPluginError, match="Known path families: 'bezier'"):
        plugins.path_families.get("spline")


class _DuplicateGWO:
    class GWO(curveplan.Optimizer):
        name = "gwo"

        def _optimize(self, search, rng):  # pragma: no cover - never run
            raise AssertionError

    @curveplan.hookimpl
    def curveplan_register_optimizers(self):
        return [self.GWO]


def test_two_providers_of_one_name_make_only_that_name_an_error_naming_both(caplog) -> None:
    plugins = get_plugin_manager(autoload=False, extra=[_DuplicateGWO()])
    assert [r.getMessage().startswith("optimizer 'gwo' is provided by both plugin ") for r in caplog.records] == [True]
    assert "plugin 'gwo' (curveplan " in caplog.records[0].getMessage()
    assert plugins.optimizers.get("ga").name == "ga"
    with pytest.raises(curveplan.DuplicatePluginError) as err:
        plugins.optimizers.get("gwo")
    assert "optimizer 'gwo' is provided by both" in str(err.value) and "plugin 'gwo' (curveplan " in str(err.value)
    assert '[plugins] disable = ["gwo"]' in str(err.value)
    assert [i.name for i in plugins.describe() if i.kind == "optimizer"].count("gwo") == 2


_CLASHING = '''
import curveplan


class Wolf(curveplan.Optimizer):
    name = "{name}"

    def _optimize(self, search, rng):
        search.evaluate(((search.lower + search.upper) / 2)[None])
        search.end_iteration()


@curveplan.hookimpl
def curveplan_register_optimizers():
    return [Wolf]
'''


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_two_distributions_that_clash_break_only_configs_that_use_the_name(tmp_path, install_plugin, capsys,
                                                                          mixed) -> None:
    from curveplan.cli import main

    for module in ("acme_wolf", "zeta_wolf"):
        install_plugin(module, _CLASHING.format(name="wolf"))
    assert main(["plugins"]) == 0
    out, err = capsys.readouterr()
    assert out.count(" wolf ") == 2 and "acme-wolf" in out and "zeta-wolf" in out
    warning = [line for line in err.splitlines() if "'wolf'" in line]
    assert len(warning) == 1 and "acme-wolf 1.2" in warning[0] and "zeta-wolf 1.2" in warning[0]
    config = tmp_path / "run.toml"
    config.write_text(_toml(mixed, optimizer={"name": "wolf", "seed": 0}))
    assert main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert str(config) in err and "optimizer 'wolf' is provided by both" in err
    assert '[plugins] disable = ["acme_wolf"] or [plugins] disable = ["zeta_wolf"]' in err
    config.write_text(_toml(mixed, optimizer={"name": "wolf", "seed": 0}, plugins={"disable": ["zeta_wolf"]}))
    assert main(["run", str(config), "--out", str(tmp_path / "out2"), "--quiet"]) == 0
    config.write_text(_toml(mixed, optimizer={"name": "ga", "seed": 0, "iterations": 2}))
    assert main(["run", str(config), "--out", str(tmp_path / "out3"), "--quiet"]) == 0


def _toml(mixed: dict, **tables: dict) -> str:
    """*mixed* with *tables* replaced, as TOML text (scenario inline)."""
    import json

    data = {**mixed, **tables}
    lines = []
    for table, values in data.items():
        lines.append(f"[{table}]")
        lines += [f"{key} = {json.dumps(value)}" for key, value in values.items() if not isinstance(value, list)
                  or not value or not isinstance(value[0], dict)]
        for key, value in values.items():
            if isinstance(value, list) and value and isinstance(value[0], dict):
                for item in value:
                    lines.append(f"[[{table}.{key}]]")
                    lines += [f"{k} = {json.dumps(v)}" for k, v in item.items()]
    return "\n".join(lines) + "\n"


_BROKEN_CONTRIBUTIONS = {
    "invalid name": ("class Wolf(curveplan.Optimizer):\n    name = 'Big Wolf'\n", "[Wolf]", "invalid name 'Big Wolf'"),
    "not a class": ("class Wolf(curveplan.Optimizer):\n    name = 'wolf'\n    def _optimize(self, search, rng):\n"
                    "        pass\n", "[Wolf()]",
                    "expected a list of classes deriving from curveplan.Optimizer"),
    "unsupported option type": (
        "import dataclasses\nclass Wolf(curveplan.Optimizer):\n    name = 'wolf'\n"
        "    @dataclasses.dataclass(frozen=True)\n    class Options:\n        pack: dict = None\n",
        "[Wolf]", "field 'pack' of Wolf.Options has type <class 'dict'>"),
}


@pytest.mark.parametrize("case", sorted(_BROKEN_CONTRIBUTIONS))
def test_a_broken_contribution_is_one_line_naming_the_distribution(case, tmp_path, install_plugin, capsys,
                                                                  mixed) -> None:
    from curveplan.cli import main

    body, items, what = _BROKEN_CONTRIBUTIONS[case]
    code = f"import curveplan\n{body}\n@curveplan.hookimpl\ndef curveplan_register_optimizers():\n    return {items}\n"
    install_plugin("acme_broken", code)
    config = tmp_path / "run.toml"
    config.write_text(_toml(mixed, optimizer={"name": "wolf", "seed": 0}))
    assert main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"curveplan: error: {config}: optimizer.name: unknown optimizer 'wolf'")
    assert "plugin 'acme_broken' (acme-broken 1.2" in err[-1] and what in err[-1]
    assert all("Traceback" not in line for line in err)


def test_a_misspelled_hook_fails_at_startup() -> None:
    class Typo:
        @curveplan.hookimpl
        def curveplan_register_optimisers(self):  # British spelling: no such hook
            return []

    with pytest.raises(pluggy.PluginValidationError, match="unknown hook 'curveplan_register_optimisers'"):
        get_plugin_manager(autoload=False, extra=[Typo()])


def test_a_blocked_builtin_is_gone(monkeypatch) -> None:
    monkeypatch.setenv("CURVEPLAN_DISABLE_PLUGINS", "ga")
    plugins = get_plugin_manager(autoload=False)
    assert "ga" not in plugins.optimizers and "gwo" in plugins.optimizers


def test_plugins_disable_in_a_config_blocks_a_plugin(mixed) -> None:
    mixed["plugins"] = {"disable": ["gwo"]}
    with pytest.raises(curveplan.ConfigError, match="optimizer.name: unknown optimizer 'gwo'"):
        curveplan.load_config(mixed)


# A third-party plugin, installed as a real distribution with an entry point in the `curveplan` group.
_THIRD_PARTY = '''
import dataclasses
import functools
import numpy as np
import curveplan


class Straight(curveplan.Optimizer):
    """Evaluates the box centre, then stops: enough to prove the plugin is used."""

    name = "centre"
    description = "evaluates the centre of the box"

    @dataclasses.dataclass(frozen=True)
    class Options:
        repeat: int = 1

    def _optimize(self, search, rng):
        for _ in range(self.options.repeat):
            search.evaluate(((search.lower + search.upper) / 2)[None])
            search.end_iteration()


@curveplan.hookimpl
def curveplan_register_optimizers():
    return [Straight]
'''


@pytest.fixture
def third_party(install_plugin) -> pathlib.Path:
    return install_plugin("acme_centre", _THIRD_PARTY)


def test_an_entry_point_plugin_is_found_listed_and_usable(third_party, mixed) -> None:
    plugins = get_plugin_manager()
    info = {(i.kind, i.name): i for i in plugins.describe()}
    assert info["optimizer", "centre"].distribution == "acme-centre"
    assert info["optimizer", "centre"].version == "1.2"
    assert info["optimizer", "gwo"].distribution == "curveplan"
    mixed["optimizer"] = {"name": "centre", "repeat": 2, "seed": 0}
    report = curveplan.run(mixed)
    np.testing.assert_allclose(report.runs[0].result.x, [5.0, 5.0, 5.0, 5.0])
    assert report.runs[0].result.nfev == 2
    mixed["optimizer"]["repeats"] = 1
    with pytest.raises(curveplan.ConfigError, match="optimizer.repeats: unknown key; valid keys here: .*repeat"):
        curveplan.load_config(mixed)


def test_autoload_can_be_switched_off(third_party, monkeypatch) -> None:
    monkeypatch.setenv("CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD", "1")
    assert "centre" not in get_plugin_manager().optimizers


# ------------------------------------------------------------------------------------------------------------
# One test per hook (a meta-test below insists), each through a plugin registered for the test only.


def _register(**hooks) -> curveplan.manager.Plugins:
    plugin = type("TempPlugin", (), {name: staticmethod(curveplan.hookimpl(fn)) for name, fn in hooks.items()})
    return get_plugin_manager(autoload=False, extra=[plugin])


def test_hook_curveplan_register_obstacle_kinds() -> None:
    @dataclasses.dataclass(frozen=True)
    class Square(curveplan.Obstacle):
        name = "square"
        side: float = 1.0

    plugins = _register(curveplan_register_obstacle_kinds=lambda: [Square])
    table = {"bounds": [0, 5, 0, 5], "start": [0, 0], "goal": [5, 5], "obstacles": [{"kind": "square", "side": 2}]}
    scenario = curveplan.Scenario.from_table(table, plugins.obstacle_kinds)
    assert scenario.obstacles == (Square(side=2.0),)


def test_hook_curveplan_register_path_families() -> None:
    bezier = get_plugin_manager(autoload=False).path_families.get("bezier")
    Line = type("Line", (bezier,), {"name": "line"})
    assert _register(curveplan_register_path_families=lambda: [Line]).path_families.get("line") is Line


def test_hook_curveplan_register_checkers() -> None:
    analytic = get_plugin_manager(autoload=False).checkers.get("analytic")
    Other = type("Other", (analytic,), {"name": "other"})
    assert _register(curveplan_register_checkers=lambda: [Other]).checkers.get("other") is Other


def test_hook_curveplan_register_optimizers() -> None:
    gwo = get_plugin_manager(autoload=False).optimizers.get("gwo")
    Wolf = type("Wolf", (gwo,), {"name": "wolf"})
    assert _register(curveplan_register_optimizers=lambda: [Wolf]).optimizers.get("wolf") is Wolf


def test_hook_curveplan_register_constraints() -> None:
    death = get_plugin_manager(autoload=False).constraints.get("death")
    Strict = type("Strict", (death,), {"name": "strict"})
    assert _register(curveplan_register_constraints=lambda: [Strict]).constraints.get("strict") is Strict


def test_hook_curveplan_register_scenarios(mixed) -> None:
    table = {k: v for k, v in mixed["scenario"].items() if k != "name"}
    entry = curveplan.ScenarioEntry(name="acme/room", table=table, source="acme")
    plugins = _register(curveplan_register_scenarios=lambda: [entry])
    config = curveplan.load_config({"scenario": {"name": "acme/room"}, "optimizer": {"name": "ga"}}, plugins=plugins)
    assert config.scenario.name == "acme/room" and len(config.scenario.obstacles) == 3


def test_hook_curveplan_register_map_readers(tmp_path) -> None:
    from curveplan.maps import MapData, MapFileError, MapReader

    class Boxes(MapReader):  # a made-up format: one "x0 x1 y0 y1" rectangle a line
        name = "boxes"
        suffixes = (".boxes",)

        def read(self, path):
            try:
                rows = [tuple(float(v) for v in line.split()) for line in path.read_text().splitlines()]
            except ValueError as err:
                raise MapFileError(f"expected numbers: {err}") from None
            return MapData(bounds=(0.0, 10.0, 0.0, 10.0),
                           obstacles=tuple(curveplan.Rectangle(x=r[:2], y=r[2:]) for r in rows))

    plugins = _register(curveplan_register_map_readers=lambda: [Boxes])
    (tmp_path / "room.boxes").write_text("2 3 2 3\n5 6 1 9\n")
    table = {"map": "room.boxes", "start": [1, 1], "goal": [9, 9], "obstacles": [{"kind": "circle", "center": [8, 2],
                                                                                  "radius": 0.5}]}
    config = curveplan.load_config({"scenario": table, "optimizer": {"name": "ga"}}, plugins=plugins, base=tmp_path)
    assert config.scenario.bounds == (0.0, 10.0, 0.0, 10.0) and len(config.scenario.obstacles) == 3
    assert config.scenario.obstacles[1] == curveplan.Rectangle(x=(5.0, 6.0), y=(1.0, 9.0))
    (tmp_path / "room.boxes").write_text("2 3 two 3\n")
    with pytest.raises(curveplan.ConfigError, match="scenario.map: .*room.boxes: expected numbers"):
        curveplan.load_config({"scenario": table, "optimizer": {"name": "ga"}}, plugins=plugins, base=tmp_path)


def test_hook_curveplan_register_robots(tmp_path) -> None:
    from curveplan.plugin import Robot, RobotWorld

    class TwoLink(Robot):  # a made-up planar arm without scene files (docs/writing_plugins.md)
        name = "two-link"
        description = "a planar two-link arm"
        problems = ("reach",)

        @classmethod
        def world(cls, spec, prefix="scenario"):
            return RobotWorld(spec=spec, robot=cls.name, joint_names=("shoulder", "elbow"), lower=(-3.0, -3.0),
                              upper=(3.0, 3.0), start=(0.0, 0.0), goal=(1.5, -1.0), label="two-link/reach")

    plugins = _register(curveplan_register_robots=lambda: [TwoLink])
    assert "two-link" in plugins.robots.names() and "panda" in plugins.robots.names()
    config = curveplan.load_config({"scenario": {"robot": "two-link", "problem": "reach"}, "optimizer": {"name": "ga"}},
                                   plugins=plugins)
    scenario = config.scenario
    assert (scenario.name, scenario.bounds, scenario.goal) == ("two-link/reach", (-3.0, 3.0, -3.0, 3.0), (1.5, -1.0))
    assert scenario.world is not None and scenario.world.joint_names == ("shoulder", "elbow")
    assert scenario.to_dict() == {"name": "two-link/reach", "robot": "two-link", "problem": "reach"}
    with pytest.raises(curveplan.ConfigError, match=r"scenario\.robot: unknown robot 'two-lnk'; did you mean "
                       r"'two-link'\?.*'panda'.*or a robot file ending in \.urdf"):
        curveplan.load_config({"scenario": {"robot": "two-lnk"}, "optimizer": {"name": "ga"}}, plugins=plugins)
    with pytest.raises(curveplan.ConfigError, match=r"scenario\.problem: robot 'two-link' has no built-in problem "
                       r"'grasp'; known: reach"):
        curveplan.load_config({"scenario": {"robot": "two-link", "problem": "grasp"}, "optimizer": {"name": "ga"}},
                              plugins=plugins)


_COMMAND = '''
import curveplan
from curveplan import Command


def _add(parser):
    parser.add_argument("--who", default="world")


def _run(args):
    if args.who == "nobody":
        raise curveplan.ConfigError("--who", "nobody is not allowed")
    print(f"hello {args.who}")
    return 0


@curveplan.hookimpl
def curveplan_register_commands():
    return [Command("hello", "say hello", _add, _run)]
'''


def test_hook_curveplan_register_commands(install_plugin, capsys) -> None:
    from curveplan.cli import main

    install_plugin("acme_hello", _COMMAND)
    try:
        assert main(["hello", "--who", "plugins"]) == 0
        assert capsys.readouterr().out == "hello plugins\n"
        assert main(["hello", "--who", "nobody"]) == 2
        assert capsys.readouterr().err == "curveplan: error: --who: nobody is not allowed\n"
    finally:
        sys.modules.pop("acme_hello", None)


@pytest.mark.parametrize("hook", HOOKS)
def test_every_hook_has_a_test_and_a_documented_signature(hook: str) -> None:
    assert f"test_hook_{hook}" in globals()
    args = ", ".join(inspect.signature(getattr(hookspecs, hook)).parameters)
    assert f"{hook}({args})" in (ROOT / "docs" / "writing_plugins.md").read_text()
    assert getattr(hookspecs, hook).__doc__.strip()


def test_hookimpl_is_exported_for_plugin_authors() -> None:
    assert curveplan.hookimpl is hookspecs.hookimpl
    assert textwrap.dedent(hookspecs.__doc__).count("[project.entry-points.curveplan]") == 1


# ------------------------------------------------------------------------------------------------------------
# Broken plugins: reported in one line, skipped; everything that does not need them keeps working.

_BROKEN = {
    "import": ("import acme_missing_dependency\n", "ModuleNotFoundError: No module named 'acme_missing_dependency'"),
    "raising hook": ('''
import curveplan

@curveplan.hookimpl
def curveplan_register_optimizers():
    raise RuntimeError("out of coffee")
''', "curveplan_register_optimizers: RuntimeError: out of coffee"),
    "not a list": ('''
import curveplan

@curveplan.hookimpl
def curveplan_register_optimizers():
    return "centre"
''', "curveplan_register_optimizers: TypeError: expected a list of contributions, got str"),
    "unknown hook": ('''
import curveplan

@curveplan.hookimpl
def curveplan_register_optimisers():
    return []
''', "PluginValidationError: unknown hook 'curveplan_register_optimisers'"),
}


@pytest.mark.parametrize("case", sorted(_BROKEN))
def test_a_broken_plugin_is_reported_once_and_skipped(case, install_plugin, caplog, mixed) -> None:
    code, error = _BROKEN[case]
    install_plugin("acme_broken", code)
    try:
        plugins = get_plugin_manager()
    finally:
        sys.modules.pop("acme_broken", None)
    [broken] = plugins.broken
    assert (broken.plugin, broken.distribution, broken.version, broken.entry_point) == (
        "acme_broken", "acme-broken", "1.2", "acme_broken")
    assert broken.error == error
    [record] = [r for r in caplog.records if r.name == "curveplan"]
    assert record.getMessage() == f"{broken}; skipped" and "\n" not in record.getMessage()
    assert plugins.pm.get_plugin("acme_broken") is None and "gwo" in plugins.optimizers
    assert curveplan.load_config(mixed, plugins=plugins).optimizers[0].name == "gwo"
    with pytest.raises(curveplan.UnknownPluginError) as err:
        plugins.optimizers.get("centre")
    assert str(err.value).endswith(f"; note: {broken}")


def test_a_raising_hook_drops_all_of_that_plugins_contributions(install_plugin) -> None:
    code = _THIRD_PARTY + '''

@curveplan.hookimpl
def curveplan_register_constraints():
    raise ValueError("half-finished")
'''
    install_plugin("acme_half", code)
    try:
        plugins = get_plugin_manager()
    finally:
        sys.modules.pop("acme_half", None)
    assert [b.plugin for b in plugins.broken] == ["acme_half"]
    assert "centre" not in plugins.optimizers


def _console(tmp_path: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    """The console script in a fresh process that finds the distributions installed in *tmp_path*."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    env.pop("CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD", None)
    env.pop("CURVEPLAN_TRACE_PLUGINS", None)
    return subprocess.run([sys.executable, "-m", "curveplan.cli", *args], capture_output=True, text=True, env=env,
                          cwd=tmp_path)


def test_the_console_script_keeps_working_beside_a_broken_plugin(tmp_path, install_plugin) -> None:
    install_plugin("acme_broken", _BROKEN["import"][0])
    warning = ("curveplan: warning: plugin 'acme_broken' (acme-broken 1.2, entry point acme_broken) failed to "
               "load: ModuleNotFoundError: No module named 'acme_missing_dependency'; skipped\n")

    done = _console(tmp_path, "--version")
    assert (done.returncode, done.stderr) == (0, "") and done.stdout.startswith("curveplan ")
    done = _console(tmp_path, "--help")
    assert (done.returncode, done.stderr) == (0, warning) and "paper" in done.stdout
    done = _console(tmp_path, "plugins")
    assert (done.returncode, done.stderr) == (0, warning)
    assert "broken plugin" in done.stdout and "gwo" in done.stdout
    done = _console(tmp_path, "plugins", "--json")
    listing = json.loads(done.stdout)
    assert [b["plugin"] for b in listing["broken"]] == ["acme_broken"] and listing["plugins"]
    done = _console(tmp_path, "evaluate", str(ROOT / "examples" / "five-obstacles.toml"), "--params", "1,2,3,4")
    assert (done.returncode, done.stderr) == (0, warning)

    config = tmp_path / "acme.toml"
    config.write_text('[scenario]\nname = "demo/slalom"\n[optimizer]\nname = "x"\n')
    done = _console(tmp_path, "run", str(config))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    first, error = done.stderr.splitlines()
    assert first + "\n" == warning
    assert error.startswith(f"curveplan: error: {config}: optimizer.name: unknown optimizer 'x'")
    assert error.endswith("note: plugin 'acme_broken' (acme-broken 1.2, entry point acme_broken) failed to load: "
                          "ModuleNotFoundError: No module named 'acme_missing_dependency'")


def test_tracing_prints_every_hook_call(monkeypatch, capsys) -> None:
    monkeypatch.setenv("CURVEPLAN_TRACE_PLUGINS", "1")
    get_plugin_manager(autoload=False)
    err = capsys.readouterr().err
    for hook in HOOKS:
        assert f"{hook} [hook]" in err and f"finish {hook} -->" in err
    # ga, gwo, hybrid, de, cma, random, ompl_planner
    assert err.count("curveplan_register_optimizers [hook]") == 7


def test_a_hookwrapper_sees_every_registration_call() -> None:
    seen = []

    class Wrapper:
        @curveplan.hookimpl(wrapper=True)
        def curveplan_register_optimizers(self):
            result = yield
            seen.append(result)
            return result

    plugins = get_plugin_manager(autoload=False, extra=[Wrapper()])
    assert len(seen) == 7 and "gwo" in plugins.optimizers  # one call per built-in optimizer module


def test_a_misspelt_name_in_plugins_disable_is_one_warning_line(mixed, caplog) -> None:
    mixed["plugins"] = {"disable": ["gwoo"]}
    with caplog.at_level("WARNING", logger="curveplan"):
        config = curveplan.load_config(mixed)
    assert "gwo" in config.plugins.optimizers  # not an error: a shared config may name a plugin not installed
    (record,) = [r for r in caplog.records if "disable" in r.getMessage()]
    message = record.getMessage()
    assert message.startswith("<dict>: plugins.disable: no installed plugin is named 'gwoo'")
    assert "did you mean 'gwo'?" in message and "Known plugins: " in message and "'ga'" not in message
    assert "\n" not in message and ", gwo, " in message
    caplog.clear()
    mixed["plugins"] = {"disable": ["ga"]}
    with caplog.at_level("WARNING", logger="curveplan"):
        curveplan.load_config(mixed)
    assert not caplog.records  # a name that exists (and is now blocked) is no mistake


def test_a_plugin_that_prints_while_loading_leaves_plugins_json_valid(install_plugin, capsys) -> None:
    install_plugin("chatty_curveplan", "import curveplan\nprint('hello from import')\n"
                   "@curveplan.hookimpl\ndef curveplan_register_scenarios():\n    print('hello from a hook')\n"
                   "    return []\n")
    from curveplan.cli import main

    assert main(["plugins", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["plugins"]
    assert "hello from import" in captured.err and "hello from a hook" in captured.err
