"""The hardening contract (issue 11): every input, valid or not, ends within bounded time and memory in a
result (exit 0) or in exit 2 with one line naming the file and the key; never a traceback, never a hang.

- explicit cases for each class of failure an attack on curveplan found (sizes, overflows, recursion,
  output folders, the terminal, silent wrong answers), through the command line in this process;
- the memory-hungry ones again in a subprocess under an address-space limit, so that "bounded memory" is
  checked, not assumed;
- hypothesis mutations of the examples' configs (the Python API: a result or a CurveplanError, nothing
  else) and of curve expressions (a ConfigError or an Expression that evaluates without raising).

Every case has a time limit (SIGALRM): a hang fails the test instead of stalling the suite.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import curveplan
from curveplan.cli import main
from curveplan.expressions import Expression

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))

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
"""


@contextlib.contextmanager
def time_limit(seconds: int):
    """Fail (not hang) when the block takes longer than *seconds*."""
    def stop(signum, frame):
        raise TimeoutError(f"took longer than {seconds} s")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def cli(argv: list[str], capsys, seconds: int = 60) -> tuple[int, str, str]:
    with time_limit(seconds):
        status = main(argv)
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(status: int, err: str, *fragments: str) -> None:
    assert status == 2, err
    assert err.count("\n") == 1 and err.startswith("curveplan: error: ") and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err


def with_lines(base: str, *lines: str, table: str = "") -> str:
    """*base* with *lines* added under [*table*] (appended after the table's header)."""
    if not table:
        return base + "\n".join(lines) + "\n"
    header = f"[{table}]\n"
    return base.replace(header, header + "\n".join(lines) + "\n", 1) if header in base else (
        base + header + "\n".join(lines) + "\n")


# -- explicit cases -------------------------------------------------------------------------------------------

CONFIG_CASES = {
    # numbers that overflow into tracebacks
    "huge integer as a float": (with_lines(SMALL, "clearance = 1" + "0" * 400, table="objective"),
                                "objective.clearance"),
    "huge integer as an int": (SMALL.replace("population = 6", "population = 1" + "0" * 400),
                               "optimizer[0].population"),
    "radius above 1e154": (SMALL.replace('name = "demo/five-obstacles"', 'bounds = [0, 10, 0, 10]\nstart = [1, 1]\n'
                                         'goal = [9, 9]\n[[scenario.obstacles]]\nkind = "circle"\n'
                                         'center = [5, 5]\nradius = 2e154'), "radius"),
    "bounds to 1e308": (SMALL.replace('name = "demo/five-obstacles"', 'bounds = [0, 1e308, 0, 10]\n'
                                      'start = [1, 1]\ngoal = [9, 9]'), "scenario.bounds"),
    "bounds -1e308 to 1e308": (SMALL.replace('name = "demo/five-obstacles"', 'bounds = [-1e308, 1e308, 0, 10]\n'
                                             'start = [1, 1]\ngoal = [9, 9]'), "scenario.bounds"),
    "nan": (with_lines(SMALL, "clearance = nan", table="objective"), "objective.clearance"),
    # sizes
    "population 1e7": (SMALL.replace("population = 6", "population = 10000000"), "optimizer[0].population"),
    "samples 1e9": (SMALL.replace("samples = 50", "samples = 1000000000"), "path.samples"),
    "degree 1e6": (with_lines(SMALL, "degree = 1000000", table="path"), "path.degree"),
    "degree 1100": (with_lines(SMALL, "degree = 1100", table="path"), "path.degree"),
    "control points 1e5": (with_lines(SMALL, 'family = "bspline"', "control_points = 100000", table="path"),
                           "path.control_points"),
    "wild curve": (SMALL.replace('name = "demo/five-obstacles"', 'bounds = [0, 10, 0, 10]\nstart = [1, 1]\n'
                                 'goal = [9, 9]\n[[scenario.obstacles]]\nkind = "curve-two-lines"\n'
                                 'curve = "5 + 0.5*sin(1000000*(x-4))"\na = [4, 0]\nb = [6, 0]\nc = [5, 5]'),
                   "scenario.obstacles[0]"),
    # recursion
    "nesting 1000 deep": ("x = " + "[" * 1000 + "]" * 1000 + "\n", "nested"),
    "expression 990 deep": (SMALL.replace('name = "demo/five-obstacles"', 'bounds = [0, 10, 0, 10]\n'
                                          'start = [0, 0]\ngoal = [10, 10]\n[[scenario.obstacles]]\n'
                                          'kind = "two-curves"\nupper = "' + "-" * 990 + 'x"\n'
                                          'lower = "x"\na = [1, 1]\nb = [2, 2]'), "upper"),
    # the terminal: control characters in keys reach it escaped
    "ANSI escape in a key": (with_lines(SMALL, '"\\u001b[31mred" = 1', table="path"), "\\x1b[31mred"),
    "newline in a key": (with_lines(SMALL, '"a\\nb" = 1', table="path"), "a\\nb"),
}


@pytest.mark.parametrize("case", sorted(CONFIG_CASES))
def test_bad_config_exits_2_with_one_line(case, tmp_path, capsys) -> None:
    text, fragment = CONFIG_CASES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    status, _, err = cli(["run", str(path), "--out", str(tmp_path / "out")], capsys)
    assert_one_line_error(status, err, str(path), fragment)
    assert not (tmp_path / "out").exists()


def test_a_fifo_and_a_device_are_refused_without_reading(tmp_path, capsys) -> None:
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for source in (str(fifo), "/dev/zero"):
        status, _, err = cli(["run", source, "--out", str(tmp_path / "out")], capsys, seconds=10)
        assert_one_line_error(status, err, source, "not a regular file")


def test_a_config_over_a_megabyte_is_refused(tmp_path, capsys) -> None:
    path = tmp_path / "big.toml"
    path.write_text(SMALL + "# " + "x" * (1 << 20) + "\n")
    status, _, err = cli(["run", str(path)], capsys)
    assert_one_line_error(status, err, str(path), "bytes")


def test_evaluate_with_huge_params_and_without_obstacles_prints_strict_json(tmp_path, capsys) -> None:
    path = tmp_path / "free.toml"
    path.write_text(SMALL.replace('name = "demo/five-obstacles"', 'bounds = [0, 10, 0, 10]\nstart = [1, 1]\n'
                                  'goal = [9, 9]'))
    status, out, _ = cli(["evaluate", str(path), "--params", "1,2,3,4"], capsys)
    assert status == 0
    row = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert row["feasible"]
    status, _, err = cli(["evaluate", str(path), "--params", "1e308,1,1,1"], capsys)
    assert_one_line_error(status, err, "--params")


def test_report_to_dict_is_strict_json() -> None:
    report = curveplan.run(tomllib.loads(SMALL.replace('name = "demo/five-obstacles"',
                                                       'bounds = [0, 10, 0, 10]\nstart = [1, 1]\ngoal = [9, 9]')))
    data = report.to_dict()
    assert _strict_json(data), "a NaN, an infinity or a non-JSON type in the report"
    assert json.loads(json.dumps(data, allow_nan=False)) == data  # and it round-trips unchanged


def _strict_json(value: Any) -> bool:
    """Whether *value* is made only of JSON's types (str-keyed dicts, lists, strings, booleans, None and
    finite numbers)."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and _strict_json(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_strict_json(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return value is None or isinstance(value, (str, bool, int))


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_nan_decision_variables_are_never_feasible() -> None:
    problem = curveplan.build_problem(tomllib.loads(SMALL))
    X = np.array([[np.nan, 1.0, 2.0, 3.0], [1.0, np.inf, 2.0, 3.0], [0.8, 1.3, 5.8, 3.8]])
    ev = problem.evaluate(X)
    assert not ev.feasible[0] and not ev.feasible[1]
    assert np.all(ev.fitness[:2] == -np.inf) and np.isfinite(ev.fitness[2])  # below every route


# -- output folders -------------------------------------------------------------------------------------------

@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_a_failed_write_keeps_the_previous_run(tmp_path, capsys, monkeypatch) -> None:
    path = tmp_path / "ok.toml"
    path.write_text(SMALL)
    out = tmp_path / "out"
    assert cli(["run", str(path), "--out", str(out), "--quiet"], capsys)[0] == 0
    before = (out / "result.json").read_bytes()

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("curveplan.plotting.plot_convergence", full_disk)
    status, _, err = cli(["run", str(path), "--out", str(out), "--force", "--seed", "7"], capsys)
    assert_one_line_error(status, err, "--out", "No space left on device")
    assert (out / "result.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.toml", "out"]  # no staging folder left


def test_ctrl_c_while_plotting_exits_130_and_keeps_the_previous_run(tmp_path, capsys, monkeypatch) -> None:
    path = tmp_path / "ok.toml"
    path.write_text(SMALL)
    out = tmp_path / "out"
    assert cli(["run", str(path), "--out", str(out), "--quiet"], capsys)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("curveplan.plotting.plot_routes", interrupt)
    status, _, err = cli(["run", str(path), "--out", str(out), "--force", "--seed", "7"], capsys)
    assert status == 130 and err == "curveplan: error: interrupted\n"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("out", ["dangling", "long", "proc", "file"])
def test_bad_out_folders_are_refused_before_any_work(out, tmp_path, capsys, monkeypatch) -> None:
    path = tmp_path / "ok.toml"
    path.write_text(SMALL)
    target = {"dangling": tmp_path / "link", "long": tmp_path / ("d" * 300), "proc": Path("/proc/curveplan"),
              "file": path}[out]
    if out == "dangling":
        target.symlink_to(tmp_path / "nowhere")
    monkeypatch.setattr("curveplan.cli.run_one", lambda *a, **k: pytest.fail("the run started"))
    status, _, err = cli(["run", str(path), "--out", str(target)], capsys)
    assert_one_line_error(status, err, "--out")


def test_a_closed_stdout_and_a_full_device_end_in_one_line_or_quietly(tmp_path) -> None:
    path = tmp_path / "ok.toml"
    path.write_text(SMALL)
    argv = [sys.executable, "-m", "curveplan.cli", "run", str(path), "--out", str(tmp_path / "a")]
    with open("/dev/full", "w") as full:
        done = subprocess.run(argv, stdout=full, stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    ascii_only = subprocess.run([*argv[:-1], str(tmp_path / "b")], capture_output=True, timeout=120,
                                env={**os.environ, "PYTHONIOENCODING": "ascii"})
    assert ascii_only.returncode == 0 and b"Traceback" not in ascii_only.stderr


# -- bounded memory, checked under a limit --------------------------------------------------------------------

MEMORY_CASES = ["population 1e7", "samples 1e9", "degree 1e6", "control points 1e5", "wild curve"]


#: The subprocess of :func:`size_attacks`: under the address-space limit argv[1], `curveplan run` of each
#: (case, config, output folder) of the JSON list argv[2] in turn, its exit status and stderr (a traceback if
#: it raised) written as JSON to argv[3].
_UNDER_A_LIMIT = """
import contextlib, io, json, resource, sys, traceback
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
from curveplan.cli import main
done = {}
for case, config, out in json.loads(sys.argv[2]):
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            status = main(["run", config, "--out", out])
    except BaseException:
        status = -1
        err.write(traceback.format_exc())
    done[case] = [status, err.getvalue()]
with open(sys.argv[3], "w") as fh:
    json.dump(done, fh)
"""


@pytest.fixture(scope="module")
def size_attacks(tmp_path_factory) -> dict[str, list[Any]]:
    """Each of MEMORY_CASES as `curveplan run` under a 2 GB address-space limit: [exit status, stderr] by
    case. One subprocess runs them one after another (a process of its own each cost half a second more):
    what a case leaves allocated only tightens the limit for the next."""
    folder = tmp_path_factory.mktemp("size-attacks")
    runs = []
    for k, case in enumerate(MEMORY_CASES):
        (folder / f"bad{k}.toml").write_text(CONFIG_CASES[case][0])
        runs.append([case, str(folder / f"bad{k}.toml"), str(folder / f"out{k}")])
    limit = 2 << 30
    subprocess.run([sys.executable, "-c", _UNDER_A_LIMIT, str(limit), json.dumps(runs), str(folder / "done.json")],
                   check=True, timeout=300)
    return json.loads((folder / "done.json").read_text())


@pytest.mark.xdist_group("size-attacks")
@pytest.mark.parametrize("case", MEMORY_CASES)
def test_size_attacks_stay_within_two_gigabytes(case, size_attacks) -> None:
    status, err = size_attacks[case]
    assert_one_line_error(status, err, CONFIG_CASES[case][1])


# -- mutations ------------------------------------------------------------------------------------------------

def _small(config: dict[str, Any]) -> dict[str, Any]:
    """*config* at a budget that keeps a mutated run short: few samples, small populations, few iterations."""
    config = copy.deepcopy(config)
    config.setdefault("path", {})["samples"] = 40
    tables = config["optimizer"] if isinstance(config["optimizer"], list) else [config["optimizer"]]
    for table in tables:
        table.update(population=max(6, min(table.get("population", 6), 8)), iterations=2)
    return config


BASES = [_small(tomllib.loads(p.read_text())) for p in EXAMPLES]

VALUES = st.one_of(
    st.integers(-10**20, 10**20), st.sampled_from([0, 1, -1, 2**63, 10**400, 3, 1000]),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=20), st.booleans(),
    st.lists(st.floats(-1e3, 1e3), max_size=6), st.just([]), st.just({}), st.just({"kind": "circle"}),
    st.sampled_from(["ga", "gwo", "de", "bspline", "shapely", "fcl", "graded", "polygon", "x**2", "sin(x"]),
).map(copy.deepcopy)  # st.just's objects are shared between examples: a mutation of one must not reach the next


def _paths(value: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(value, dict):
        for k, v in value.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def mutated_configs(draw) -> dict[str, Any]:
    config = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(config)
        where = draw(st.sampled_from(paths))
        parent = config
        for step in where[:-1]:
            parent = parent[step]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete" and isinstance(parent, dict):
            parent.pop(where[-1], None)
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["radius", "degree", "bits", "extra", "clearance", "samples"]))] = draw(VALUES)
        else:
            parent[where[-1]] = draw(VALUES)
    return config


def _result_or_curveplan_error(config: dict[str, Any]) -> None:
    with time_limit(60):
        try:
            report = curveplan.run(config)
        except curveplan.CurveplanError as err:
            assert "\n" not in str(err)
            return
    data = report.to_dict()
    json.dumps(data, allow_nan=False)
    for row in data["runs"]:
        if row["feasible"]:
            assert all(math.isfinite(v) for v in row["params"])


#: Each example is a whole run (warm starts, 3-D scenes with fcl): 20 by default, 200 under ``-m slow``.
MUTATIONS = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@MUTATIONS
@given(mutated_configs())
def test_mutated_configs_give_a_result_or_a_curveplan_error(config) -> None:
    _result_or_curveplan_error(config)


@pytest.mark.slow
@settings(MUTATIONS, max_examples=200)
@given(mutated_configs())
def test_many_mutated_configs_give_a_result_or_a_curveplan_error(config) -> None:
    _result_or_curveplan_error(config)


TOKENS = st.sampled_from(["x", "1", "2.5", "1e308", "pi", "e", "+", "-", "*", "/", "**", "(", ")", "sin(",
                          "exp(", "log(", "sqrt(", "abs(", "__import__", ".", ",", "[", "'", "lambda", " "])


@settings(max_examples=300, deadline=None)
@given(st.lists(TOKENS, max_size=40).map("".join))
def test_random_expressions_parse_or_are_refused_and_never_raise_when_evaluated(text) -> None:
    try:
        f = Expression.parse(text, "curve")
    except curveplan.ConfigError as err:
        assert err.key == "curve" and "\n" not in str(err)
        return
    y = f(np.linspace(-10.0, 10.0, 7))
    assert y.shape == (7,) and y.dtype == float
