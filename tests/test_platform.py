"""The platform around the engine: start-up cost, broken plugins, tracing, output conventions."""

from __future__ import annotations

import importlib.metadata
import json
import os
import pathlib
import subprocess
import sys
import textwrap
import time
import types

import numpy as np
import pluggy
import pytest
from scipy.integrate import simpson

import curveplan
from curveplan import cli, manager, stamps
from curveplan import config as config_module
from curveplan.cli import main
from curveplan.manager import get_plugin_manager
from curveplan.path_family import simpson_weights

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "five-obstacles.toml"
run_module = importlib.import_module("curveplan.run")  # curveplan.run is the function
builder_module = importlib.import_module("curveplan.problem_builder")  # the problem cache


@pytest.mark.parametrize("n", [*range(2, 24), 699, 700])
def test_simpson_weights_are_scipys_rule(n) -> None:
    t = np.linspace(0.0, 1.0, n)
    np.testing.assert_allclose(simpson_weights(t), simpson(np.eye(n), x=t, axis=-1), rtol=1e-12, atol=1e-15)
    y = np.sin(3.0 * t) + t**2
    assert y @ simpson_weights(t) == pytest.approx(simpson(y, x=t), rel=1e-12)


_HEAVY = ("matplotlib", "shapely", "fcl", "trimesh", "scipy.integrate", "scipy.optimize", "scipy.interpolate",
          "scipy.spatial", "scipy.special")


def test_registering_the_plugins_imports_no_heavy_module() -> None:
    """matplotlib, shapely, python-fcl, trimesh and the big scipy modules are imported when used, not when
    ``import curveplan`` runs or the built-in plugins register (checked in a fresh interpreter; installed
    third-party plugins are left out: what they import is theirs)."""
    code = ("import sys, curveplan; curveplan.get_plugin_manager(autoload=False); "
            f"print(sorted(m for m in sys.modules if m.startswith({_HEAVY!r})))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


# ------------------------------------------------------------------------------------------------------------
# Fixed cost: work done once, not per command or per call


def test_version_does_not_build_the_plugin_manager(monkeypatch, capsys) -> None:
    def refuse(**kwargs):
        raise AssertionError("--version built a plugin manager")

    monkeypatch.setattr(cli, "get_plugin_manager", refuse)
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"curveplan {curveplan.__version__}\n"


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_run_builds_one_plugin_manager(monkeypatch, tmp_path) -> None:
    built = []

    def counting(**kwargs):
        built.append(kwargs)
        return get_plugin_manager(**kwargs)

    monkeypatch.setattr(cli, "get_plugin_manager", counting)
    monkeypatch.setattr(config_module, "get_plugin_manager", counting)
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet"]) == 0
    assert len(built) == 1


def test_a_config_builds_its_problem_once(monkeypatch) -> None:
    """run() and evaluate() on one config, loaded or given again as plain data, reuse its problem (cached by
    the resolved config's JSON), with the same results as the first build; another process (an empty cache)
    builds it anew."""
    config = curveplan.load_config({"scenario": {"name": "paper/triangle"}, "checker": {"test": "samples"},
                                    "optimizer": [{"name": "ga", "seed": 3}, {"name": "gwo", "seed": 3}]})
    monkeypatch.setattr(builder_module, "_PROBLEMS", {})
    built = []
    build = builder_module.build_problem
    monkeypatch.setattr(builder_module, "build_problem", lambda c: built.append(c) or build(c))
    fresh = curveplan.run(config.resolved)
    first, second = curveplan.run(config), curveplan.run(config)
    ev = curveplan.evaluate(config, [1.3488, 0.9339, 3.5406, 0.8569])
    assert len(built) == 1 and first.problem is second.problem is fresh.problem

    def rows(report):
        return [run_module.timeless(row) for row in report.to_dict()["runs"]]

    assert rows(first) == rows(second) == rows(fresh)
    assert ev.row(0) == fresh.problem.assess([1.3488, 0.9339, 3.5406, 0.8569]).row(0)
    monkeypatch.setattr(builder_module, "_PROBLEMS", {})
    again = curveplan.run(config.resolved)
    assert len(built) == 2 and rows(again) == rows(fresh)


def test_versions_are_looked_up_once_per_process(monkeypatch) -> None:
    config = curveplan.load_config(EXAMPLE)
    first = run_module.versions(config)
    monkeypatch.setattr(importlib.metadata, "version", lambda name: pytest.fail(f"looked up {name} again"))
    assert run_module.versions(config) == first
    assert first["numpy"] == np.__version__ and first["curveplan"] == curveplan.__version__


# ------------------------------------------------------------------------------------------------------------
# Output conventions


def test_a_closed_pipe_ends_quietly() -> None:
    """The reader goes away before anything is written (``curveplan plugins | head -0``)."""
    proc = subprocess.Popen([sys.executable, "-m", "curveplan.cli", "plugins"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait() == cli.EXIT_BROKEN_PIPE and err == ""


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_verbose_and_quiet(tmp_path, capsys) -> None:
    assert main(["-v", "run", str(EXAMPLE), "--out", str(tmp_path / "a")]) == 0
    out, err = capsys.readouterr()
    assert "ga " in out and err == f"curveplan: debug: running 2 optimizer(s) of {EXAMPLE}\n"
    assert main(["-q", "run", str(EXAMPLE), "--out", str(tmp_path / "b")]) == 0
    assert capsys.readouterr() == ("", "")
    assert main(["evaluate", str(EXAMPLE), "--params", "1,2,3,4"]) == 0  # the default level again
    assert capsys.readouterr().err == ""


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_a_previous_result_is_replaced_only_with_force(tmp_path, capsys) -> None:
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet"]) == 0
    before = (tmp_path / "result.json").read_text()
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet", "--seed", "5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("curveplan: error: --out: ") and "--force" in err and err.count("\n") == 1
    assert (tmp_path / "result.json").read_text() == before
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet", "--seed", "5", "--force"]) == 0
    assert json.loads((tmp_path / "result.json").read_text())["runs"][0]["seed"] == 5


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_labels_name_the_runs(mixed, tmp_path, capsys) -> None:
    mixed["optimizer"] = [{"name": "gwo", "label": "wolves", "seed": 1}, {"name": "gwo", "seed": 2}]
    report = curveplan.run(mixed)
    assert [r["label"] for r in report.to_dict()["runs"]] == ["wolves", "gwo"]
    assert [o["label"] for o in report.config["optimizer"]] == ["wolves", "gwo"]
    mixed["optimizer"][1]["label"] = "wolves"
    with pytest.raises(curveplan.ConfigError, match=r"optimizer\[1\]\.label: 'wolves' already names optimizer\[0\]"):
        curveplan.load_config(mixed)
    mixed["optimizer"] = [{"name": "gwo"}, {"name": "gwo"}]
    with pytest.raises(curveplan.ConfigError, match=r"optimizer\[1\]\.label: 'gwo' already names"):
        curveplan.load_config(mixed)
    config = tmp_path / "labels.toml"
    config.write_text('[scenario]\nname = "demo/slalom"\n[[optimizer]]\nname = "ga"\nlabel = "binary GA"\n'
                      'seed = 0\n')
    assert main(["run", str(config), "--out", str(tmp_path / "out")]) == 0
    assert "  binary GA " in capsys.readouterr().out


def test_result_json_has_a_schema_version_and_every_default_used(mixed) -> None:
    mixed["checker"] = {"backend": "shapely"}
    report = curveplan.run(mixed)
    data = report.to_dict()
    assert data["schema_version"] == 3 == run_module.SCHEMA_VERSION
    extent = float(np.hypot(10.0, 10.0))  # the diagonal of MIXED's bounds
    assert data["config"]["checker"]["tolerance"] == pytest.approx(1e-4 * extent)
    assert data["config"]["objective"]["verification_tolerance"] == pytest.approx(1e-6 * extent)
    assert report.problem.tolerance == data["config"]["objective"]["verification_tolerance"]
    [optimizer] = data["config"]["optimizer"]
    assert optimizer["evaluations"] == 10 * (5 + 1) and optimizer["label"] == "gwo"
    again = curveplan.run(data["config"]).to_dict()
    assert again["runs"][0]["iteration_history"] == data["runs"][0]["iteration_history"]
    assert again["config"] == data["config"]


def test_versions_name_the_fcl_checkers_libraries_when_it_is_used(mixed) -> None:
    pytest.importorskip("fcl")
    assert "python-fcl" not in run_module.versions(curveplan.load_config(mixed))
    mixed["checker"] = {"backend": "fcl"}
    used = run_module.versions(curveplan.load_config(mixed))
    assert used["python-fcl"] == importlib.metadata.version("python-fcl")
    assert used["trimesh"] == importlib.metadata.version("trimesh")


def test_ga_elitism_above_the_population_is_a_config_error(rejects) -> None:
    rejects('[scenario]\nname = "demo/slalom"\n[optimizer]\nname = "ga"\npopulation = 4\nelitism = 5\n',
            "optimizer.elitism: expected at most the population (4), got 5")


def test_the_readme_evaluate_example_is_a_feasible_route(monkeypatch) -> None:
    readme = (ROOT / "README.md").read_text()
    call = next(line for line in readme.splitlines() if line.startswith("ev = curveplan.evaluate("))
    params = json.loads(call[call.index("[["):call.index("]]") + 2])
    monkeypatch.chdir(ROOT)  # the example's path is relative to the repository
    ev = curveplan.evaluate("examples/five-obstacles.toml", params)
    assert ev.feasible.all() and ev.verified.all() and (ev.clearance > 0).all()


# ------------------------------------------------------------------------------------------------------------
# A plugin manager's build: what it keeps from one build to the next, and that it still sees every change


_PLUGIN = """
import curveplan
from curveplan import ScenarioEntry


@curveplan.hookimpl
def curveplan_register_scenarios():
    return [ScenarioEntry(name="{name}/spot", table={{}})]
"""


def _past(path: pathlib.Path, seconds_ago: float) -> None:
    """Set *path*'s modification time *seconds_ago* into the past (a folder changed long before a read)."""
    stamp = time.time() - seconds_ago
    os.utime(path, (stamp, stamp))


@pytest.fixture
def metadata_reads(monkeypatch) -> list[int]:
    """How often the installed distributions are read (``importlib.metadata.entry_points`` goes through
    ``importlib.metadata.distributions``): one item per read."""
    reads: list[int] = []
    real = importlib.metadata.distributions

    def counting(**kwargs):
        reads.append(1)
        return real(**kwargs)

    monkeypatch.setattr(importlib.metadata, "distributions", counting)
    return reads


def test_entry_points_are_read_again_only_when_a_folder_changes(install_plugin, metadata_reads,
                                                                 monkeypatch) -> None:
    monkeypatch.setattr(stamps, "SETTLED_NS", 0)  # the folders' times are set below, not left to the clock
    # importing the plugin would write its __pycache__ into the folder, a change of the folder like an install
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    folder = install_plugin("acme_one", _PLUGIN.format(name="one"))
    _past(folder, 100)
    assert "one/spot" in get_plugin_manager().scenarios
    assert len(metadata_reads) == 1  # once per build, not once for the names and again for the plugins
    assert "one/spot" in get_plugin_manager().scenarios
    assert len(metadata_reads) == 1  # nothing changed: nothing read
    install_plugin("acme_two", _PLUGIN.format(name="two"))  # a new .dist-info folder in the same folder
    _past(folder, 50)
    plugins = get_plugin_manager()
    assert {"one/spot", "two/spot"} <= set(plugins.scenarios.names())
    assert plugins.distribution("acme_two") == ("acme-two", "1.2")
    assert len(metadata_reads) == 2


def test_a_read_is_kept_only_when_what_it_read_had_settled() -> None:
    """The rule both caches keyed by modification times use (the entry points', the built-in scenarios')."""
    from curveplan.plugin import settled

    started = time.time_ns()
    assert stamps.settled(None, started) and stamps.settled(started - stamps.SETTLED_NS - 1, started)
    assert not stamps.settled(started - stamps.SETTLED_NS, started) and not stamps.settled(started, started)
    assert settled is stamps.settled  # the plugins' name for it


def test_a_read_while_a_folder_just_changed_is_not_kept(install_plugin, metadata_reads) -> None:
    """A folder changed within a time stamp's tick of the read could be changed again unseen: such a read
    is used once (tmp_path was changed just now, by the install)."""
    install_plugin("acme_new", _PLUGIN.format(name="new"))
    for _ in range(2):
        assert "new/spot" in get_plugin_manager().scenarios
    assert len(metadata_reads) == 2


def test_a_monkeypatched_entry_point_is_seen_after_a_first_build(monkeypatch) -> None:
    get_plugin_manager()
    module = types.ModuleType("acme_patched")
    exec(_PLUGIN.format(name="patched"), module.__dict__)  # noqa: S102 - the test's own plugin source
    monkeypatch.setitem(sys.modules, "acme_patched", module)
    entry_point = importlib.metadata.EntryPoint("acme_patched", "acme_patched", "curveplan")
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda **kwargs: [entry_point])
    monkeypatch.delenv("CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    assert "patched/spot" in get_plugin_manager().scenarios
    monkeypatch.setenv("CURVEPLAN_DISABLE_PLUGINS", "acme_patched")
    assert "patched/spot" not in get_plugin_manager().scenarios


def test_a_changed_scenario_file_is_read_again(tmp_path, monkeypatch) -> None:
    import tomllib

    import curveplan_builtins.scenarios as shipped

    monkeypatch.setattr(shipped, "files", lambda name: tmp_path)
    data = tmp_path / "mine.toml"
    data.write_text('[[scenario]]\nname = "mine/first"\nbounds = [0, 1, 0, 1]\n')
    _past(data, 100)
    first = get_plugin_manager().scenarios
    parses: list[str] = []
    real = tomllib.loads
    monkeypatch.setattr(tomllib, "loads", lambda text: parses.append(text) or real(text))
    second = get_plugin_manager().scenarios
    assert _mine(first) == _mine(second) == ["mine/first"] and parses == []  # kept from the first build
    first.get("mine/first").table["bounds"].append(2)  # one manager's entries are its own
    assert second.get("mine/first").table == {"bounds": [0, 1, 0, 1]}
    data.write_text('[[scenario]]\nname = "mine/other"\nbounds = [0, 2, 0, 2]\n')  # the same size
    _past(data, 50)
    assert _mine(get_plugin_manager().scenarios) == ["mine/other"] and len(parses) == 1


def _mine(scenarios) -> list[str]:
    return [name for name in scenarios.names() if name.startswith("mine/")]


def _hooky() -> types.ModuleType:
    """A module with hooks of every form pluggy reads, and names that are not hooks."""
    module = types.ModuleType("hooky")
    exec(textwrap.dedent("""
        import curveplan, os

        @curveplan.hookimpl(tryfirst=True)
        def curveplan_register_checkers():
            return []

        def curveplan_register_robots():  # not marked
            return []

        @curveplan.hookimpl
        def __dunder__():
            return []

        static = staticmethod(curveplan.hookimpl(lambda: []))
        marked_int = 3
        class Klass:
            curveplan_impl = {}
    """), module.__dict__)  # noqa: S102 - the test's own source
    module.__dict__["wrong_marker"] = lambda: []
    module.__dict__["wrong_marker"].curveplan_impl = "not a dict"
    return module


def test_module_hooks_are_found_as_pluggy_finds_them() -> None:
    """The manager's shortcut for module plugins answers as pluggy's own ``parse_hookimpl_opts`` does, for
    every name of every module curveplan and its built-ins are made of, and of a module of odd names."""
    ours, pluggys = manager._PluginManager("curveplan"), pluggy.PluginManager("curveplan")
    modules = [m for name, m in sorted(sys.modules.items()) if name.split(".")[0] in ("curveplan",
                                                                                      "curveplan_builtins")]
    found = []
    for module in [*modules, _hooky()]:
        for name in dir(module):
            expected = pluggys.parse_hookimpl_opts(module, name)
            assert ours.parse_hookimpl_opts(module, name) == expected, (module.__name__, name)
            found += [f"{module.__name__}.{name}"] if expected is not None else []
    assert {"hooky.curveplan_register_checkers", "hooky.__dunder__", "hooky.static"} <= set(found)
    assert "curveplan_builtins.optimizers.gwo.curveplan_register_optimizers" in found
