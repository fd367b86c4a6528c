"""The command line and the Python API end to end, and every kind of bad input."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import curveplan
from curveplan.cli import main
from curveplan.run import TIME_FIELDS

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "five-obstacles.toml"


def _without_timings(data: dict) -> dict:
    for run in data["runs"]:
        for key in TIME_FIELDS:
            run.pop(key)
    return data


def test_run_example_end_to_end(tmp_path, capsys) -> None:
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "ga " in out and "gwo " in out and "feasible yes" in out
    assert out.count(", search ") == 2 and " s in all: loading the config " in out
    data = json.loads((tmp_path / "result.json").read_text())
    assert set(data) == {"schema_version", "config", "versions", "runs"} and data["schema_version"] == 2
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
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_same_config_and_seed_give_the_same_result_json(tmp_path) -> None:
    for sub in ("a", "b"):
        assert main(["run", str(EXAMPLE), "--out", str(tmp_path / sub), "--quiet", "--seed", "7"]) == 0
    a, b = (_without_timings(json.loads((tmp_path / s / "result.json").read_text())) for s in ("a", "b"))
    assert a == b
    assert all(r["seed"] == 7 for r in a["runs"])


def test_the_resolved_config_reproduces_the_run(tmp_path) -> None:
    first = curveplan.run(EXAMPLE)
    again = curveplan.run(first.config)
    assert _without_timings(first.to_dict()) == _without_timings(again.to_dict())


def test_a_missing_seed_is_drawn_and_recorded(mixed) -> None:
    del mixed["optimizer"]["seed"]
    report = curveplan.run(mixed)
    seed = report.runs[0].seed
    assert report.config["optimizer"][0]["seed"] == seed
    mixed["optimizer"]["seed"] = seed
    assert curveplan.run(mixed).runs[0].result.history == report.runs[0].result.history


def test_result_to_dict_is_what_result_json_holds(tmp_path) -> None:
    main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet"])
    written = _without_timings(json.loads((tmp_path / "result.json").read_text()))
    assert written == _without_timings(json.loads(json.dumps(curveplan.run(EXAMPLE).to_dict())))


def test_quiet_is_silent(tmp_path, capsys) -> None:
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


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
                   "optimizer.mutation_rate: expected a value in [0.0, 1.0], got 2.0"),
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
                                              ("1,2,3", "magnitude at most 1e+12 (B1x, B1y, B2x, B2y)"),
                                              ("1,2,3,nan", "expected 4 numbers of magnitude at most 1e+12")])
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
