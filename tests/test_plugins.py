"""The plugin architecture: registration, lookup errors, third-party plugins, and the rules core/ keeps."""

from __future__ import annotations

import ast
import dataclasses
import importlib.metadata
import inspect
import json
import os
import pathlib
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


# ------------------------------------------------------------------------------------------------------------
# Rules of the code base


def test_core_never_imports_a_plugin_module() -> None:
    for path in _python_files("core"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")]
            for name in names:
                assert not name.startswith("curveplan_builtins"), f"{path}: imports {name}"


_ALLOWED_NP_RANDOM = {"default_rng", "Generator", "SeedSequence", "PCG64", "BitGenerator"}


def test_no_global_random_state_anywhere() -> None:
    for path in _python_files("core") + _python_files("plugins"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert "random" not in mods, f"{path}: imports the random module"
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute):
                if node.value.attr == "random" and node.attr not in _ALLOWED_NP_RANDOM:
                    pytest.fail(f"{path}:{node.lineno}: uses np.random.{node.attr} (global state)")


def test_no_eval_or_exec_on_anything() -> None:
    for path in _python_files("core") + _python_files("plugins"):
        for node in ast.walk(ast.parse(path.read_text())):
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


def _private_imports(tree: ast.AST) -> list[str]:
    """Names imported from curveplan or curveplan_builtins modules that the module does not export (its
    ``__all__``), and imports of private modules."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and node.module.split(".")[0] in (
                "curveplan", "curveplan_builtins"):
            module = importlib.import_module(node.module)
            public = set(getattr(module, "__all__", ()))
            found += [f"{node.module}.{a.name}" for a in node.names if a.name not in public]
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("curveplan") and "._" in a.name]
    return found


def test_builtins_use_only_the_public_api() -> None:
    """Every name a built-in imports from curveplan, or from another built-in, is in that module's
    ``__all__``: the built-ins could be a third party's plugin."""
    for path in _python_files("plugins"):
        assert _private_imports(ast.parse(path.read_text())) == [], path


def test_the_public_api_rule_catches_private_imports() -> None:
    tree = ast.parse("from curveplan.options import _plain\nfrom curveplan import hookimpl, _secret\n"
                     "from curveplan_builtins.optimizers.gwo import rank_leaders\nimport curveplan._x\n")
    assert _private_imports(tree) == ["curveplan.options._plain", "curveplan._secret", "curveplan._x"]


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


def test_two_providers_of_one_name_are_an_error_naming_both() -> None:
    with pytest.raises(curveplan.DuplicatePluginError) as err:
        get_plugin_manager(autoload=False, extra=[_DuplicateGWO()])
    assert "optimizer 'gwo' is provided by both gwo and" in str(err.value)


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


def _install(tmp_path: pathlib.Path, monkeypatch, module: str, code: str) -> None:
    """Install *code* as module *module* of a distribution with an entry point in the curveplan group."""
    (tmp_path / f"{module}.py").write_text(code)
    info = tmp_path / f"{module}-1.2.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module.replace('_', '-')}\nVersion: 1.2\n")
    (info / "entry_points.txt").write_text(f"[curveplan]\n{module} = {module}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD", raising=False)


@pytest.fixture
def third_party(tmp_path, monkeypatch) -> pathlib.Path:
    _install(tmp_path, monkeypatch, "acme_centre", _THIRD_PARTY)
    yield tmp_path
    sys.modules.pop("acme_centre", None)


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


def test_hook_curveplan_register_commands(tmp_path, monkeypatch, capsys) -> None:
    from curveplan.cli import main

    _install(tmp_path, monkeypatch, "acme_hello", _COMMAND)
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
def test_a_broken_plugin_is_reported_once_and_skipped(case, tmp_path, monkeypatch, caplog, mixed) -> None:
    code, error = _BROKEN[case]
    _install(tmp_path, monkeypatch, "acme_broken", code)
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


def test_a_raising_hook_drops_all_of_that_plugins_contributions(tmp_path, monkeypatch) -> None:
    code = _THIRD_PARTY + '''

@curveplan.hookimpl
def curveplan_register_constraints():
    raise ValueError("half-finished")
'''
    _install(tmp_path, monkeypatch, "acme_half", code)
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


def test_the_console_script_keeps_working_beside_a_broken_plugin(tmp_path, monkeypatch) -> None:
    _install(tmp_path, monkeypatch, "acme_broken", _BROKEN["import"][0])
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
    assert err.count("curveplan_register_optimizers [hook]") == 6  # ga, gwo, hybrid, de, cma, random


def test_a_hookwrapper_sees_every_registration_call() -> None:
    seen = []

    class Wrapper:
        @curveplan.hookimpl(wrapper=True)
        def curveplan_register_optimizers(self):
            result = yield
            seen.append(result)
            return result

    plugins = get_plugin_manager(autoload=False, extra=[Wrapper()])
    assert len(seen) == 6 and "gwo" in plugins.optimizers  # one call per built-in optimizer module
