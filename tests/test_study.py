"""Seed studies: one problem, many seeds; summary statistics against numpy computed directly; one run record
for curveplan run and studies, timed in parts, single-threaded."""

from __future__ import annotations

import importlib
import time

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

import curveplan
from curveplan.run import timeless
from curveplan.studies import RECORD_FIELDS, RUN_COLUMNS, run_seeds, summarize

run_module = importlib.import_module("curveplan.run")  # curveplan.run is the function
builder_module = importlib.import_module("curveplan.problem_builder")  # the problem cache


def test_run_seeds_matches_separate_runs(mixed) -> None:
    config = curveplan.load_config(mixed)
    problem = curveplan.build_problem(config)
    results = run_seeds(problem, config.optimizers[0], [3, 4, 5])
    for seed, result in zip([3, 4, 5], results):
        mixed["optimizer"]["seed"] = seed
        alone = curveplan.run(mixed).runs[0].result
        assert result.history == alone.history and np.array_equal(result.x, alone.x)


def test_summary_statistics(mixed) -> None:
    config = curveplan.load_config(mixed)
    results = run_seeds(curveplan.build_problem(config), config.optimizers[0], range(9))
    summary = summarize(results)
    fun = np.array([r.fun for r in results])
    assert summary.runs == 9 and summary.best == fun.max()
    assert summary.median == pytest.approx(np.median(fun))
    assert summary.iqr == pytest.approx(np.subtract(*np.percentile(fun, [75, 25])))
    assert summary.success_rate == pytest.approx(np.mean([r.success for r in results]))


WALL = {"scenario": {"name": "test/wall", "bounds": [0, 10, 0, 10], "start": [0, 5], "goal": [10, 5],
                     "obstacles": [{"kind": "rectangle", "x": [4.9, 5.1], "y": [2, 8]}]},
        "path": {"samples": 4}, "checker": {"test": "samples"}, "optimizer": {"name": "gwo", "seed": 0}}


def test_a_study_run_is_the_record_of_curveplan_run(tmp_path) -> None:
    """One schema: a study's record of a run is result.json's entry for it plus the key, the samples mode's
    best verified route included (a route through a thin wall between 4 samples tunnels); runs.csv's columns
    are a projection of it."""
    study = {**WALL, "optimizer": {"name": "gwo"}, "study": {"seeds": [0]}}
    result = curveplan.study(study, tmp_path / "out", report=False)
    (record,) = result.records
    alone = curveplan.run(WALL).to_dict()["runs"][0]
    assert alone["verified"] is False and alone["feasible"]
    assert timeless(record) == {"key": record["key"], **timeless(alone)}
    assert set(RUN_COLUMNS) <= set(record) and RECORD_FIELDS <= set(record)


def test_a_run_is_timed_in_parts_and_pays_only_for_what_it_builds(monkeypatch, mixed) -> None:
    """seconds is the sum of the parts; the first run of a config pays for building its problem (here made
    0.3 s slower), the second optimizer on the same problem does not build it again."""
    monkeypatch.setattr(builder_module, "_PROBLEMS", {})
    built, build = [], builder_module.build_problem

    def slow(config):
        built.append(config)
        time.sleep(0.3)
        return build(config)

    monkeypatch.setattr(builder_module, "build_problem", slow)
    mixed["optimizer"] = [{"name": "ga", "seed": 1, "polish": True}, {"name": "gwo", "seed": 1}]
    first, second = curveplan.run(mixed).runs
    assert len(built) == 1 and first.setup_seconds >= 0.3
    for run in (first, second):
        parts = (run.setup_seconds, run.search_seconds, run.polish_seconds, run.verify_seconds)
        assert min(parts) >= 0.0 and run.seconds == pytest.approx(sum(parts), rel=1e-12)
    assert first.polish_seconds > 0.0 and second.polish_seconds == 0.0


def test_a_run_is_single_threaded_whatever_the_environment(mixed) -> None:
    """Inside a run BLAS has one thread (threadpoolctl), though the caller allows two; outside the caller's
    limit is back."""
    seen = []

    def callback(intermediate):
        seen.extend(info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas")

    with threadpool_limits(2, user_api="blas"):
        assert all(info["num_threads"] == 2 for info in threadpool_info() if info["user_api"] == "blas")
        curveplan.run(mixed, callback=callback)
        after = [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]
    assert seen and set(seen) == {1} and set(after) == {2}
