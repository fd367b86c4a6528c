"""The Bezier and B-spline families in the configuration space of a 7-joint arm: points against de Casteljau and
scipy's BSpline built directly, curvature against the same curve in 3-D, the variable names, the fit of a
polyline, and the families that stay planar refusing the scenario."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.interpolate import BSpline
from test_families import de_casteljau

from curveplan import InapplicableError, Scenario
from curveplan_builtins.paths.bezier import Bezier
from curveplan_builtins.paths.bspline import BSplinePath
from curveplan_builtins.paths.polynomial import Polynomial

D = 7
LOW, HIGH = -2.9, 2.9
ARM = Scenario(name="arm", bounds=(LOW, HIGH) * D, start=(0.1, -0.5, 0.2, -2.0, 0.0, 1.5, 0.7),
               goal=(1.2, 0.3, -0.4, -1.1, 0.5, 2.0, -0.6))


def coordinates(shape: tuple[int, ...]) -> st.SearchStrategy[np.ndarray]:
    return hnp.arrays(float, shape, elements=st.floats(LOW, HIGH))


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 6).flatmap(lambda n: st.tuples(st.just(n), coordinates((2, D * (n - 1))))))
def test_bezier_in_7d_matches_de_casteljau(case):
    degree, params = case
    family = Bezier(ARM, Bezier.Options(degree=degree), samples=33)
    got = family.points(params)
    assert got.shape == (2, 33, D)
    for p in range(2):
        control = np.vstack([ARM.start, params[p].reshape(-1, D), ARM.goal])
        np.testing.assert_allclose(got[p], de_casteljau(control, family.t), atol=1e-10)


def clamped_knots(n_control: int, degree: int) -> np.ndarray:
    spans = n_control - degree
    return np.r_[[0.0] * degree, np.arange(spans + 1) / spans, [1.0] * degree]


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 4).flatmap(lambda p: st.integers(max(1, p - 1), 5).flatmap(
    lambda m: st.tuples(st.just(p), st.just(m), coordinates((2, D * m))))))
def test_bspline_in_7d_matches_scipy(case):
    degree, free, params = case
    family = BSplinePath(ARM, BSplinePath.Options(control_points=free, degree=degree), samples=29)
    got, speed = family.points(params), family.derivative(params)
    for p in range(2):
        control = np.vstack([ARM.start, params[p].reshape(-1, D), ARM.goal])
        reference = BSpline(clamped_knots(len(control), degree), control, degree)
        np.testing.assert_allclose(got[p], reference(family.t), atol=1e-10)
        np.testing.assert_allclose(speed[p], reference.derivative()(family.t), atol=1e-8)


def test_variable_names_in_7d():
    bezier = Bezier(ARM)
    assert bezier.variables[:8] == ("B1q0", "B1q1", "B1q2", "B1q3", "B1q4", "B1q5", "B1q6", "B2q0")
    assert bezier.n_var == 2 * D
    spline = BSplinePath(ARM, BSplinePath.Options(control_points=3))
    assert spline.variables[-1] == "C3q6" and len(set(spline.variables)) == spline.n_var == 3 * D
    np.testing.assert_array_equal(bezier.lower, LOW)


def test_curvature_in_7d_equals_the_3d_curve_it_embeds():
    """A curve in the first three joints, the others fixed, bends as the same curve in 3-D (np.cross)."""
    space = Scenario(name="space", bounds=(LOW, HIGH) * 3, start=(0.1, -0.5, 0.2), goal=(1.2, 0.3, -0.4))
    arm = Scenario(name="arm", bounds=(LOW, HIGH) * D, start=(0.1, -0.5, 0.2, 0.3, 0.3, 0.3, 0.3),
                   goal=(1.2, 0.3, -0.4, 0.3, 0.3, 0.3, 0.3))
    inner = np.array([[1.5, 2.0, -1.0], [-1.0, 0.5, 2.5]])
    flat = Bezier(space).curvature(inner.ravel())
    embedded = np.c_[inner, np.full((2, 4), 0.3)]
    np.testing.assert_allclose(Bezier(arm).curvature(embedded.ravel()), flat, rtol=1e-9)


def test_fit_in_7d_recovers_a_curve_of_the_family():
    family = BSplinePath(ARM, BSplinePath.Options(control_points=4), samples=101)
    x = np.random.default_rng(3).uniform(-1.0, 1.0, family.n_var)
    polyline = family.points(x, np.linspace(0.0, 1.0, 400))[0]
    fitted = family.fit(polyline)
    assert np.abs(family.points(fitted) - family.points(x)).max() < 0.05


def test_planar_families_refuse_a_configuration_space():
    with pytest.raises(InapplicableError, match="7-D"):
        Polynomial(ARM)
