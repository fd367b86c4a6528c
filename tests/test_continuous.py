"""The continuous feasibility test (``[checker] test = "continuous"``): conservative and tight against an
independent dense reference (shapely distances to a 20,001-point polyline, benchmarks/continuous_differential.py),
in agreement with the verification, and the bounds as a wall."""

from __future__ import annotations

import importlib.util
import pathlib
import sys

import fcl  # noqa: F401 - required: a broken install fails here, it is not skipped
import numpy as np
import pytest
from conftest import builtin_plugins
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import curveplan

_spec = importlib.util.spec_from_file_location(
    "continuous_differential", pathlib.Path(__file__).parents[1] / "benchmarks" / "continuous_differential.py")
differential = sys.modules.setdefault("continuous_differential", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(differential)

SIMPLE = [k for k in differential.SCENES if k not in differential.CURVED]


def _assert_sound(counts, both_sides: bool = True) -> None:
    assert counts.accepted_below_required == 0, counts
    assert counts.rejected_with_tolerance_to_spare == 0, counts
    assert counts.accepted_not_verified == 0, counts
    assert counts.accepted < counts.routes and (counts.accepted > 0 or not both_sides), counts


@pytest.mark.parametrize("checker", differential.CHECKERS)
@pytest.mark.parametrize("kind", SIMPLE)
def test_conservative_and_tight_against_a_dense_reference(kind, checker):
    # 40 routes (fcl 20) per kind and checker here; benchmarks/continuous_differential.py runs thousands
    _assert_sound(differential.run(kind, checker, 20 if checker == "fcl" else 40, seed=1), kind != "thin-wall")


@pytest.mark.parametrize("checker", ["analytic", "shapely"])
@pytest.mark.parametrize("kind", differential.CURVED)
def test_conservative_and_tight_on_curved_kinds(kind, checker):
    counts = differential.run(kind, checker, 6, seed=2)
    assert counts.accepted_below_required == counts.rejected_with_tolerance_to_spare == 0, counts
    assert counts.accepted_not_verified == 0, counts


def test_the_samples_test_misses_the_thin_wall_and_the_continuous_test_does_not():
    counts = differential.run("thin-wall", "analytic", 60, seed=3)
    assert counts.samples_accepted_below_required > 0 and counts.accepted_below_required == 0


def _problem(family: dict, test: str = "continuous", **scenario) -> curveplan.RouteProblem:
    table = {"bounds": [0, 10, 0, 10], "start": [1, 2], "goal": [9, 2],
             "obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1.0}], **scenario}
    return curveplan.build_problem(curveplan.load_config(
        {"scenario": table, "path": family, "checker": {"test": test}, "optimizer": {"name": "ga"}},
        plugins=builtin_plugins()))


def test_the_readme_route_that_reaches_y_31_leaves_the_world():
    """A route that climbs to y = 31 in a 10 x 10 world is feasible by the samples test only."""
    problem = _problem({"family": "bezier"})
    X = [3.0, 41.0, 7.0, 41.0]  # y(1/2) = 2 + 0.75 x (41 - 2) = 31.25
    assert problem.family.points(X, np.array([0.5]))[0, 0, 1] == pytest.approx(31.25)
    ev = problem.assess(X)
    assert ev.samples_feasible[0] and not ev.continuous_feasible[0] and not ev.feasible[0]
    assert not ev.verified[0] and ev.per_obstacle[0].all()  # no obstacle is hit: the bounds row is not one
    assert problem.violations(X)[0, 1].any()  # rows: the circle, then the bounds


@pytest.mark.parametrize("margin, feasible", [(-0.01, False), (-1e-9, False), (0.01, True)])
def test_a_route_along_the_bounds(margin, feasible):
    """Start and goal at y = 1, both control points at y = 1/3: the lowest point is y(1/2) = 0.5; the lowest
    wall lies *margin* below it (above it for a negative margin: the route leaves the world)."""
    problem = _problem({"family": "bezier"}, start=[1, 1], goal=[9, 1], bounds=[0, 10, 0.5 - margin, 10])
    X = [3.0, 1.0 / 3.0, 7.0, 1.0 / 3.0]
    assert problem.family.points(X, np.array([0.5]))[0, 0, 1] == pytest.approx(0.5, abs=1e-15)
    assert problem.evaluate(X).feasible[0] == feasible
    assert problem.verify(X)[0][0] == feasible
    assert _problem({"family": "bezier"}, "samples", start=[1, 1], goal=[9, 1],
                    bounds=[0, 10, 0.5 - margin, 10]).evaluate(X).feasible[0]  # the paper's test ignores bounds


def test_a_start_on_the_bounds_is_a_config_error_in_continuous_mode():
    with pytest.raises(curveplan.ConfigError, match="scenario.start: .*lies on the bounds"):
        _problem({"family": "bezier"}, start=[0, 2])
    assert _problem({"family": "bezier"}, "samples", start=[0, 2]).test == "samples"


def test_a_degree_one_spline_needs_samples_at_its_knots():
    with pytest.raises(curveplan.ConfigError, match="checker.test: a degree-1 B-spline"):
        _problem({"family": "bspline", "degree": 1, "control_points": 2, "samples": 701})
    assert _problem({"family": "bspline", "degree": 1, "control_points": 2, "samples": 700}).test == "continuous"


def test_violations_are_per_piece_with_a_bounds_row_and_a_curvature_row():
    problem = curveplan.build_problem({
        "scenario": {"bounds": [0, 10, 0, 10], "start": [1, 2], "goal": [9, 2],
                     "obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1.0}]},
        "path": {"samples": 50}, "objective": {"max_curvature": 0.5}, "optimizer": {"name": "ga"}})
    X = np.array([[3.0, 2.0, 7.0, 2.0], [3.0, 41.0, 7.0, 41.0]])
    v = problem.violations(X)
    assert v.shape == (2, 3, 49)  # rows: the circle, the bounds, the curvature limit
    assert not v[0].any() and v[1, 1].any() and not v[1, 0].any()
    assert problem.violations(X, "samples").shape == (2, 2, 50)  # the circle and the curvature limit


FAMILIES = [({"family": "bezier"}, 4), ({"family": "bezier", "degree": 5}, 8),
            ({"family": "polynomial", "a4": [-0.002, 0.002], "a3": [-0.03, 0.03], "a2": [-0.3, 0.3]}, 3),
            ({"family": "bspline", "control_points": 4}, 8), ({"family": "bspline", "degree": 2}, 8)]


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(FAMILIES), hnp.arrays(float, (100, 8), elements=st.floats(0.0, 1.0)),
       st.sampled_from([0.0, 0.3]), st.sampled_from([40, 700]))
def test_every_route_the_continuous_test_accepts_is_verified(family, unit, clearance, samples):
    """Over random routes (some grazing the circle or the bounds), for every family: feasible implies
    verified, and the continuous verdict implies the samples verdict."""
    path, k = family
    problem = curveplan.build_problem({
        "scenario": {"bounds": [0, 10, 0, 10], "start": [1, 2], "goal": [9, 2],
                     "obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1.0}]},
        "path": {**path, "samples": samples}, "objective": {"clearance": clearance}, "optimizer": {"name": "ga"}})
    X = problem.lower + unit[:, :k] * (problem.upper - problem.lower)
    ev = problem.assess(X)
    assert np.array_equal(ev.feasible, ev.continuous_feasible)
    assume(ev.feasible.any())  # the property needs feasible routes to say something
    assert ev.verified[ev.feasible].all()
    assert ev.samples_feasible[ev.feasible].all()


def test_the_paper_scenes_are_tested_by_chords_of_several_samples():
    """The stride is 2 or 3 at the paper's scenes (docs/checkers.md), so the differential tests above
    exercise chords that span several samples."""
    for name in ("demo/five-obstacles", "paper/triangle", "paper/combination-1"):
        problem = curveplan.build_problem({"scenario": {"name": name}, "optimizer": {"name": "ga"}})
        ends = problem._chord_ends
        assert problem.chord_stride in (2, 3), name
        assert ends[0] == 0 and ends[-1] == problem.family.samples - 1 and np.diff(ends).max() == problem.chord_stride


def test_a_route_is_judged_alone_as_within_any_population():
    """The stride is the problem's, not the population's: each route's rows are the same alone, and routes
    whose chords need refinement do not change their neighbours'."""
    problem = curveplan.build_problem({"scenario": {"name": "demo/five-obstacles"},
                                       "objective": {"max_curvature": 2.0}, "optimizer": {"name": "ga"}})
    rng = np.random.default_rng(4)
    X = rng.uniform(problem.lower, problem.upper, (40, problem.n_var))
    X[:5] = rng.uniform(-40.0, 50.0, (5, problem.n_var))  # wild curves, whose chords are refined
    h = problem.chord_stride / (problem.family.samples - 1)
    assert (h * h / 8.0 * problem.family._acceleration_bound(X[:5]) > problem.chord_budget).all()
    together = problem.violations(X)
    assert together.shape[1:] == (7, len(problem._chord_ends) - 1)  # five obstacles, bounds, curvature
    for i in range(len(X)):
        assert np.array_equal(problem.violations(X[i:i + 1])[0], together[i]), i


def test_the_curvature_row_holds_where_any_sample_of_the_chord_bends_too_sharply():
    problem = curveplan.build_problem({"scenario": {"name": "demo/five-obstacles"},
                                       "objective": {"max_curvature": 1.0}, "optimizer": {"name": "ga"}})
    X = np.random.default_rng(5).uniform(problem.lower, problem.upper, (30, problem.n_var))
    bent = problem.family.curvature(X) > 1.0  # (P, n) per sample
    ends = problem._chord_ends
    expected = np.array([[bent[p, ends[j]:ends[j + 1] + 1].any() for j in range(len(ends) - 1)]
                         for p in range(len(X))])
    assert problem.chord_stride > 1 and expected.any() and not expected.all()
    assert np.array_equal(problem.violations(X)[:, -1], expected)


def test_a_degree_one_spline_is_tested_by_chords_that_end_at_its_knots():
    """Straight pieces have no |P''|, so the stride is the largest; the chords still end at the kinks. A
    route whose kink lies just inside the circle is infeasible; every feasible route is verified."""
    problem = _problem({"family": "bspline", "degree": 1, "control_points": 2, "samples": 700})
    assert problem.chord_stride == 8  # problem.MAX_STRIDE
    assert {0, 233, 466, 699} <= set(problem._chord_ends.tolist())  # the knots: t = 0, 1/3, 2/3, 1
    assert np.diff(problem._chord_ends).max() <= 8
    kink = [5.0, 4.001, 8.0, 3.0]  # the first kink 0.001 inside the circle of radius 1 about (5, 5)
    assert not problem.evaluate(kink).feasible[0] and problem.evaluate([5.0, 3.99, 8.0, 3.0]).feasible[0]
    X = np.random.default_rng(6).uniform(problem.lower, problem.upper, (200, problem.n_var))
    ev = problem.assess(X)
    assert ev.feasible.any() and not ev.feasible.all() and ev.verified[ev.feasible].all()
