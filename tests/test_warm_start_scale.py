"""The warm start's cheap parts (issue 22): the linear fit without the joint refinement, the wraps only where
they pay, the repairs within one budget, and the same starts from the same problem."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import shapely
from conftest import hausdorff
from hypothesis import assume, given
from hypothesis import strategies as st

import curveplan
from curveplan import Scenario, warm_start
from curveplan.fit import fit
from curveplan_builtins.paths.bezier import Bezier
from curveplan_builtins.paths.bspline import BSplinePath

SCENE = Scenario(name="test", bounds=(0.0, 10.0, 0.0, 10.0), start=(0.5, 1.0), goal=(9.5, 8.0))


def _combination_1() -> curveplan.RouteProblem:
    return curveplan.build_problem({"scenario": {"name": "paper/combination-1"}, "path": {"samples": 300},
                                    "optimizer": {"name": "gwo", "init": "shortest-path"}})


@pytest.mark.parametrize("family", [Bezier(SCENE, Bezier.Options(degree=3), samples=201),
                                    BSplinePath(SCENE, BSplinePath.Options(control_points=6), samples=201)],
                         ids=["bezier", "bspline-6"])
def test_the_linear_fit_follows_a_curve_of_the_family(family) -> None:
    """Without the joint refinement the fit of a sampled curve of the family (its polyline's vertices equally
    spaced in t, not in arc length) is still close to it: within 1% of the box's diagonal by shapely's
    Hausdorff distance, and no further from it than the straight segment's fit is from a bent curve."""
    rng = np.random.default_rng(3)
    m = family.n_var // 2
    start, goal = np.asarray(SCENE.start), np.asarray(SCENE.goal)
    line = (start + np.linspace(0.0, 1.0, m + 2)[1:-1, None] * (goal - start)).ravel()
    x = np.clip(line + rng.uniform(-1, 1, family.n_var) * (family.upper - family.lower) / 20, family.lower,
                family.upper)
    fine = np.linspace(0.0, 1.0, 2001)
    polyline = family.points(x, fine)[0]
    fitted = fit(family, polyline, evaluations=0)
    assert np.all((fitted >= family.lower) & (fitted <= family.upper))
    gap = hausdorff(polyline, family.points(fitted, fine)[0])  # shapely's, through an index (conftest)
    assert gap < 1e-2 * SCENE.extent
    straight = np.array([SCENE.start, SCENE.goal])
    flat = family.points(fit(family, straight, evaluations=0), fine)[0]
    assert family.length(fit(family, straight, evaluations=0))[0] == pytest.approx(np.hypot(9.0, 7.0), rel=1e-6)
    assert shapely.hausdorff_distance(shapely.LineString(flat), shapely.LineString(straight)) < 1e-6


def test_no_wrap_where_a_free_fit_already_follows_its_polyline(monkeypatch) -> None:
    """Without obstacles the one polyline is the straight segment, its fit the straight curve: free and as long
    as the polyline, so it is not wrapped; the start is that curve."""
    calls: list[Any] = []
    monkeypatch.setattr(warm_start, "wrap", lambda *args: calls.append(args) or args[2])
    problem = curveplan.build_problem({"scenario": {"bounds": [0, 10, 0, 10], "start": [1, 1], "goal": [9, 8],
                                                    "obstacles": []}, "optimizer": {"name": "gwo"}})
    found = warm_start.starts(problem)
    assert calls == []
    assert len(found) == 1 and problem.evaluate(found).feasible[0]
    assert problem.family.length(found)[0] == pytest.approx(np.hypot(8.0, 7.0), rel=1e-6)


@pytest.mark.xdist_group("combination-1")
def test_wraps_only_of_polylines_shorter_than_the_best_free_start(monkeypatch, shared_fits) -> None:
    """A wrap is no shorter than its polyline, so a polyline at least as long as the shortest free start found
    before it (the fits, the earlier wraps) is not wrapped; the polylines are wrapped shortest first."""
    problem = _combination_1()
    wrapped: list[float] = []
    free: list[float] = []
    real = warm_start.wrap

    def wrap(family: Any, polyline: np.ndarray, x0: np.ndarray) -> np.ndarray:
        length = float(np.hypot(*np.diff(polyline, axis=0).T).sum())
        assert all(length < best for best in free)
        wrapped.append(length)
        out = real(family, polyline, x0)
        ev = problem.evaluate(out[None])
        if ev.feasible[0]:
            free.append(float(ev.length[0]))
        return out

    monkeypatch.setattr(warm_start, "wrap", wrap)
    paths = warm_start.start_paths(problem)
    fits = np.array([warm_start.fit(problem.family, p.polyline, evaluations=0) for p in paths])
    ev = problem.evaluate(fits)
    free.extend(ev.length[ev.feasible].tolist())
    warm_start.starts(problem)
    assert wrapped and wrapped == sorted(wrapped)
    assert len(wrapped) < len(paths)


@pytest.mark.xdist_group("combination-1")
def test_the_repairs_keep_to_their_budget(monkeypatch, shared_fits) -> None:
    """Among combination-1's obstacles every fit of the cubic collides; the repairs spend at most
    REPAIR_BUDGET evaluations in all (counted at the problem's own violations), the colliding starts shortest
    first, and what they return stays within the bounds."""
    monkeypatch.setattr(warm_start, "REPAIR_BUDGET", 150)
    problem = _combination_1()
    warm_start.start_paths(problem)  # the classes (which evaluate nothing) before counting
    counted, repairing = [0], [False]
    violations, repair = problem.violations, warm_start._repairs

    def counting(params: Any, test: str | None = None) -> np.ndarray:
        counted[0] += len(np.atleast_2d(params)) if repairing[0] else 0
        return violations(params, test)

    def repairs(*args: Any) -> Any:
        repairing[0] = True
        try:
            return repair(*args)
        finally:
            repairing[0] = False

    monkeypatch.setattr(problem, "violations", counting)
    monkeypatch.setattr(warm_start, "_repairs", repairs)
    out = warm_start.starts(problem)
    assert 0 < counted[0] <= 150
    assert np.all((out >= problem.lower) & (out <= problem.upper))


@pytest.mark.xdist_group("combination-1")
def test_the_same_problem_gives_the_same_starts(shared_fits) -> None:
    """Two problems built from one config get equal starts (nothing drawn at random, nothing timed): the
    homotopy classes, the wraps and the repairs computed again for each. The fits come from the worker's memo
    (shared_fits: 16 joint least-squares refinements, most of the cost); a fit computed twice from scratch is
    equal to itself, checked here on the shortest class's polyline."""
    one, two = _combination_1(), _combination_1()
    warm_start.homotopy_paths.cache_clear()
    first = warm_start.starts(one)
    warm_start.homotopy_paths.cache_clear()
    np.testing.assert_array_equal(first, warm_start.starts(two))
    polyline = warm_start.start_paths(two)[0].polyline
    np.testing.assert_array_equal(fit(one.family, polyline), fit(two.family, polyline))


def _no_classes(*args: Any) -> Any:
    """A stand-in for warm_start.homotopy_paths that says the classes were searched."""
    raise AssertionError("the classes were searched")


def test_a_free_straight_route_is_the_one_start_and_no_class_is_searched(monkeypatch) -> None:
    """Where the straight segment keeps the clearance, no route is shorter: the warm start is the family's
    straight curve alone, found without the homotopy classes (which would cost the most on a large map)."""
    monkeypatch.setattr(warm_start, "homotopy_paths", _no_classes)
    scenario = {"bounds": [0, 10, 0, 10], "start": [1, 1], "goal": [9, 8],
                "obstacles": [{"kind": "circle", "center": [2.0, 7.0], "radius": 1.0},
                              {"kind": "rectangle", "x": [6.0, 9.0], "y": [1.0, 3.0]}]}
    for family in ({"family": "bezier"}, {"family": "bspline", "control_points": 6}):
        problem = curveplan.build_problem({"scenario": scenario, "path": family, "optimizer": {"name": "gwo"}})
        found = warm_start.starts(problem)
        assert len(found) == 1 and problem.evaluate(found).feasible[0]
        assert problem.family.length(found)[0] == pytest.approx(np.hypot(8.0, 7.0), rel=1e-9)
    # a circle on the segment: the classes are searched (here: refused by the stand-in)
    scenario["obstacles"].append({"kind": "circle", "center": [5.0, 4.5], "radius": 0.5})
    problem = curveplan.build_problem({"scenario": scenario, "optimizer": {"name": "gwo"}})
    with pytest.raises(AssertionError, match="classes were searched"):
        warm_start.starts(problem)


def test_a_straight_route_through_a_thin_wall_between_samples_is_not_the_start(monkeypatch) -> None:
    """With the samples test a straight curve may slip through a thin wall between two samples: it passes that
    test, fails the verification, and is not taken as the one start (the classes are searched)."""
    monkeypatch.setattr(warm_start, "homotopy_paths", _no_classes)
    scenario = {"bounds": [0, 10, 0, 10], "start": [1, 1], "goal": [9, 8],
                "obstacles": [{"kind": "rectangle", "x": [5.0, 5.001], "y": [3.0, 6.0]}]}
    problem = curveplan.build_problem({"scenario": scenario, "path": {"samples": 20},
                                       "checker": {"test": "samples"}, "optimizer": {"name": "gwo"}})
    ends = np.array([scenario["start"], scenario["goal"]], dtype=float)
    straight = warm_start.fit(problem.family, ends)[None]
    assert problem.evaluate(straight).feasible[0] and not problem.verify(straight)[0][0]
    with pytest.raises(AssertionError, match="classes were searched"):
        warm_start.starts(problem)


@given(st.lists(st.tuples(st.integers(-20, 20), st.integers(-20, 20)), min_size=2, max_size=12))
def test_turn_changes_count_the_sign_changes_of_the_turns(points) -> None:
    """The turning direction changes of a polyline, from the bends' outer normals, are the sign changes of the
    cross products of its consecutive segments (a left turn positive), on integer polylines with no straight
    or reversing vertex."""
    line = np.array(points, dtype=float)
    d1, d2 = line[1:-1] - line[:-2], line[2:] - line[1:-1]
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    assume(np.all(cross != 0))
    turns = np.sign(cross)
    assert warm_start.turn_changes(line, 40.0) == int(np.count_nonzero(turns[1:] != turns[:-1]))


def test_no_wrap_of_a_polyline_that_turns_back_and_forth_beyond_the_family(monkeypatch) -> None:
    """A polyline weaving left and right (5 changes of its turns) is not wrapped for the cubic Bezier (2 free
    control points: at most 2 changes), and is for the 6-point B-spline (at most 6); a polyline that turns
    one way is wrapped for both. The fit given collides (a wall across the straight segment), so no other
    rule skips the wrap."""
    from curveplan.shortest_path import ShortestPath

    calls: list[np.ndarray] = []
    monkeypatch.setattr(warm_start, "wrap", lambda family, polyline, x0: calls.append(polyline) or x0)
    weave = np.array([[0.5, 1.0], *[[1.0 + i, 4.0 + (i % 2)] for i in range(8)], [9.5, 8.0]])
    bend = np.array([[0.5, 1.0], [2.0, 6.0], [9.5, 8.0]])
    assert warm_start.turn_changes(weave, 10.0) == 5 and warm_start.turn_changes(bend, 10.0) == 0
    for path, wrapped in ({"family": "bezier"}, [bend]), ({"family": "bspline", "control_points": 6}, [weave, bend]):
        calls.clear()
        problem = curveplan.build_problem({
            "scenario": {"bounds": [0, 10, 0, 10], "start": [0.5, 1.0], "goal": [9.5, 8.0],
                         "obstacles": [{"kind": "rectangle", "x": [4.75, 5.25], "y": [1.5, 7.5]}]},
            "path": path, "optimizer": {"name": "gwo"}})
        straight = fit(problem.family, np.array([SCENE.start, SCENE.goal]), 0)[None]
        assert not problem.evaluate(straight).feasible[0]
        paths = [ShortestPath(float(np.hypot(*np.diff(p, axis=0).T).sum()), p) for p in (bend, weave)]
        warm_start._wraps(problem, sorted(paths, key=lambda p: p.length), np.repeat(straight, 2, axis=0))
        assert sorted(len(c) for c in calls) == sorted(len(w) for w in wrapped)
