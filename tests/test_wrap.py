"""curveplan.wrap: the shortest curve of a family round a polyline's bends, against a one-dimensional
reference (scipy's quad and minimize_scalar over the symmetric curves), on the bend's outer side whichever way
the polyline turns, and as the warm start that finds paper/curve-two-lines' best basin."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

import curveplan
from curveplan.fit import fit
from curveplan.run import run_optimizer
from curveplan.warm_start import start_paths
from curveplan.wrap import WRAP_BENDS, bends, wrap
from curveplan_builtins.paths.bezier import Bezier

SCENE = curveplan.Scenario("t", (-5.0, 5.0, -5.0, 5.0), (0.0, 0.0), (2.0, 0.0))


def _cubic() -> Bezier:
    return Bezier(SCENE, Bezier.Options(degree=3), samples=401)


def _quad_length(control: np.ndarray) -> float:
    """The length of the cubic Bezier with control points (4, 2), by quad of its speed."""
    def speed(t: float) -> float:
        d = 3 * ((1 - t) ** 2 * (control[1] - control[0]) + 2 * t * (1 - t) * (control[2] - control[1])
                 + t ** 2 * (control[3] - control[2]))
        return float(np.hypot(*d))
    return quad(speed, 0.0, 1.0, epsabs=1e-12)[0]


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_corner_is_passed_outside_by_the_shortest_curve(side) -> None:
    """Round one bend at (1, +-1) between (0, 0) and (2, 0) the shortest cubic must cross x = 1 at |y| >= 1.
    Among the symmetric cubics, P1 = (a, b) and P2 = (2 - a, b), the crossing is at t = 1/2, y = 3b/4, so
    b = 4/3 side and the shortest has the a minimizing quad's length; the wrap is that curve."""
    family = _cubic()
    polyline = np.array([[0.0, 0.0], [1.0, side], [2.0, 0.0]])
    x = wrap(family, polyline, fit(family, polyline))

    def symmetric(a: float) -> np.ndarray:
        return np.array([[0.0, 0.0], [a, 4 / 3 * side], [2.0 - a, 4 / 3 * side], [2.0, 0.0]])

    best = minimize_scalar(lambda a: _quad_length(symmetric(a)), bounds=(-2.0, 3.0), method="bounded",
                           options={"xatol": 1e-10})
    control = np.vstack([SCENE.start, x.reshape(2, 2), SCENE.goal])
    assert _quad_length(control) == pytest.approx(best.fun, rel=1e-5)
    np.testing.assert_allclose(control, symmetric(best.x), atol=1e-2)  # the length is flat in a
    curve = family.points(x, np.linspace(0.0, 1.0, 20001))[0]
    crossing = np.interp(1.0, curve[:, 0], curve[:, 1])  # x rises along the curve
    assert side * crossing >= 1.0 - 1e-6


def test_a_polyline_without_a_bend_leaves_the_start() -> None:
    family = _cubic()
    x0 = np.array([0.5, 0.3, 1.5, -0.2])
    for line in ([[0.0, 0.0], [2.0, 0.0]], [[0.0, 0.0], [0.5, 0.0], [2.0, 0.0]]):
        np.testing.assert_array_equal(wrap(family, np.array(line), x0), x0)


def test_the_wrap_finds_curve_two_lines_best_basin(shared_fits) -> None:
    """Round the tip of the paper's curve-two-lines region the cubic fits of the shortest class overshoot the
    goal, 25% or more above the bound, and a population around them ended in the other class, 6.2% above it on
    100 of 100 seeds (docs/warm-start.md); the wraps of the same polylines are within 6%, and GWO from the
    starts ends 4.2% above the bound, the best any method reached."""
    problem = curveplan.build_problem({"scenario": {"name": "paper/curve-two-lines"},
                                       "objective": {"constraint": "graded"},
                                       "optimizer": {"name": "gwo", "init": "shortest-path"}})
    paths = start_paths(problem)
    shortest_class = [p for p in paths if p.signature == paths[0].signature]
    fits = np.array([shared_fits(problem.family, p.polyline) for p in shortest_class])  # the warm start's own
    wraps = np.array([wrap(problem.family, p.polyline, x) for p, x in zip(shortest_class, fits)])
    bound = problem.lower_bound
    assert np.all(problem.evaluate(fits).length > 1.2 * bound)
    ev = problem.evaluate(wraps)
    assert np.any(ev.feasible & (ev.length < 1.06 * bound))
    specs = curveplan.load_config({"scenario": {"name": "paper/curve-two-lines"},
                                   "objective": {"constraint": "graded"}, "optimizer": [
        {"name": "gwo", "population": 40, "iterations": 100, "seed": s, "init": "shortest-path", "label": f"s{s}"}
        for s in range(2)]}).optimizers
    for spec in specs:
        result, _ = run_optimizer(problem, spec)
        assert problem.evaluate(result.x, verify=True).verified[0]
        assert 1.0 / result.fun < 1.045 * bound


def test_of_many_bends_the_sharpest_are_kept() -> None:
    """A zigzag of 300 bends of growing height: the WRAP_BENDS sharpest (farthest from the line through their
    neighbours, by the cross product) are constrained, in order, and the wrap stays in the bounds."""
    xs = np.linspace(0.0, 2.0, 302)
    heights = np.linspace(0.001, 0.3, 302) * np.where(np.arange(302) % 2, 1.0, -1.0)
    heights[[0, -1]] = 0.0
    line = np.column_stack([xs, heights])
    chord, off = line[2:] - line[:-2], line[1:-1] - line[:-2]
    distance = np.abs(chord[:, 0] * off[:, 1] - chord[:, 1] * off[:, 0]) / np.hypot(*chord.T)
    v, _, _, shares = bends(line, SCENE.extent)
    assert len(v) == WRAP_BENDS
    np.testing.assert_array_equal(v, line[1:-1][np.sort(np.argsort(-distance)[:WRAP_BENDS])])
    assert np.all(np.diff(shares) > 0)
    family = _cubic()
    x = wrap(family, line, fit(family, line))
    assert np.all((x >= family.lower) & (x <= family.upper))
