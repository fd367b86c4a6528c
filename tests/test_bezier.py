"""The Bezier family against independent references: de Casteljau, scipy's quad, the paper's tables."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import quad

import curveplan
from curveplan_builtins.paths.bezier import Bezier, bernstein

SCENE = curveplan.Scenario(name="t", bounds=(-50.0, 50.0, -50.0, 50.0), start=(0.0, 0.0), goal=(10.0, 3.0))

coords = st.floats(-20, 20, allow_nan=False)


def de_casteljau(control: np.ndarray, t: float) -> np.ndarray:
    """Repeated linear interpolation of the control polygon: the textbook definition of a Bezier point."""
    pts = np.array(control, dtype=float)
    while len(pts) > 1:
        pts = (1 - t) * pts[:-1] + t * pts[1:]
    return pts[0]


@settings(max_examples=60, deadline=None)
@given(degree=st.integers(2, 7), data=st.data())
def test_points_match_de_casteljau(degree: int, data: st.DataObject) -> None:
    family = Bezier(SCENE, Bezier.Options(degree=degree), samples=11)
    params = data.draw(arrays(float, (3, family.n_var), elements=coords))
    t = np.array(data.draw(st.lists(st.floats(0, 1), min_size=1, max_size=6)))
    got = family.points(params, t)
    control = family.control_points(params)
    want = np.array([[de_casteljau(c, ti) for ti in t] for c in control])
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_points_at_many_parameters_stay_de_casteljau_when_their_basis_is_remembered() -> None:
    # at 64 points and more the basis is remembered by its t's bytes: a repeat, and another t of the same
    # length, must each give their own curve's points (de Casteljau), and the basis handed out is read-only
    family = Bezier(SCENE, Bezier.Options(degree=4), samples=11)
    params = np.random.default_rng(3).uniform(-20, 20, (2, family.n_var))
    control = family.control_points(params)
    for t in (np.linspace(0.0, 1.0, 101), np.linspace(0.0, 1.0, 101), np.linspace(0.0, 1.0, 101) ** 2):
        want = np.array([[de_casteljau(c, ti) for ti in t] for c in control])
        np.testing.assert_allclose(family.points(params, t), want, atol=1e-9)
        np.testing.assert_allclose(family.derivative(params, t, 1)[:, 1:-1],
                                   (want[:, 2:] - want[:, :-2]) / (t[2:] - t[:-2])[:, None], rtol=0.05, atol=0.5)
    assert not family._basis(4, np.linspace(0.0, 1.0, 101)).flags.writeable


@settings(max_examples=30, deadline=None)
@given(degree=st.integers(1, 8), t=st.floats(0, 1))
def test_bernstein_basis_is_a_partition_of_unity_and_matches_de_casteljau(degree: int, t: float) -> None:
    basis = bernstein(degree, np.array([t]))[0]
    assert basis.sum() == pytest.approx(1.0)
    for i in range(degree + 1):  # the i-th basis function is the Bezier curve of the i-th unit vector
        unit = np.zeros((degree + 1, 1))
        unit[i] = 1.0
        assert basis[i] == pytest.approx(de_casteljau(unit, t)[0], abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(params=arrays(float, (4,), elements=coords))
def test_length_matches_quad(params: np.ndarray) -> None:
    family = Bezier(SCENE, samples=700)

    def speed(t: float) -> float:
        return float(np.linalg.norm(family.derivative(params, np.array([t]))[0, 0]))

    want, _ = quad(speed, 0.0, 1.0, limit=200, epsabs=1e-12, epsrel=1e-12)
    # Simpson's rule is O(h^4) on smooth speeds, but where a curve has a cusp |P'(t)| has a kink and the rule
    # drops to O(h^2), h = 1/699: about 2e-6 relative (hypothesis found such curves).
    assert family.length(params)[0] == pytest.approx(want, rel=1e-5)


@settings(max_examples=30, deadline=None)
@given(params=arrays(float, (2, 4), elements=coords), order=st.integers(1, 2))
def test_derivative_matches_central_difference(params: np.ndarray, order: int) -> None:
    family = Bezier(SCENE)
    t, h = np.array([0.3, 0.61]), 1e-4
    if order == 1:
        want = (family.points(params, t + h) - family.points(params, t - h)) / (2 * h)
    else:
        want = (family.points(params, t + h) - 2 * family.points(params, t) + family.points(params, t - h)) / h**2
    np.testing.assert_allclose(family.derivative(params, t, order), want, rtol=1e-4, atol=1e-3)


def test_length_of_a_straight_route_is_the_distance() -> None:
    family = Bezier(SCENE)
    params = [10 / 3, 1.0, 20 / 3, 2.0]  # control points on the segment: a straight line
    assert family.length(params)[0] == pytest.approx(np.hypot(10, 3), rel=1e-12)


def test_variables_are_free_control_points_x_then_y() -> None:
    family = Bezier(SCENE, Bezier.Options(degree=4))
    assert family.variables == ("B1x", "B1y", "B2x", "B2y", "B3x", "B3y")
    np.testing.assert_array_equal(family.lower, [-50] * 6)


def test_shape_errors_name_the_family() -> None:
    with pytest.raises(ValueError, match=r"bezier: expected decision variables of shape \(P, 4\)"):
        Bezier(SCENE).points(np.zeros((2, 3)))


# The ten published solutions (NOTES.md): start, goal, B1, B2, published fitness, L checked by quadrature.
PUBLISHED = [
    ("triangle GA", (5.6, -0.5), (3.5, 4), (3.8807, 0.2346), (1.6129, 0.41056), "0.15987", 6.2550),
    ("triangle GWO", (5.6, -0.5), (3.5, 4), (1.3488, 0.9339), (3.5406, 0.8569), "0.1614", 6.1954),
    ("curve-two-lines GA", (9, 0), (8, 12), (16.4809, 0.449658), (12.7273, 14.8387), "0.056481", 17.7050),
    ("curve-two-lines GWO", (9, 0), (8, 12), (8.9254, 0.53751), (-2.2413, 1.6396), "0.061327", 16.3061),
    ("two-curves GA", (13, -2), (13, 10), (12.1017, -0.762463), (16.911, 5.14174), "0.079292", 12.6116),
    ("two-curves GWO", (13, -2), (13, 10), (11.347, -0.89891), (11.96, 1.2131), "0.08071", 12.3901),
    ("combination-1 GA", (1.5, 4), (10, 10), (0.579014, 5.29616), (12.5145, 18.2526), "0.064472", 15.5106),
    ("combination-1 GWO", (1.5, 4), (10, 10), (0.22883, 2.9223), (8.2377, 17.273), "0.071091", 14.0665),
    ("combination-2 GA", (4, 0), (10, 10), (1.597, 3.812), (16.4, -6.92897), "0.0561", 17.811),
    ("combination-2 GWO", (4, 0), (10, 10), (20, 1.2472), (11.153, 1.3631), "0.053024", 18.8592),
]


def _last_digit(text: str) -> float:
    """The value of one unit in the last printed digit of a decimal like "0.0561"."""
    return 10.0 ** -len(text.split(".")[1])


@pytest.mark.parametrize("case, start, goal, b1, b2, fitness, length", PUBLISHED, ids=[p[0] for p in PUBLISHED])
def test_published_solutions_reproduce_their_fitness(case, start, goal, b1, b2, fitness, length) -> None:
    """Simpson's rule at the paper's 700 samples gives the length to 4 significant digits, and the published
    fitness to within one unit of its last printed digit (the paper's numbers are rounded or cut)."""
    scene = curveplan.Scenario(name=case, bounds=(-20, 20, -20, 20), start=start, goal=goal)
    ours = Bezier(scene, samples=700).length([*b1, *b2])[0]
    assert abs(ours - length) <= 0.5 * 10.0 ** (np.floor(np.log10(length)) - 3)
    assert abs(1 / ours - float(fitness)) <= _last_digit(fitness)
