"""Path families against independent references: the B-spline family against scipy's BSpline built
directly, the degree-n Bezier against de Casteljau's algorithm, lengths against adaptive quadrature,
curvature against circles; and the demo/slalom scenario that tells the two families apart."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from conftest import builtin_plugins
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.integrate import quad
from scipy.interpolate import BSpline

import curveplan
from curveplan import ConfigError, Scenario
from curveplan.config import OptimizerSpec
from curveplan.run import run_optimizer
from curveplan_builtins.paths.bezier import Bezier
from curveplan_builtins.paths.bspline import BSplinePath

SCENE = Scenario(name="test", bounds=(-5.0, 15.0, -5.0, 15.0), start=(0.5, 1.0), goal=(9.0, 8.0))


def reference_knots(n_control: int, degree: int) -> np.ndarray:
    """Clamped uniform knots written out independently of the plugin."""
    spans = n_control - degree
    return np.r_[[0.0] * degree, np.arange(spans + 1) / spans, [1.0] * degree]


def reference_spline(params: np.ndarray, degree: int, scenario: Scenario = SCENE) -> BSpline:
    control = np.vstack([scenario.start, np.reshape(params, (-1, 2)), scenario.goal])
    return BSpline(reference_knots(len(control), degree), control, degree)


def coordinates(shape: tuple[int, ...]) -> st.SearchStrategy[np.ndarray]:
    """Arrays of control-point coordinates in [-5, 15], drawn by hypothesis (so that failures shrink)."""
    return hnp.arrays(float, shape, elements=st.floats(-5.0, 15.0))


def spline_case(draw: st.DrawFn) -> tuple[int, int, np.ndarray]:
    degree = draw(st.integers(1, 5))
    free = draw(st.integers(max(1, degree - 1), 8))
    return degree, free, draw(coordinates((3, 2 * free)))


spline_cases = st.composite(spline_case)


@settings(max_examples=40, deadline=None)
@given(spline_cases())
def test_bspline_points_match_scipy(case):
    degree, free, params = case
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=free, degree=degree), samples=57)
    got = family.points(params)
    for p in range(len(params)):
        np.testing.assert_allclose(got[p], reference_spline(params[p], degree)(family.t), atol=1e-10)
    # the curve is clamped: it starts at the start and ends at the goal
    np.testing.assert_allclose(got[:, 0], np.broadcast_to(SCENE.start, (3, 2)), atol=1e-12)
    np.testing.assert_allclose(got[:, -1], np.broadcast_to(SCENE.goal, (3, 2)), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(spline_cases(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=9))
def test_bspline_derivatives_match_scipy_derivative(case, ts):
    degree, free, params = case
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=free, degree=degree), samples=31)
    interior = reference_knots(free + 2, degree)[degree + 1: -degree - 1]
    for t in (np.asarray(ts), None):
        tt = family.t if t is None else t
        # the degree-th derivative jumps at the interior knots, where either side is right: skip those
        off_knot = np.all(np.abs(tt[:, None] - interior[None, :]) > 1e-9, axis=1)
        for order in range(1, degree + 2):
            keep = off_knot if order == degree else np.ones(len(tt), bool)
            got = family.derivative(params, t, order)
            for p in range(len(params)):
                ref = reference_spline(params[p], degree)
                want = ref.derivative(order)(tt) if order <= degree else np.zeros((len(tt), 2))
                np.testing.assert_allclose(got[p][keep], want[keep], atol=1e-9 * max(1.0, np.abs(want).max()))


@settings(max_examples=15, deadline=None)
@given(st.integers(2, 4), coordinates((8,)))
def test_bspline_length_matches_quadrature(degree, params):
    free = 4
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=free, degree=degree), samples=701)
    speed = reference_spline(params, degree).derivative()
    knots = np.unique(reference_knots(free + 2, degree))
    want = sum(quad(lambda t: np.hypot(*speed(t)), a, b, epsabs=1e-11, epsrel=1e-11)[0]
               for a, b in zip(knots[:-1], knots[1:]))
    # Simpson on 701 samples of a speed that is only piecewise smooth (kinks at knots, near-cusps of random
    # curves): agreement to 1e-4 relative
    assert family.length(params)[0] == pytest.approx(want, rel=1e-4)


@settings(max_examples=15, deadline=None)
@given(st.integers(1, 6), st.sampled_from([50, 700]), st.data())
def test_degree_one_length_is_the_polygons(free, samples, data):
    # a degree-1 B-spline's speed jumps at its knots, which these sample counts miss: the length is the
    # quadrature of each piece (one per knot span), to rounding, not Simpson's rule across the jumps
    params = data.draw(coordinates((2 * free,)))
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=free, degree=1), samples=samples)
    speed = reference_spline(params, 1).derivative()
    knots = np.unique(reference_knots(free + 2, 1))
    want = sum(quad(lambda t: np.hypot(*speed(t)), a, b, epsabs=1e-12)[0] for a, b in zip(knots[:-1], knots[1:]))
    assert family.length(params)[0] == pytest.approx(want, rel=1e-12, abs=1e-12)


@settings(max_examples=20, deadline=None)
@given(spline_cases())
def test_bspline_acceleration_bound_holds(case):
    degree, free, params = case
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=free, degree=degree), samples=31)
    fine = np.linspace(0.0, 1.0, 4001)
    accel = np.linalg.norm(family.derivative(params, fine, 2), axis=-1).max(axis=1)
    assert np.all(accel <= family.acceleration_bound(params) * (1 + 1e-12) + 1e-9)


def test_bspline_control_points_and_variables():
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=3, degree=2), samples=11)
    assert family.variables == ("C1x", "C1y", "C2x", "C2y", "C3x", "C3y")
    np.testing.assert_array_equal(family.lower, [-5.0] * 6)
    np.testing.assert_array_equal(family.upper, [15.0] * 6)
    x = np.arange(6.0)
    np.testing.assert_array_equal(family.control_points(x)[0],
                                  [SCENE.start, [0, 1], [2, 3], [4, 5], SCENE.goal])


def test_degree_one_polyline_is_exact():
    # a degree-1 B-spline is its control polygon; the verification polyline must contain every corner
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=2, degree=1), samples=50)
    x = np.array([9.0, 1.0, 0.5, 8.0])
    poly = family.polyline(x, 1e-6)[0]
    for corner in family.control_points(x)[0]:
        assert np.min(np.linalg.norm(poly - corner, axis=1)) < 1e-12


@pytest.mark.parametrize("options, key", [
    ({"degree": 0}, "degree"),
    ({"degree": 5, "control_points": 3}, "control_points"),
    ({"control_points": 0, "degree": 1}, "control_points"),
])
def test_bspline_options_are_checked(options, key):
    with pytest.raises(ConfigError) as err:
        BSplinePath.Options(**options)
    assert err.value.key == key


def test_bspline_options_through_config():
    with pytest.raises(ConfigError, match="path.control_points"):
        curveplan.load_config({"scenario": {"name": "demo/slalom"}, "optimizer": {"name": "ga"},
                               "path": {"family": "bspline", "degree": 4, "control_points": 2}})


def de_casteljau(control: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points (n_t, d) of the Bezier curve with *control* (n + 1, d), by repeated linear interpolation."""
    pts = np.repeat(control[None], len(t), axis=0)
    tt = t[:, None, None]
    while pts.shape[1] > 1:
        pts = (1.0 - tt) * pts[:, :-1] + tt * pts[:, 1:]
    return pts[:, 0]


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 7).flatmap(lambda d: st.tuples(st.just(d), coordinates((2, 2 * (d - 1))))))
def test_bezier_degree_n_matches_de_casteljau(case):
    degree, params = case
    family = Bezier(SCENE, Bezier.Options(degree=degree), samples=41)
    got = family.points(params)
    for p in range(2):
        control = np.vstack([SCENE.start, params[p].reshape(-1, 2), SCENE.goal])
        np.testing.assert_allclose(got[p], de_casteljau(control, family.t), atol=1e-10)


def test_curvature_of_quarter_circle_bezier():
    # the standard cubic approximation of a quarter circle (handle k = 0.5523 r) bends within 2.5% of 1/r
    r = 3.0
    scene = Scenario(name="arc", bounds=(-10.0, 10.0, -10.0, 10.0), start=(r, 0.0), goal=(0.0, r))
    family = Bezier(scene, samples=201)
    kappa = family.curvature([r, 0.5523 * r, 0.5523 * r, r])[0]
    np.testing.assert_allclose(kappa, 1.0 / r, rtol=0.025)


def test_curvature_of_semicircle_bspline():
    # a cubic B-spline with 10 free control points fitted (least squares) to a half circle of radius r
    r = 3.0
    scene = Scenario(name="arc", bounds=(-10.0, 10.0, -10.0, 10.0), start=(r, 0.0), goal=(-r, 0.0))
    family = BSplinePath(scene, BSplinePath.Options(control_points=10), samples=401)
    basis = family.basis(None)
    target = r * np.c_[np.cos(np.pi * family.t), np.sin(np.pi * family.t)]
    rhs = target - np.outer(basis[:, 0], scene.start) - np.outer(basis[:, -1], scene.goal)
    inner, *_ = np.linalg.lstsq(basis[:, 1:-1], rhs, rcond=None)
    kappa = family.curvature(inner.ravel())[0]
    np.testing.assert_allclose(kappa, 1.0 / r, rtol=0.02)


# --- demo/slalom ----------------------------------------------------------------------------------------

#: a cubic B-spline route through demo/slalom with 4 free control points; clearance about 0.79.
SLALOM_ROUTE = [4.6, 10.0, 2.6, 1.6, 7.5, 2.6, 5.2, 10.0]


def slalom_problem(path: dict, test: str = "continuous") -> curveplan.RouteProblem:
    return curveplan.build_problem(curveplan.load_config(
        {"scenario": {"name": "demo/slalom"}, "path": path, "checker": {"test": test}, "optimizer": {"name": "ga"}},
        plugins=builtin_plugins()))


def test_slalom_known_bspline_route_is_free():
    problem = slalom_problem({"family": "bspline", "control_points": 4})
    ev = problem.evaluate(SLALOM_ROUTE)
    assert ev.feasible[0] and ev.fitness[0] == pytest.approx(1.0 / ev.length[0])
    # independent check of the continuous curve: shapely distance of a fine polyline to the walls
    line = shapely.LineString(problem.family.points(SLALOM_ROUTE, np.linspace(0.0, 1.0, 20001))[0])
    walls = [shapely.box(2.5, -1.0, 3.0, 6.0), shapely.box(4.75, 4.0, 5.25, 11.0), shapely.box(7.0, -1.0, 7.5, 6.0)]
    assert min(line.distance(w) for w in walls) > 0.7


def test_slalom_straight_segment_collides():
    # a degree-1 spline with its free point on the segment is the straight route from start to goal
    problem = slalom_problem({"family": "bspline", "control_points": 1, "degree": 1, "samples": 701})
    ev = problem.evaluate([5.0, 5.0])
    assert not ev.feasible[0]
    assert ev.per_obstacle[0].tolist() == [0, 0, 0]


@settings(max_examples=30, deadline=None)
@given(hnp.arrays(float, (50, 4), elements=st.floats(0.0, 1.0)))
def test_slalom_no_cubic_bezier_passes(unit):
    # the samples test: a route that fails it fails the continuous test too (a stronger statement, cheaper)
    problem = slalom_problem({"family": "bezier"}, test="samples")
    X = problem.lower + unit * (problem.upper - problem.lower)
    assert not problem.evaluate(X).feasible.any()


@pytest.mark.parametrize("name", ["ga", "gwo", "de"])
def test_slalom_optimizers_find_no_cubic_bezier(name):
    config = curveplan.load_config({"scenario": {"name": "demo/slalom"}, "path": {"family": "bezier"},
                                    "objective": {"constraint": "graded"},
                                    "optimizer": {"name": name, "population": 50, "iterations": 200, "seed": 3}})
    problem = curveplan.build_problem(config)
    result, _ = run_optimizer(problem, config.optimizers[0])
    assert result.nit == 200 and result.nfev <= 50 * 201 and not result.success


def test_slalom_bspline_is_found():
    config = curveplan.load_config({"scenario": {"name": "demo/slalom"},
                                    "path": {"family": "bspline", "control_points": 4},
                                    "objective": {"constraint": "graded"},
                                    "optimizer": {"name": "de", "population": 40, "iterations": 200}})
    problem = curveplan.build_problem(config)
    spec = config.optimizers[0]
    # any() stops at the first seed that finds one (today the first)
    assert any(run_optimizer(problem, OptimizerSpec(name=spec.name, cls=spec.cls, options=spec.options,
                                                    budget=spec.budget, seed=seed))[0].success for seed in range(6))
