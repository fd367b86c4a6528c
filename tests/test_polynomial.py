"""The quartic polynomial path family (the paper's Eqs. 17-19)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import curveplan
from curveplan.cli import main
from curveplan_builtins.paths.polynomial import Polynomial

TABLE_VI_GA = [-0.00394, 0.022641, 0.36347]


def _family(start=(1.5, 4.0), goal=(10.0, 10.0), samples=700, **options) -> Polynomial:
    scenario = curveplan.Scenario(name="t", bounds=(-100.0, 100.0, -1e9, 1e9), start=start, goal=goal)
    return Polynomial(scenario, Polynomial.Options(**options), samples)


def test_table_vi_ga_coefficients_give_the_published_fitness() -> None:
    config = {"scenario": {"name": "paper/combination-1"}, "path": {"family": "polynomial", "samples": 700},
              "optimizer": {"name": "ga"}}
    ev = curveplan.evaluate(config, TABLE_VI_GA)
    assert ev.feasible[0]
    assert float(f"{ev.fitness[0]:.4g}") == 0.07034
    assert ev.length[0] == pytest.approx(14.2176, abs=1e-4)


def test_a1_a0_follow_the_corrected_boundary_conditions() -> None:
    fam = _family()
    c = fam.coefficients(np.array([TABLE_VI_GA]))[0]
    assert c[3] == pytest.approx(-1.495732, abs=1e-6) and c[4] == pytest.approx(5.369324, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
       st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3))
def test_routes_join_start_and_goal_and_length_is_eq_19(start, goal, params) -> None:
    if abs(start[0] - goal[0]) < 1e-2:
        return
    fam = _family(start, goal)
    pts = fam.points(params)[0]
    np.testing.assert_allclose(pts[0], start, atol=1e-9)
    np.testing.assert_allclose(pts[-1], goal, atol=1e-7)
    c = fam.coefficients(np.array([params]))[0]
    dy = np.polyder(c)
    eq19, _ = quad(lambda x: np.sqrt(1.0 + np.polyval(dy, x) ** 2), min(start[0], goal[0]), max(start[0], goal[0]),
                   epsabs=1e-11, epsrel=1e-11, limit=200)
    assert fam.length(params)[0] == pytest.approx(eq19, rel=1e-6)


def test_derivatives_match_finite_differences_and_vanish_past_four() -> None:
    fam = _family()
    X = np.array([TABLE_VI_GA, [0.01, -0.2, 1.0]])
    t = np.linspace(0.0, 1.0, 101)
    h = 1e-6
    for order in (1, 2, 3):
        lower = fam.derivative(X, t - h, order - 1) if order > 1 else fam.points(X, t - h)
        upper = fam.derivative(X, t + h, order - 1) if order > 1 else fam.points(X, t + h)
        np.testing.assert_allclose(fam.derivative(X, t, order), (upper - lower) / (2 * h), rtol=1e-5, atol=1e-3)
    assert np.all(fam.derivative(X, t, 5) == 0.0)
    np.testing.assert_allclose(fam.derivative(X, t, 4)[..., 1], np.broadcast_to(24 * X[:, :1] * 8.5**4, (2, 101)))


def test_the_acceleration_bound_is_rigorous_and_tight() -> None:
    fam = _family()
    rng = np.random.default_rng(0)
    X = rng.uniform(fam.lower, fam.upper, size=(200, 3))
    t = np.linspace(0.0, 1.0, 20001)
    actual = np.abs(fam.derivative(X, t, 2)[..., 1]).max(axis=1)
    bound = fam._acceleration_bound(X)
    assert (bound >= actual).all()
    np.testing.assert_allclose(bound, actual, rtol=1e-6)


def test_no_control_points_and_routes_verify() -> None:
    config = {"scenario": {"name": "paper/combination-1"}, "path": {"family": "polynomial"},
              "optimizer": {"name": "ga"}}
    problem = curveplan.build_problem(config)
    assert problem.family.control_points(TABLE_VI_GA) is None
    ok, clearance = problem.verify(TABLE_VI_GA)
    assert ok[0] and clearance[0] > 0.1


def test_default_and_custom_bounds() -> None:
    fam = _family()
    assert fam.variables == ("a4", "a3", "a2")
    np.testing.assert_array_equal(fam.lower, [-0.05, -0.5, -2.0])
    fam = _family(a4=(-1.0, 1.0))
    assert fam.lower[0] == -1.0 and fam.upper[0] == 1.0
    with pytest.raises(curveplan.ConfigError, match="a3"):
        _family(a3=(1.0, -1.0))


GOOD = """
[scenario]
bounds = [0, 10, 0, 10]
start = [1, 1]
goal = [9, 9]
[path]
family = "polynomial"
[optimizer]
name = "ga"
population = 6
iterations = 2
"""


@pytest.mark.parametrize("text, expected", [
    (GOOD.replace("goal = [9, 9]", "goal = [1, 9]"),
     "path.family: path family 'polynomial' needs start and goal at different x"),
    (GOOD.replace('family = "polynomial"', 'family = "polynomial"\na2 = [3, 1]'),
     "path.a2: expected [low, high] with low < high"),
    (GOOD.replace('family = "polynomial"', 'family = "polynomial"\na5 = [0, 1]'), "path.a5: unknown key"),
])
def test_bad_polynomial_configs_exit_2(text, expected, tmp_path, capsys) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_the_good_polynomial_config_runs(tmp_path) -> None:
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
