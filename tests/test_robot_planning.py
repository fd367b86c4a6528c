"""The warm start's planning runs (`ArmCollisionModel.plan_polylines`): more runs where the paths wind, the
shortest kept, each run's path the RRT-Connect + shortcuts of its own Generator."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import curveplan
from curveplan_builtins.manipulator.arm_checker import ArmChecker
from curveplan_builtins.manipulator.rrt_connect import joint_path_length, rrt_connect, shortcut
from curveplan_builtins.manipulator.sphere_model import SphereCollisionModel


@functools.cache
def _problem() -> curveplan.RouteProblem:
    return curveplan.build_problem({"scenario": {"robot": "panda", "problem": "box/0001"},
                                    "path": {"family": "bezier", "degree": 5},
                                    "checker": {"backend": "arm", "cover_rounds": 0}, "optimizer": {"name": "de"}})


def _model(**options: object):
    """box/0001's arm model with these checker options (no cover rounds: the spheres stay as they are)."""
    model = _problem().model
    model.options = ArmChecker.Options(cover_rounds=0, **options)  # type: ignore[arg-type]
    return model, _problem().scenario


@pytest.fixture(scope="module")
def runs() -> list[np.ndarray]:
    """Runs 0, 1 and 2 planned directly: RRT-Connect and shortcuts from default_rng(0), ([0, 1]), ([0, 2])."""
    model, scenario = _model()
    spheres = SphereCollisionModel(model.robot, model.world.scene.shapes, model.world.scene.allowed_pairs,
                                   clearance=0.005)
    out = []
    for seed in (0, [0, 1], [0, 2]):
        rng = np.random.default_rng(seed)
        path = rrt_connect(spheres, scenario.start, scenario.goal, rng).path
        out.append(shortcut(path, spheres, rng))
    return out


def test_a_path_within_the_detour_is_planned_once(runs) -> None:
    model, scenario = _model(detour=100.0)
    [path] = model.plan_polylines(scenario)
    np.testing.assert_array_equal(path, runs[0])


def test_a_winding_path_is_planned_again_and_the_shortest_kept(runs) -> None:
    lengths = [joint_path_length(p) for p in runs]
    assert len(set(lengths)) == 3  # three different paths, so the choice says something
    # every path winds: three runs, of which the two shortest are kept, shortest first (one call for both
    # claims: each planning run costs a second or more)
    model, scenario = _model(detour=1.0, planner_retries=2, planner_starts=2)
    paths = model.plan_polylines(scenario)
    np.testing.assert_array_equal(paths[0], runs[int(np.argmin(lengths))])
    assert [joint_path_length(p) for p in paths] == sorted(lengths)[:2]


def test_planner_retries_and_detour_are_checked() -> None:
    for key, value in (("planner_retries", -1), ("detour", 0.5)):
        with pytest.raises(curveplan.ConfigError, match=key):
            ArmChecker.Options(**{key: value})


def test_a_run_that_finds_nothing_is_followed_by_another(runs) -> None:
    # a zero time limit: every run stops before its first round, so all 1 + planner_retries runs are made and
    # the warm start falls back on the straight line
    model, scenario = _model(detour=100.0, planner_seconds=0.0, planner_retries=2)
    calls = []
    real = model._plan_once

    def counted(k, *args):
        calls.append(k)
        return real(k, *args)

    model._plan_once = counted
    try:
        [line] = model.plan_polylines(scenario)
    finally:
        del model._plan_once
    assert calls == [0, 1, 2]
    np.testing.assert_array_equal(line, [scenario.start, scenario.goal])
