"""The command line and the Python API end to end, and every kind of bad input."""

from __future__ import annotations

import contextlib
import copy
import io
import json
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import unrender

import curveplan
from curveplan.cli import main
from curveplan.run import TIME_FIELDS, timeless

#: This module on one worker (xdist group): its module fixtures, the example's runs, are computed once.
pytestmark = pytest.mark.xdist_group("cli")

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "five-obstacles.toml"


def _without_timings(data: dict) -> dict:
    """A copy of a result.json's data without the runs' wall times (the fixtures' data is shared)."""
    data = copy.deepcopy(data)
    data["runs"] = [timeless(run) for run in data["runs"]]
    return data


def _cli(argv: list[str]) -> tuple[int, str, str]:
    """``curveplan`` with *argv* in this process: its exit status, standard output and standard error."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


# The full five-obstacles example (GA and GWO, 20 x 25, 700 samples, the continuous test, two PNGs) costs a few
# seconds a run: each run below is made once per module and shared by the tests that read it.


@pytest.fixture(scope="module")
def example_run(tmp_path_factory) -> tuple[int, str, str, pathlib.Path]:
    """``curveplan run examples/five-obstacles.toml --out FOLDER``: status, stdout, stderr and the folder."""
    folder = tmp_path_factory.mktemp("example")
    return (*_cli(["run", str(EXAMPLE), "--out", str(folder)]), folder)


@pytest.fixture(scope="module")
def quiet_seed7_run(tmp_path_factory) -> tuple[int, str, str, pathlib.Path]:
    """The same with ``--quiet --seed 7``, its figures unrendered (its tests read result.json and stdout)."""
    folder = tmp_path_factory.mktemp("quiet")
    with pytest.MonkeyPatch.context() as patch:
        unrender(patch)
        return (*_cli(["run", str(EXAMPLE), "--out", str(folder), "--quiet", "--seed", "7"]), folder)


@pytest.fixture(scope="module")
def example_report() -> curveplan.Report:
    """``curveplan.run(EXAMPLE)``: the Python API's report of the example."""
    return curveplan.run(EXAMPLE)


def test_run_example_end_to_end(example_run) -> None:
    status, out, _, folder = example_run
    assert status == 0
    assert "ga " in out and "gwo " in out and "feasible yes" in out
    assert out.count(", search ") == 2 and " s in all: loading the config " in out
    data = json.loads((folder / "result.json").read_text())
    assert set(data) == {"schema_version", "config", "versions", "runs"} and data["schema_version"] == 3
    assert [r["optimizer"] for r in data["runs"]] == [r["label"] for r in data["runs"]] == ["ga", "gwo"]
    for run in data["runs"]:
        assert {"scenario", "family", "optimizer", "params", "control_points", "length", "fitness", "feasible",
                "evaluations", "seed", "first_feasible_iteration", "first_feasible_evaluation", "iteration_history",
                "evaluation_history", *TIME_FIELDS} <= set(run)
        assert run["seconds"] == pytest.approx(sum(run[k] for k in TIME_FIELDS[1:]), rel=1e-9)
        assert run["feasible"] and run["fitness"] == pytest.approx(1 / run["length"])
        assert run["verified"] is True and run["clearance"] > 0 and run["best_verified"] is None
        assert len(run["iteration_history"]) == 26 and run["evaluations"] <= 20 * 26
        assert run["evaluation_history"][-1][0] == run["evaluations"]
        assert np.asarray(run["control_points"]).shape == (4, 2)
    assert data["versions"]["curveplan"] == curveplan.__version__
    for name in ("path.png", "convergence.png"):
        assert (folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_same_config_and_seed_give_the_same_result_json(quiet_seed7_run, tmp_path) -> None:
    assert quiet_seed7_run[0] == 0
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet", "--seed", "7"]) == 0
    a, b = (_without_timings(json.loads((folder / "result.json").read_text()))
            for folder in (quiet_seed7_run[3], tmp_path))
    assert a == b
    assert all(r["seed"] == 7 for r in a["runs"])


def test_the_resolved_config_reproduces_the_run(example_report) -> None:
    again = curveplan.run(example_report.config)
    assert _without_timings(example_report.to_dict()) == _without_timings(again.to_dict())


def test_a_missing_seed_is_drawn_and_recorded(mixed) -> None:
    del mixed["optimizer"]["seed"]
    report = curveplan.run(mixed)
    seed = report.runs[0].seed
    assert report.config["optimizer"][0]["seed"] == seed
    mixed["optimizer"]["seed"] = seed
    assert curveplan.run(mixed).runs[0].result.history == report.runs[0].result.history


def test_result_to_dict_is_what_result_json_holds(example_run, example_report) -> None:
    assert example_run[0] == 0
    written = _without_timings(json.loads((example_run[3] / "result.json").read_text()))
    assert written == _without_timings(json.loads(json.dumps(example_report.to_dict())))


def test_quiet_is_silent(quiet_seed7_run) -> None:
    status, out, err, _ = quiet_seed7_run
    assert (status, out, err) == (0, "", "")


def test_evaluate_prints_the_fitness_of_given_params(capsys) -> None:
    assert main(["evaluate", str(EXAMPLE), "--params", "0.8,1.3,5.8,3.8"]) == 0
    got = json.loads(capsys.readouterr().out)
    problem = curveplan.build_problem(EXAMPLE)
    ev = problem.evaluate([0.8, 1.3, 5.8, 3.8])
    assert got["length"] == pytest.approx(ev.length[0]) and got["feasible"] == bool(ev.feasible[0])
    assert len(got["per_obstacle"]) == 5


WALL = {
    "scenario": {"name": "test/wall", "bounds": [0, 10, 0, 10], "start": [0, 5], "goal": [10, 5],
                 "obstacles": [{"kind": "rectangle", "x": [4.9, 5.1], "y": [2, 8]}]},
    "path": {"samples": 4},  # t = 0, 1/3, 2/3, 1: a straight route's samples jump over the wall
    "checker": {"test": "samples"},
    "optimizer": {"name": "gwo", "population": 20, "iterations": 25, "seed": 0},
}


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_a_route_that_tunnels_between_samples_is_reported(tmp_path, capsys) -> None:
    config = tmp_path / "wall.toml"
    config.write_text('''
[scenario]
name = "test/wall"
bounds = [0, 10, 0, 10]
start = [0, 5]
goal = [10, 5]
[[scenario.obstacles]]
kind = "rectangle"
x = [4.9, 5.1]
y = [2, 8]
[path]
samples = 4
[checker]
test = "samples"
[optimizer]
name = "gwo"
seed = 0
''')
    assert main(["run", str(config), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "verified no" in out and "failed verification" in out
    run = json.loads((tmp_path / "out" / "result.json").read_text())["runs"][0]
    assert run["feasible"] and run["verified"] is False and run["clearance"] == 0.0
    problem = curveplan.build_problem(WALL)
    fallback = run["best_verified"]
    if fallback is None:
        assert "none of the routes it evaluated passes verification" in out
    else:
        assert problem.verify(fallback["params"])[0][0] and fallback["fitness"] < run["fitness"]
        assert "best verified route seen" in out


def test_in_continuous_mode_every_feasible_route_is_verified(tmp_path, capsys) -> None:
    """The same wall and 4 samples, continuous test: the route found goes around the wall, is verified, and
    no fallback is computed."""
    wall = {**WALL, "scenario": {**WALL["scenario"], "bounds": [-1, 11, 0, 10]}, "checker": {"test": "continuous"}}
    report = curveplan.run(wall)
    row = report.runs[0].to_dict()
    assert row["test"] == "continuous" and report.config["checker"]["test"] == "continuous"
    assert row["feasible"] and row["continuous_feasible"] and row["verified"] and row["best_verified"] is None
    assert row["samples_feasible"]  # passing the continuous test implies passing the samples test


def test_python_evaluate_takes_one_vector_or_a_population() -> None:
    one = curveplan.evaluate(EXAMPLE, [1, 2, 3, 4])
    many = curveplan.evaluate(EXAMPLE, [[1, 2, 3, 4], [0.8, 1.3, 5.8, 3.8]])
    assert one.length.shape == (1,) and many.fitness.shape == (2,) and many.per_obstacle.shape == (2, 5)
    assert many.length[0] == pytest.approx(one.length[0], rel=1e-14)
    assert many.verified.shape == many.clearance.shape == (2,)
    assert not many.verified[0] and many.clearance[0] == 0.0  # [1, 2, 3, 4] crosses obstacles
    np.testing.assert_array_equal(many.fitness, np.where(many.feasible, 1 / many.length, 0.0))


def test_a_callback_watches_and_stops_a_run(mixed) -> None:
    seen = []

    def watch(intermediate: curveplan.OptimizeResult) -> None:
        seen.append(intermediate.nfev)
        if intermediate.nit == 2:
            raise StopIteration

    report = curveplan.run(mixed, callback=watch)
    assert seen == [10, 20, 30]
    assert report.runs[0].result.message == "stopped by the callback"


def test_plugins_lists_every_builtin(capsys) -> None:
    assert main(["plugins", "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert listing["broken"] == []
    rows = listing["plugins"]
    names = {(r["kind"], r["name"]) for r in rows}
    assert {("optimizer", "ga"), ("optimizer", "gwo"), ("path family", "bezier"), ("checker", "analytic"),
            ("constraint handler", "death"), ("obstacle kind", "circle")} <= names
    assert all(r["distribution"] for r in rows)


def test_the_console_script_is_installed() -> None:
    done = subprocess.run([sys.executable, "-m", "curveplan.cli", "plugins"], capture_output=True, text=True)
    assert done.returncode == 0 and "gwo" in done.stdout


# ------------------------------------------------------------------------------------------------------------
# Bad input: exit status 2, one line naming the file and the key, no traceback.

GOOD = """
[scenario]
bounds = [0, 10, 0, 10]
start = [0.5, 0.5]
goal = [9.5, 9.5]
[[scenario.obstacles]]
kind = "circle"
center = [5, 5]
radius = 1
[optimizer]
name = "gwo"
population = 10
iterations = 3
"""

BAD = {
    "toml syntax": (GOOD.replace("radius = 1", "radius = = 1"), "TOML syntax error"),
    "unknown table": (GOOD + "[output]\nx = 1\n", "output: unknown table; valid tables:"),
    "unknown key": (GOOD.replace("[optimizer]", "[path]\nsampels = 7\n[optimizer]"),
                    "path.sampels: unknown key; valid keys here: degree, family, samples"),
    "wrong type": (GOOD.replace("iterations = 3", 'iterations = "3"'),
                   "optimizer.iterations: expected an integer, got '3'"),
    "non-finite": (GOOD.replace("radius = 1", "radius = nan"), "scenario.obstacles[0].radius: expected a finite"),
    "infinite bound": (GOOD.replace("bounds = [0, 10, 0, 10]", "bounds = [0, inf, 0, 10]"),
                       "scenario.bounds[1]: expected a finite number"),
    "empty bounds": (GOOD.replace("bounds = [0, 10, 0, 10]", "bounds = [0, 10, 3, 3]"),
                     "scenario.bounds: empty or inverted box"),
    "inverted bounds": (GOOD.replace("bounds = [0, 10, 0, 10]", "bounds = [10, 0, 0, 10]"),
                        "scenario.bounds: empty or inverted box"),
    "start outside": (GOOD.replace("start = [0.5, 0.5]", "start = [-1, 0.5]"),
                      "scenario.start: point [-1.0, 0.5] lies outside the bounds"),
    "goal outside": (GOOD.replace("goal = [9.5, 9.5]", "goal = [9.5, 19.5]"), "scenario.goal: point"),
    "unknown optimizer": (GOOD.replace('name = "gwo"', 'name = "gwo2"'),
                          "optimizer.name: unknown optimizer 'gwo2'; did you mean 'gwo'?"),
    "unknown checker": (GOOD + '[checker]\nbackend = "nope"\n', "checker.backend: unknown checker 'nope'"),
    "unknown kind": (GOOD.replace('kind = "circle"', 'kind = "circel"'),
                     "scenario.obstacles[0].kind: unknown obstacle kind 'circel'; did you mean 'circle'?"),
    "unknown scenario": ('[scenario]\nname = "nowhere"\n[optimizer]\nname = "ga"\n',
                         "scenario.name: unknown scenario 'nowhere'"),
    "small population": (GOOD.replace("population = 10", "population = 2"),
                         "optimizer.population: optimizer 'gwo' needs a population of at least 3, got 2"),
    "no iterations": (GOOD.replace("iterations = 3", "iterations = 0"),
                      "optimizer.iterations: expected an integer in [1, 1000000]"),
    "bad option": (GOOD.replace('name = "gwo"', 'name = "ga"\nmutation_rate = 2'),
                   "optimizer.mutation_rate: expected a number in [0, 1], got 2.0"),
    "bad literal": (GOOD.replace('name = "gwo"', 'name = "ga"\ncrossover = "three"'),
                    "optimizer.crossover: expected one of 'single', 'two', got 'three'"),
    "missing table": (GOOD.split("[optimizer]")[0], "optimizer: missing required table"),
    "start in obstacle": (GOOD.replace("start = [0.5, 0.5]", "start = [5.5, 5]"),
                          "scenario.start: the start [5.5, 5.0] lies inside obstacle scenario.obstacles[0] (circle)"),
    "self-intersecting": (GOOD.replace('kind = "circle"\ncenter = [5, 5]\nradius = 1',
                                       'kind = "polygon"\nvertices = [[2, 2], [4, 4], [4, 2], [2, 4]]'),
                          "scenario.obstacles[0].vertices: the polygon intersects itself"),
    "multi optimizer key": (GOOD.replace("[optimizer]", "[[optimizer]]") + '[[optimizer]]\nname = "ga"\nbits = 0\n',
                            "optimizer[1].bits: expected an integer in [1, 52], got 0"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_with_one_line_naming_file_and_key(case, rejects) -> None:
    rejects(*BAD[case])


def test_an_unwritable_out_exits_2_before_running(tmp_path, capsys) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert main(["run", str(EXAMPLE), "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("curveplan: error: --out: cannot write to ") and err.count("\n") == 1
    assert main(["paper", "--seeds", "1", "--cases", "triangle", "--out", str(blocker)]) == 2
    assert "--out: cannot write to" in capsys.readouterr().err


def test_a_missing_file_exits_2(tmp_path, capsys) -> None:
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert capsys.readouterr().err == f"curveplan: error: {tmp_path / 'nope.toml'}: no such file\n"


@pytest.mark.parametrize("params, expected", [("1,2,x,4", "expected comma-separated numbers"),
                                              ("1,2,3", "expected 4 numbers (B1x, B1y, B2x, B2y)"),
                                              ("1,2,3,nan", "expected finite numbers of magnitude at most 1e+12"),
                                              ("1e308,1,1,1", "expected finite numbers of magnitude at most 1e+12")])
def test_bad_params_exit_2(params, expected, capsys) -> None:
    assert main(["evaluate", str(EXAMPLE), "--params", params]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--params: " in err and expected in err


def test_debug_shows_the_traceback(tmp_path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace("iterations = 3", "iterations = 0"))
    with pytest.raises(curveplan.ConfigError):
        main(["--debug", "run", str(path)])


@pytest.mark.parametrize("path", sorted((ROOT / "examples").glob("*.toml")), ids=lambda p: p.name)
def test_every_example_config_loads(path) -> None:
    """The example configs are meant to run as they are: each one loads (a study's cells too)."""
    from curveplan.studies import load_study

    if "[study]" in path.read_text(encoding="utf-8"):
        assert load_study(path).cells
    else:
        assert curveplan.load_config(path).optimizers


# -- what a new user hit (issue 23) ---------------------------------------------------------------------------

SMALL = """
[scenario]
name = "demo/five-obstacles"
[path]
samples = 50
[[optimizer]]
name = "gwo"
population = 6
iterations = 3
seed = 1
[[optimizer]]
name = "ga"
population = 6
iterations = 3
seed = 1
"""


SMALL_STUDY = """
[scenario]
name = "demo/five-obstacles"
[path]
samples = 50
[optimizer]
name = "gwo"
population = 6
iterations = 3
[study]
seeds = 1
"""


class _Terminal(io.StringIO):
    """A standard error that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def _cli_on(argv: list[str], err: io.StringIO) -> tuple[int, str, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("terminal, quiet", [(True, False), (True, True), (False, False)])
@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_run_shows_progress_on_a_terminal_only_and_prints_what_runs_first(terminal, quiet, tmp_path) -> None:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    folder = tmp_path / "out"
    argv = ["run", str(path), "--out", str(folder), *(["--quiet"] if quiet else [])]
    status, out, err = _cli_on(argv, _Terminal() if terminal else io.StringIO())
    assert status == 0
    if terminal and not quiet:  # a bar per optimizer, counting evaluations; the first one names its setup
        assert "gwo (building the problem, the lower bound)" in err and "ga" in err and "ev/s" in err
        assert "24/24" in err  # 6 x (3 + 1) evaluations, the budget
    else:
        assert err == ""
    if not quiet:
        first = out.splitlines()[0]
        assert first == "demo/five-obstacles: bezier path, analytic checker, death constraint; running gwo, ga"
    reference = curveplan.run(curveplan.load_config(path))
    assert _without_timings(json.loads((folder / "result.json").read_text())) == \
        _without_timings(json.loads(curveplan.output.dumps(reference.to_dict())))


def test_help_names_every_command_without_markup(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "`" not in text
    description = text.split("\n\n")[1]
    for command in ("run", "evaluate", "study", "plugins", "schema", "paper"):
        assert command in description


def test_plugins_columns_fit_long_distribution_names(install_plugin, capsys) -> None:
    install_plugin("a_very_long_distribution_name_for_curveplan", "import curveplan\n"
                   "from curveplan_builtins.gwo import GreyWolf\n"
                   "class Wolf(GreyWolf):\n    name = 'long-wolf'\n"
                   "@curveplan.hookimpl\ndef curveplan_register_optimizers():\n    return [Wolf]\n")
    assert main(["plugins"]) == 0
    lines = capsys.readouterr().out.splitlines()
    version = re.compile(rf" ({re.escape(curveplan.__version__)}|1\.2) ")
    starts = {version.search(line).start() for line in lines}
    assert len(starts) == 1  # the version column starts at one place on every line
    assert any("a-very-long-distribution-name-for-curveplan  1.2" in line for line in lines)


def test_run_on_a_study_file_says_to_use_curveplan_study(rejects) -> None:
    rejects(SMALL + "[study]\nseeds = 2\n", "study: ", "curveplan study")


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_output_folders_follow_the_umask(tmp_path) -> None:
    import os
    import stat

    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    old = os.umask(0o027)
    try:
        assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o750


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_out_may_be_a_link_to_a_folder_and_stays_one(tmp_path) -> None:
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    for force in ([], ["--force"]):  # into the empty target, then replacing what it holds
        assert main(["run", str(path), "--out", str(tmp_path / "link"), "--quiet", *force]) == 0
        assert (tmp_path / "link").is_symlink() and (tmp_path / "real" / "result.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real", "small.toml"]  # nothing left aside


@pytest.mark.parametrize("command", ["run", "study"])
def test_an_empty_out_is_refused(command, tmp_path, monkeypatch) -> None:
    path = tmp_path / "small.toml"
    path.write_text(SMALL if command == "run" else SMALL_STUDY)
    monkeypatch.chdir(tmp_path)
    status, out, err = _cli([command, str(path), "--out", ""])
    assert status == 2 and err.count("\n") == 1 and "--out" in err and "empty" in err
    assert not (tmp_path / "results").exists()


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_paper_prints_its_results_on_stdout(tmp_path) -> None:
    status, out, err = _cli(["paper", "--seeds", "1", "--cases", "rectangle", "--out", str(tmp_path / "p")])
    assert status == 0 and "paper/rectangle (bezier): " in out and "wrote " in out.splitlines()[-1]
    assert "paper/rectangle" not in err and "wrote" not in err
