"""The Planner Arena export (curveplan.planner_arena): a study's run records as OMPL benchmark logs, read back
by OMPL's own parser (tests/data/ompl, and the installed ``ompl_benchmark_statistics`` command when ompl is
installed) into the SQLite database Planner Arena opens, whose tables must hold the records' values."""

from __future__ import annotations

import copy
import importlib.util
import shutil
import sqlite3
import subprocess
from pathlib import Path
from typing import Any

import pytest

import curveplan
from curveplan.planner_arena import benchmark_logs, write_benchmark_logs
from curveplan.studies import success

#: This module on one worker (xdist group): its module fixture, the study, is computed once.
pytestmark = pytest.mark.xdist_group("planner-arena")

DATA = Path(__file__).parent / "data" / "ompl"

#: Two cells of two seeds on one circle, small enough to run in a second.
STUDY = {
    "scenario": {"name": "test/circle", "bounds": [0.0, 10.0, 0.0, 10.0], "start": [0.5, 0.5], "goal": [9.5, 9.5],
                 "obstacles": [{"kind": "circle", "center": [5.0, 5.0], "radius": 1.5}]},
    "path": {"samples": 100},
    "optimizer": {"name": "gwo", "population": 10, "iterations": 4},
    "study": {"seeds": 2, "variants": [{"label": "bezier / gwo", "path.family": "bezier"},
                                       {"label": "bspline-5 / gwo", "path.family": "bspline",
                                        "path.control_points": 5}]},
}


@pytest.fixture(scope="module")
def records(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    """The study's records, and the same runs again as a second scenario's (one experiment per scenario), one
    of them made a run that found no feasible route."""
    done = curveplan.study(STUDY, tmp_path_factory.mktemp("study"), report=False).records
    other = [{**copy.deepcopy(r), "scenario": "test/other circle"} for r in done]
    other[1].update(feasible=False, verified=None, ratio=None, evaluation_history=[[10, 0.0, None], [50, 0.0, None]])
    return [*done, *other]


def _parser() -> Any:
    spec = importlib.util.spec_from_file_location("ompl_benchmark_statistics", DATA / "benchmark_statistics.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _database(records: list[dict[str, Any]], tmp_path: Path) -> sqlite3.Connection:
    logs = write_benchmark_logs(records, tmp_path / "logs", host="test-host", date="2026-12-21T12:00:00+00:00")
    parser = _parser()
    db = str(tmp_path / "study.db")
    parser.readBenchmarkLog(db, [str(p) for p in logs], False)
    parser.computeViews(db, False)
    return sqlite3.connect(db)


def _check(con: sqlite3.Connection, records: list[dict[str, Any]]) -> None:
    experiments = con.execute("SELECT id, name, version, hostname, runcount, totaltime, lower_bound "
                              "FROM experiments ORDER BY id").fetchall()
    assert [e[1] for e in experiments] == ["test/circle", "test/other_circle"]
    assert all(e[2] == f"curveplan {curveplan.__version__}" and e[3] == "test-host" and e[4] == 2
               for e in experiments)
    bound = records[0]["lower_bound"]
    assert all(e[6] == pytest.approx(bound) for e in experiments)
    assert experiments[0][5] == pytest.approx(sum(r["seconds"] for r in records) / 2)
    planners = con.execute("SELECT name, settings FROM plannerConfigs ORDER BY id").fetchall()
    assert [p[0] for p in planners] == ["bezier / gwo", "bspline-5 / gwo"]  # shared by the two experiments
    assert "family = bspline" in planners[1][1] and "optimizer = gwo" in planners[1][1]
    rows = con.execute("SELECT experiments.name, plannerConfigs.name, runs.seed, time, solved, correct_solution, "
                       "solution_length, solution_clearance, ratio, feasible, evaluations, runs.id "
                       "FROM runs JOIN experiments ON runs.experimentid = experiments.id "
                       "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id").fetchall()
    assert len(rows) == len(records)
    for row, record in zip(rows, records):
        assert row[:3] == (record["scenario"].replace(" ", "_"), record["label"], record["seed"])
        assert row[3] == pytest.approx(record["seconds"])
        assert row[4] == int(success(record)) and row[9] == int(record["feasible"])
        assert row[5] == (None if record["verified"] is None else int(record["verified"]))
        if record["feasible"]:
            assert row[6] == pytest.approx(record["length"]) and row[7] == pytest.approx(record["clearance"])
            assert row[8] == pytest.approx(record["ratio"])
        else:
            assert row[6] is None and row[8] is None
        assert row[10] == record["evaluations"]
        progress = con.execute("SELECT time, evaluations, best_cost, ratio FROM progress WHERE runid = ? "
                               "ORDER BY time", (row[11],)).fetchall()
        assert [p[1] for p in progress] == [h[0] for h in record["evaluation_history"]]
        for p, (nfev, _, ratio, *clock) in zip(progress, record["evaluation_history"]):
            # the history's own seconds; a schema-2 row (no clock) gets the run's seconds pro rata
            expected = clock[0] if clock else record["seconds"] * nfev / record["evaluations"]
            assert p[0] == pytest.approx(expected)
            assert (p[2], p[3]) == ((None, None) if ratio is None else (pytest.approx(ratio * bound),
                                                                          pytest.approx(ratio)))
    best = con.execute("SELECT COUNT(*) FROM bestPlannerConfigs").fetchone()[0]
    assert best == 2  # the script's views over the runs work


def test_ompls_parser_reads_the_logs_into_planner_arenas_database(records, tmp_path) -> None:
    assert {r["feasible"] for r in records} == {True, False} and all(r["evaluation_history"] for r in records)
    _check(_database(records, tmp_path), records)


@pytest.mark.skipif(shutil.which("ompl_benchmark_statistics") is None,
                    reason="OMPL's ompl_benchmark_statistics command is not installed (the optional ompl)")
def test_the_installed_ompl_benchmark_statistics_command_reads_them(records, tmp_path) -> None:
    logs = write_benchmark_logs(records, tmp_path, host="test-host", date="2026-12-21T12:00:00+00:00")
    db = tmp_path / "study.db"
    subprocess.run(["ompl_benchmark_statistics", *map(str, logs), "-d", str(db)], check=True, capture_output=True)
    _check(sqlite3.connect(db), records)


def test_logs_are_one_per_scenario_in_order_and_one_planner_per_label(records) -> None:
    logs = benchmark_logs(records, host="h", date="d", time_limit=2.5, progress=False)
    assert list(logs) == ["test/circle", "test/other circle"]
    text = logs["test/circle"]
    assert text.splitlines()[:2] == [f"curveplan version {curveplan.__version__}", "Experiment test/circle"]
    assert "2.5 seconds per run" in text and "2 planners" in text and "progress properties" not in text
    assert text.count("\n.\n") == 2 and text.endswith("\n.\n")


def test_a_missing_value_is_an_empty_datum(records) -> None:
    record = {**records[0], "verified": None, "clearance": float("nan"), "evaluation_history": [[1, 0.0, None]]}
    line = next(s for s in benchmark_logs([record])["test/circle"].splitlines() if s.endswith("; "))
    values = line.split("; ")[:-1]
    assert values[2] == "" and values[4] == ""  # correct solution, solution clearance: NULL in the database


@pytest.mark.usefixtures("unrendered_figures")  # reads the logs beside the figures
def test_curveplan_study_writes_the_logs_beside_its_report(tmp_path) -> None:
    done = curveplan.study(STUDY, tmp_path / "study")
    logs = sorted((tmp_path / "study" / "planner-arena").glob("*.log"))
    assert [p.name for p in logs] == ["test_circle.log"]
    db = str(tmp_path / "study.db")
    _parser().readBenchmarkLog(db, [str(p) for p in logs], False)
    rows = sqlite3.connect(db).execute(
        "SELECT experiments.name, plannerConfigs.name, runs.seed, solved, evaluations FROM runs "
        "JOIN experiments ON runs.experimentid = experiments.id "
        "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id").fetchall()
    assert rows == [(r["scenario"], r["label"], r["seed"], int(success(r)), r["evaluations"]) for r in done.records]
