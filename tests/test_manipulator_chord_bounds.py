"""The B-spline's per-chord bound of |P''| (what the continuous test refines a chord by, the 8-point B-spline's
largest search cost on the manipulator problems): against scipy's BSpline's second derivative sampled densely
on each interval, never above the whole curve's bound, and the continuous test's verdicts unchanged by it."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.interpolate import BSpline

import curveplan
from curveplan import Scenario
from curveplan.interfaces import PathFamily
from curveplan_builtins.paths.bezier import Bezier
from curveplan_builtins.paths.bspline import BSplinePath, clamped_knots

D = 7
ARM = Scenario(name="arm", bounds=(-2.9, 2.9) * D, start=(0.1, -0.5, 0.2, -2.0, 0.0, 1.5, 0.7),
               goal=(1.2, 0.3, -0.4, -1.1, 0.5, 2.0, -0.6))


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 5).flatmap(lambda p: st.tuples(
    st.just(p), st.integers(max(1, p - 1), 9),
    hnp.arrays(float, st.integers(2, 12), elements=st.floats(0.0, 1.0)),
    st.integers(0, 2**31 - 1))))
def test_chord_bounds_hold_over_each_interval_against_scipy(case):
    degree, free, cuts, seed = case
    t = np.unique(np.r_[0.0, cuts, 1.0])
    assume(len(t) >= 3)
    family = BSplinePath(ARM, BSplinePath.Options(control_points=free, degree=degree), samples=17)
    params = np.random.default_rng(seed).uniform(-2.9, 2.9, (3, family.n_var))
    local = family.chord_acceleration_bounds(params, t)
    assert local.shape == (3, len(t) - 1)
    assert (local <= family.acceleration_bound(params)[:, None] * (1 + 1e-12)).all()
    for p in range(3):
        control = np.vstack([ARM.start, params[p].reshape(-1, D), ARM.goal])
        second = BSpline(clamped_knots(len(control), degree), control, degree).derivative(2)
        for j in range(len(t) - 1):
            dense = np.linalg.norm(second(np.linspace(t[j], t[j + 1], 101)[1:-1]), axis=-1)  # P'' may jump at knots
            assert dense.max() <= local[p, j] * (1 + 1e-9) + 1e-9


def test_chord_bounds_are_lower_where_the_curve_bends_in_one_span():
    # the straight line at constant speed (control points at the Greville abscissae) but for one control point
    # pulled aside: the spans it does not act on do not bend at all
    family = BSplinePath(ARM, BSplinePath.Options(control_points=8), samples=65)
    knots = clamped_knots(10, 3)
    greville = np.array([knots[i + 1:i + 4].mean() for i in range(10)])
    line = (np.asarray(ARM.start) + greville[:, None] * (np.subtract(ARM.goal, ARM.start)))[1:-1]
    line[1] += 1.0
    params = line.reshape(1, -1)
    local = family.chord_acceleration_bounds(params, family.t)[0]
    assert local.max() == family.acceleration_bound(params)[0]
    assert local[-20:].max() < 1e-9 < 1.0 < local[:5].min()


def test_the_default_chord_bound_is_the_curves_bound():
    family = BSplinePath(ARM, BSplinePath.Options(control_points=4), samples=17)
    params = np.random.default_rng(0).uniform(-2.9, 2.9, (2, family.n_var))
    default = PathFamily._chord_acceleration_bounds(family, params, family.t)
    np.testing.assert_array_equal(default, np.repeat(family.acceleration_bound(params)[:, None], 16, axis=1))


@settings(max_examples=8, deadline=None)
@given(hnp.arrays(float, (60, 16), elements=st.floats(0.0, 1.0)), st.sampled_from([0.0, 0.3]))
def test_the_continuous_test_refining_by_chord_stays_conservative(unit, clearance):
    """8-point B-splines round a circle at 40 samples (their chords refined, by the per-chord bounds): a route
    the continuous test accepts keeps the clearance at 4,001 points (the circle's exact distance) and is
    verified."""
    problem = curveplan.build_problem({
        "scenario": {"bounds": [0, 10, 0, 10], "start": [1, 2], "goal": [9, 2],
                     "obstacles": [{"kind": "circle", "center": [5, 4], "radius": 1.5}]},
        "path": {"family": "bspline", "control_points": 8, "samples": 40}, "objective": {"clearance": clearance},
        "optimizer": {"name": "ga"}})
    X = problem.lower + unit * (problem.upper - problem.lower)
    ev = problem.assess(X)
    assume(ev.feasible.any())
    dense = problem.family.points(X[ev.feasible], np.linspace(0.0, 1.0, 4001))
    assert (np.linalg.norm(dense - [5.0, 4.0], axis=-1) - 1.5 > clearance).all()
    assert ev.verified[ev.feasible].all()


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 9), hnp.arrays(float, st.integers(2, 12), elements=st.floats(0.0, 1.0)),
       st.integers(0, 2**31 - 1))
def test_the_bezier_chord_bounds_hold_over_each_interval(degree, cuts, seed):
    """The Bezier's per-interval bound (the subdivided hull of P'') against P'' sampled densely (the family's
    second derivative, checked against de Casteljau in test_families_nd), and never above the curve's."""
    t = np.unique(np.r_[0.0, cuts, 1.0])
    assume(len(t) >= 3)
    family = Bezier(ARM, Bezier.Options(degree=degree), samples=17)
    params = np.random.default_rng(seed).uniform(-2.9, 2.9, (3, family.n_var))
    local = family.chord_acceleration_bounds(params, t)
    assert (local <= family.acceleration_bound(params)[:, None] * (1 + 1e-9)).all()
    for j in range(len(t) - 1):
        dense = np.linalg.norm(family.derivative(params, np.linspace(t[j], t[j + 1], 101), order=2), axis=-1)
        assert (dense.max(axis=1) <= local[:, j] * (1 + 1e-9) + 1e-9).all()
    # a short interval's bound is near |P''| there (subdivision converges): within 5% on a 1/64 interval
    mid = np.linspace(0.5, 0.5 + 1 / 64, 101)
    dense = np.linalg.norm(family.derivative(params, mid, order=2), axis=-1).max(axis=1)
    assert (family.chord_acceleration_bounds(params, mid[[0, -1]])[:, 0] <= dense * 1.05 + 1e-9).all()


def test_a_cubics_chord_bound_is_the_largest_second_derivative_on_the_interval():
    """For a cubic, P'' is piecewise linear: the bound is |P''|'s maximum over the interval (scipy's BSpline at
    the interval's ends and the knots inside), below the bound of the knot spans it meets (the largest norm of
    their control points of P'') on most intervals."""
    family = BSplinePath(ARM, BSplinePath.Options(control_points=8), samples=65)
    params = np.random.default_rng(4).uniform(-2.9, 2.9, (2, family.n_var))
    local = family.chord_acceleration_bounds(params, family.t)
    knots = clamped_knots(10, 3)
    tighter = 0
    for p in range(2):
        control = np.vstack([ARM.start, params[p].reshape(-1, D), ARM.goal])
        second = BSpline(knots, control, 3).derivative(2)  # degree 1: its control point i acts on knots i+1, i+2
        q_norms = np.linalg.norm(second.c, axis=-1)
        for j in range(64):
            a, b = family.t[j], family.t[j + 1]
            at = np.r_[a, b, knots[(knots > a) & (knots < b)]]
            np.testing.assert_allclose(local[p, j], np.linalg.norm(second(at), axis=-1).max(), rtol=1e-8)
            acting = [i for i in range(len(q_norms)) if second.t[i] < b and second.t[i + 2] > a]
            tighter += local[p, j] < q_norms[acting].max() * (1 - 1e-6)
    assert tighter > 64
