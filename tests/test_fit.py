"""curveplan.fit.fit: a curve of each family, sampled as a polyline, is fitted back to its own decision
variables; a straight polyline gives the straight curve; fits stay in the bounds; the generic least-squares
default agrees with the linear families' exact solves; polylines fitted together (fit_all) are each fitted
as alone, for a family affine in its variables and for one that is not."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from conftest import hausdorff
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from curveplan import PathFamily, Scenario
from curveplan.fit import fit, fit_all
from curveplan.refinement import Curves, nearest
from curveplan_builtins.paths.bezier import Bezier
from curveplan_builtins.paths.bspline import BSplinePath
from curveplan_builtins.paths.polynomial import Polynomial

SCENE = Scenario(name="test", bounds=(0.0, 10.0, 0.0, 10.0), start=(0.5, 1.0), goal=(9.5, 8.0))


class GenericBezier(Bezier):
    """The Bezier family with the contract's generic fit (scipy's least_squares) instead of its linear solve."""

    name = "generic-bezier"
    _fit = PathFamily._fit


class WarpedBezier(Bezier):
    """A cubic Bezier whose control points are a smooth, monotone, non-affine function of its decision
    variables (c = x + (x - 5)^2 / 50 on each coordinate), with the contract's generic fit: the fits take
    forward differences, not the affine families' exact slopes."""

    name = "warped-bezier"
    _fit = PathFamily._fit

    def _warped(self, params: np.ndarray) -> np.ndarray:
        return params + (params - 5.0) ** 2 / 50.0

    def _points(self, params: np.ndarray, t: np.ndarray | None) -> np.ndarray:
        return super()._points(self._warped(params), t)

    def _derivative(self, params: np.ndarray, t: np.ndarray | None, order: int) -> np.ndarray:
        return super()._derivative(self._warped(params), t, order)


FAMILIES = {
    "bezier": lambda: Bezier(SCENE, Bezier.Options(degree=3), samples=201),
    "bezier-5": lambda: Bezier(SCENE, Bezier.Options(degree=5), samples=201),
    "bspline-6": lambda: BSplinePath(SCENE, BSplinePath.Options(control_points=6), samples=201),
    "bspline-quadratic": lambda: BSplinePath(SCENE, BSplinePath.Options(control_points=4, degree=2), samples=201),
    "polynomial": lambda: Polynomial(SCENE, Polynomial.Options(), samples=201),
    "generic-bezier": lambda: GenericBezier(SCENE, Bezier.Options(degree=3), samples=201),
}


def _moderate(family: PathFamily, offsets: np.ndarray) -> np.ndarray:
    """Decision variables of a curve without loops: control points spread along the start-goal line, moved
    by *offsets* in [-1, 1] times a twentieth of the box; the polynomial's coefficients, a tenth of their range
    around 0."""
    span = family.upper - family.lower
    if isinstance(family, Polynomial):
        return offsets[: family.n_var] * span / 20
    m = family.n_var // 2
    start, goal = np.asarray(SCENE.start), np.asarray(SCENE.goal)
    line = (start + np.linspace(0.0, 1.0, m + 2)[1:-1, None] * (goal - start)).ravel()
    return np.clip(line + offsets[: family.n_var] * span / 20, family.lower, family.upper)


@pytest.mark.parametrize("name", list(FAMILIES))
@settings(max_examples=6, deadline=None)
@given(offsets=hnp.arrays(float, 12, elements=st.floats(-1.0, 1.0)))
def test_a_curve_of_the_family_is_fitted_back_to_itself(name, offsets) -> None:
    """The fitted curve is the sampled one: their Hausdorff distance (shapely's, on fine samplings of both) is
    within a thousandth of the box's diagonal. Where the control points are nearly collinear, other control
    points along the same line give the same curve, so the decision variables are compared only through the
    curve; the polynomial's coefficients are identifiable and compared directly."""
    family = FAMILIES[name]()
    x = _moderate(family, offsets)
    fine = np.linspace(0.0, 1.0, 4001)
    # the polyline's vertices are equally spaced in t, not in arc length: the fit must find the parameters
    polyline = family.points(x, fine)[0]
    fitted = fit(family, polyline)
    # compared on 2,001 samples of each (conftest's hausdorff: shapely's Hausdorff distance through an index);
    # the vertex spacing, about 2.5e-4 of the extent, is far below the tolerance
    check = fine[::2]
    gap = hausdorff(family.points(x, check)[0], family.points(fitted, check)[0])
    assert gap < 1e-3 * SCENE.extent
    if isinstance(family, Polynomial):
        np.testing.assert_allclose(fitted, x, atol=1e-6 * np.max(family.upper - family.lower))


#: Curves the fit once failed to fit back to themselves (issue 21; hypothesis found them): local minima with a
#: control point at the bound (the B-splines, whose curves ran on past the goal and back along the line of their
#: last control points: both with scipy's least_squares, the second also with the first version of its
#: replacement) and parameters u stuck at local foot points (the polynomials: the first with least_squares,
#: the second with the replacement's first version).
FAILED_BEFORE = [("bspline-6", [-0.5, 1.0, 0.25, -0.5, 0.0, -0.5, -0.5, -0.5, -0.5, -0.5, -0.5, -0.5]),
                 ("bspline-6", [0.0, 1.0, 0.25, -0.5, 0.0, -0.5, -0.5, -0.5, -0.5, -0.5, -0.5, -0.5]),
                 ("polynomial", [-0.96664632, -0.50650432, 0.72252506]),
                 ("polynomial", [-0.69730814, -0.90386067, -0.12834802])]


@pytest.mark.parametrize(("name", "offsets"), FAILED_BEFORE)
def test_curves_that_ended_in_local_minima_are_fitted_back_to_themselves(name, offsets) -> None:
    test_a_curve_of_the_family_is_fitted_back_to_itself.hypothesis.inner_test(
        name, np.pad(np.asarray(offsets, dtype=float), (0, 12 - len(offsets))))


def _squared_distances(family: PathFamily, x: np.ndarray, targets: np.ndarray) -> float:
    """The sum of the targets' squared distances to the curve of *x* (shapely's, to 4,001 of its points)."""
    curve = shapely.LineString(family.points(x, np.linspace(0.0, 1.0, 4001))[0])
    return float((shapely.distance(shapely.points(targets), curve) ** 2).sum())


@pytest.mark.parametrize("name", ["bezier", "bspline-6", "polynomial", "generic-bezier"])
def test_the_fit_is_a_local_minimum_of_the_targets_distances(name) -> None:
    """Fitted to a polyline with two sharp bends (which no curve of the family follows), the fit's targets
    (the polyline's points at equal arc-length shares) are no nearer, in the sum of squares, to any curve
    whose decision variables differ from the fit's by 1% of their range along one of them (or along a
    random direction): a local minimum, within the bounds, of the least-squares problem the fit solves."""
    from curveplan.fit import FIT_POINTS, arc_length_points

    family = FAMILIES[name]()
    polyline = np.array([SCENE.start, (2.0, 7.0), (8.0, 3.0), SCENE.goal])
    fitted = fit(family, polyline)
    targets = arc_length_points(polyline, np.linspace(0.0, 1.0, FIT_POINTS))
    best = _squared_distances(family, fitted, targets)
    span = family.upper - family.lower
    directions = np.vstack([np.eye(family.n_var), np.random.default_rng(0).normal(size=(4, family.n_var))])
    for direction in directions:
        for sign in (1.0, -1.0):
            moved = np.clip(fitted + sign * 0.01 * span * direction, family.lower, family.upper)
            assert _squared_distances(family, moved, targets) >= best * (1.0 - 1e-9)


@pytest.mark.parametrize("name", list(FAMILIES))
def test_a_straight_polyline_gives_the_straight_curve(name) -> None:
    family = FAMILIES[name]()
    fitted = fit(family, np.array([SCENE.start, SCENE.goal]))
    straight = float(np.hypot(*np.subtract(SCENE.goal, SCENE.start)))
    assert family.length(fitted)[0] == pytest.approx(straight, rel=1e-6)
    points = family.points(fitted, np.linspace(0.0, 1.0, 101))[0] - SCENE.start
    direction = np.subtract(SCENE.goal, SCENE.start) / straight
    np.testing.assert_allclose(points[:, 0] * direction[1] - points[:, 1] * direction[0], 0.0, atol=1e-6)


@pytest.mark.parametrize("name", list(FAMILIES))
def test_fits_stay_in_the_bounds(name) -> None:
    family = FAMILIES[name]()
    far = np.array([SCENE.start, (5.0, 60.0), SCENE.goal])  # far above the box
    fitted = fit(family, far)
    assert fitted.shape == (family.n_var,)
    assert np.all(fitted >= family.lower) and np.all(fitted <= family.upper)
    # the box, not the polyline, bounds it
    assert np.any(np.isclose(fitted, family.lower, atol=1e-6) | np.isclose(fitted, family.upper, atol=1e-6))


def test_bad_polylines_are_refused() -> None:
    family = FAMILIES["bezier"]()
    for bad, message in (([[1.0, 2.0]], "shape"), ([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], "shape"),
                         ([[1.0, np.nan], [2.0, 3.0]], "finite"), ([[1.0, 2.0], [1.0, 2.0]], "no length")):
        with pytest.raises(ValueError, match=message):
            fit(family, bad)


@pytest.mark.parametrize("name", ["bezier", "polynomial", "warped-bezier"])  # the B-spline: as the Bezier, dearer
def test_polylines_fitted_together_are_each_fitted_back_to_itself(name) -> None:
    """Two curves of the family sampled as polylines and one polyline with sharp bends (which takes other
    steps, restarts and starts), fitted together: each curve's fit is that curve again (Hausdorff distance,
    shapely's, within a thousandth of the diagonal), and the bent polyline's fit is its fit alone, to 1e-6 of
    the range."""
    family = WarpedBezier(SCENE, Bezier.Options(degree=3), samples=201) if name == "warped-bezier" else FAMILIES[name]()
    fine = np.linspace(0.0, 1.0, 4001)
    rng = np.random.default_rng(3)
    curves = [_moderate(family, rng.uniform(-1.0, 1.0, 12)) for _ in range(2)]
    polylines = [family.points(x, fine)[0] for x in curves] + [np.array([SCENE.start, (2.0, 7.0), (8.0, 3.0),
                                                                          SCENE.goal])]
    together = fit_all(family, polylines)
    assert together.shape == (3, family.n_var)
    check = fine[::2]
    for x, fitted in zip(curves, together):
        gap = hausdorff(family.points(x, check)[0], family.points(fitted, check)[0])
        assert gap < 1e-3 * SCENE.extent
    # the bent polyline's fit (the curves' are checked against the curves themselves above)
    span = np.max(family.upper - family.lower)
    np.testing.assert_allclose(together[-1], fit(family, polylines[-1]), atol=1e-6 * span)


def test_no_polylines_give_no_fits() -> None:
    assert fit_all(FAMILIES["bezier"](), []).shape == (0, 4)


@settings(max_examples=30, deadline=None)
@given(points=hnp.arrays(float, (40, 2), elements=st.floats(-10, 10)),
       queries=hnp.arrays(float, (7, 2), elements=st.floats(-12, 12)))
def test_nearest_is_the_brute_force_nearest(points: np.ndarray, queries: np.ndarray) -> None:
    distances = np.sqrt(((queries[:, None] - points[None]) ** 2).sum(axis=2))
    near, index = nearest(points, queries)
    np.testing.assert_allclose(near, distances.min(axis=1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(distances[np.arange(len(queries)), index], distances.min(axis=1), rtol=1e-12,
                               atol=1e-12)  # a tie may pick either point


def test_curves_remembered_at_repeated_parameters_are_each_orders_own() -> None:
    # Curves remembers the affine curves per (order, u): asked again, in any order, after other u, each
    # answer must be the family's own points and derivatives at that u (de Casteljau's and the family's)
    family = Bezier(SCENE, Bezier.Options(degree=3), samples=11)
    rng = np.random.default_rng(5)
    x = rng.uniform(family.lower, family.upper, (12, family.n_var))
    us = [np.sort(rng.random((12, 9)), axis=1) for _ in range(8)]
    curves = Curves(family, np.ones(family.n_var, dtype=bool), x[:2], np.linspace(0.0, 1.0, 9))
    assert curves.affine
    for u in us + us[::-1] + us[:2]:  # more than it keeps, then back
        for order in (0, 1, 2):
            want = np.array([(family.points if order == 0 else
                              lambda p, t, o=order: family.derivative(p, t, o))(x[i:i + 1], u[i])[0]
                             for i in range(len(x))])
            np.testing.assert_allclose(curves.at(x, u, order), want, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(curves.slopes(x, u, order)[0], want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["bezier", "bspline-6", "polynomial"])
def test_fits_at_fixed_parameters_together_are_the_familys_own(name) -> None:
    """Curves.matched (one stacked QR for all the fits) gives each fit's fit_at (the family's own lstsq) at
    its own parameters, to rounding; a fit whose parameters all coincide (a rank-deficient system) is left
    unsolved, not answered with garbage."""
    family = FAMILIES[name]()
    rng = np.random.default_rng(7)
    u = np.sort(rng.random((5, 31)), axis=1)
    u[:, 0], u[:, -1] = 0.0, 1.0
    u[4] = 0.5
    target = rng.uniform(0.0, 10.0, (5, 31, 2))
    free = family.lower < family.upper
    curves = Curves(family, free, _moderate(family, rng.uniform(-1.0, 1.0, 12))[None], np.linspace(0.0, 1.0, 31))
    assert curves.affine
    x, solved = curves.matched(u, target)
    assert solved.tolist() == [True, True, True, True, False]
    want = np.array([family.fit_at(u[i], target[i]) for i in range(4)])
    np.testing.assert_allclose(x[:4], want, rtol=1e-8, atol=1e-8 * np.max(family.upper - family.lower))


@settings(max_examples=20, deadline=None)
@given(offsets=hnp.arrays(float, 4, elements=st.floats(-1.0, 1.0)),
       spots=hnp.arrays(float, (2, 17), elements=st.floats(0.0, 1.0)))
def test_feet_on_a_curve_are_its_nearest_points_to_a_coarse_step(offsets, spots) -> None:
    """feet_on, coarse to fine, picks a point of each fit's curve at most half a coarse step's arc length
    farther from the target than the nearest of all the curve's points (brute force), and the nearest of the
    fine points around it; on a curve without loops, targets off its points by less than a coarse step,
    exactly the nearest."""
    from curveplan.refinement import _COARSE, feet_on

    family = FAMILIES["bezier"]()
    grid = np.linspace(0.0, 1.0, 2001)
    x = np.array([_moderate(family, np.resize(offsets, 12)), _moderate(family, np.resize(offsets[::-1], 12))])
    curve = family.points(x, grid)  # (2, 2001, 2)
    normal = np.array([[0.0, 1.0]]) * (spots[:, :, None] - 0.5) * 0.02
    aims = family.points(x[:1], spots[0])[0][None].repeat(2, axis=0) + normal  # near the first curve
    index = feet_on(curve, aims)
    distances = np.sqrt(((aims[:, :, None, :] - curve[:, None, :, :]) ** 2).sum(axis=3))  # (2, 17, 2001)
    chosen = np.take_along_axis(distances, index[..., None], axis=2)[..., 0]
    steps = np.sqrt((np.diff(curve[:, ::_COARSE], axis=1) ** 2).sum(axis=2)).max(axis=1)  # (2,)
    assert np.all(chosen <= distances.min(axis=2) + steps[:, None] / 2 + 1e-12)
    np.testing.assert_allclose(chosen[0], distances[0].min(axis=1), rtol=1e-9, atol=1e-12)


def test_refinements_from_their_own_ends_stop_within_a_few_steps() -> None:
    """Restarted at their minima, the fits' refinements end within a few rounds: a step that changes the sum
    by rounding alone, lowering it or not, ends a fit (before, a fit whose first such step was rejected went
    on for some 25 rounds, raising its damping fourfold each time until it passed 1e12)."""
    from curveplan.fit import FIT_POINTS, arc_length_points
    from curveplan.refinement import refine

    class Counted(Curves):
        rounds = 0

        def at(self, x: np.ndarray, u: np.ndarray, order: int = 0) -> np.ndarray:
            Counted.rounds += order == 0
            return super().at(x, u, order)

    family = FAMILIES["bezier"]()
    rng = np.random.default_rng(11)
    polylines = [np.vstack([SCENE.start, rng.uniform(1.0, 9.0, (2, 2)), SCENE.goal]) for _ in range(8)]
    t = np.linspace(0.0, 1.0, FIT_POINTS)
    target = np.stack([arc_length_points(line, t) for line in polylines])
    free = np.ones(family.n_var, dtype=bool)
    x0 = np.clip([family.fit_at(t, q) for q in target], family.lower, family.upper)
    curves = Counted(family, free, x0, t)
    x, u = refine(curves, x0, np.tile(t, (len(x0), 1)), target, free, 300)
    Counted.rounds = 0
    again, _ = refine(curves, x, u, target, free, 300)
    assert Counted.rounds <= 6
    np.testing.assert_allclose(again, x, atol=1e-8 * np.max(family.upper - family.lower))


def test_a_family_of_many_variables_fits_a_curve_that_strays_nowhere() -> None:
    """A family of more than fit._TOGETHER free variables refines its third start only where the end strays;
    where none does, no third start is fitted at all (an empty set of fits at fixed parameters: the
    B-spline's basis at no parameters raised)."""
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=11), samples=101)
    assert family.n_var > 16
    x = _moderate(family, np.random.default_rng(2).uniform(-1.0, 1.0, family.n_var))
    fitted = fit(family, family.points(x[None], np.linspace(0.0, 1.0, 400))[0])
    assert fitted.shape == (family.n_var,)
    gap = shapely.hausdorff_distance(shapely.LineString(family.points(x[None], np.linspace(0, 1, 501))[0]),
                                     shapely.LineString(family.points(fitted[None], np.linspace(0, 1, 501))[0]))
    assert gap < 1e-3 * SCENE.extent
