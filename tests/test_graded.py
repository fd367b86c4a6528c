"""The graded constraint handler: Deb's order as one number, and 1/L for feasible routes."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import curveplan
from curveplan import ConfigError
from curveplan_builtins.constraints.graded import Graded

lengths = hnp.arrays(float, st.integers(1, 12), elements=st.floats(1e-6, 1e6))


@st.composite
def populations(draw):
    """Lengths (P,) and violations (P, c, n), a random share of the routes feasible."""
    P = draw(st.integers(2, 12))
    c = draw(st.integers(1, 4))
    n = draw(st.integers(1, 30))
    length = draw(hnp.arrays(float, P, elements=st.floats(1e-6, 1e6)))
    violated = draw(hnp.arrays(bool, (P, c, n)))
    clean = draw(hnp.arrays(bool, P))
    violated[clean] = False
    return length, violated


@settings(max_examples=200, deadline=None)
@given(populations(), st.floats(0.0, 10.0))
def test_every_feasible_route_ranks_above_every_infeasible(case, weight):
    length, violated = case
    fitness = Graded(Graded.Options(constraint_weight=weight)).fitness(length, violated)
    feasible = ~violated.any(axis=(1, 2))
    np.testing.assert_allclose(fitness[feasible], 1.0 / length[feasible], rtol=1e-15)
    assert np.all(fitness[~feasible] < 0.0)
    if feasible.any() and (~feasible).any():
        assert fitness[feasible].min() > fitness[~feasible].max()


@functools.cache
def _constraints() -> Any:
    """The registered constraint handlers (one plugin manager for all the examples: it costs some 13 ms)."""
    return curveplan.get_plugin_manager(autoload=False).constraints


@settings(max_examples=100, deadline=None)
@given(populations())
def test_feasible_fitness_matches_death(case):
    length, violated = case
    death = _constraints().get("death")().fitness(length, violated)
    graded = _constraints().get("graded")().fitness(length, violated)
    feasible = ~violated.any(axis=(1, 2))
    np.testing.assert_array_equal(graded[feasible], death[feasible])


@settings(max_examples=100, deadline=None)
@given(populations(), st.data())
def test_less_violation_ranks_higher(case, data):
    # taking violations away from an infeasible route (a subset of its violated samples) never lowers its
    # fitness, and strictly raises it when a violating sample is cleared and the route stays infeasible
    length, violated = case
    handler = Graded()
    less = violated & data.draw(hnp.arrays(bool, violated.shape))
    before, after = handler.fitness(length, violated), handler.fitness(length, less)
    assert np.all(after >= before)
    hit_before, hit_after = violated.any(axis=1).sum(axis=1), less.any(axis=1).sum(axis=1)
    strictly = (hit_after < hit_before) & (hit_after > 0)
    assert np.all(after[strictly] > before[strictly])


def test_concrete_ranking():
    n = 10
    violated = np.zeros((4, 2, n), bool)
    violated[1, 0, :2] = True  # 2 samples in obstacle 0
    violated[2, 0, :5] = True  # 5 samples in obstacle 0
    violated[3, :, :1] = True  # 1 sample in both obstacles
    fitness = Graded().fitness(np.array([100.0, 1.0, 1.0, 1.0]), violated)
    assert fitness[0] == pytest.approx(0.01)
    assert fitness[1] == pytest.approx(-(0.2 + 0.5))
    assert fitness[2] == pytest.approx(-(0.5 + 0.5))
    assert fitness[3] == pytest.approx(-(0.1 + 1.0))
    assert fitness[0] > fitness[1] > fitness[2] > fitness[3]
    # with the constraint weight 0 only the share of samples counts
    only_samples = Graded(Graded.Options(constraint_weight=0.0)).fitness(np.ones(4), violated)
    np.testing.assert_allclose(only_samples[1:], [-0.2, -0.5, -0.1])


def test_options_checked():
    with pytest.raises(ConfigError) as err:
        Graded.Options(constraint_weight=-1.0)
    assert err.value.key == "constraint_weight"


def test_graded_in_a_route_problem():
    problem = curveplan.build_problem({"scenario": {"name": "demo/slalom"}, "objective": {"constraint": "graded"},
                                       "path": {"family": "bspline"}, "optimizer": {"name": "ga"}})
    straight = [2.3, 5.0, 4.1, 5.0, 5.9, 5.0, 7.7, 5.0]
    free = [4.6, 10.0, 2.6, 1.6, 7.5, 2.6, 5.2, 10.0]
    ev = problem.evaluate([straight, free])
    assert ev.fitness[0] < 0.0 < ev.fitness[1] == pytest.approx(1.0 / ev.length[1])


def test_convergence_figure_of_a_graded_run_plots_length_ratios():
    # the graded fitness is negative before the first feasible route: the figure plots the best feasible
    # route's length / lower bound instead (>= 1), blank and shaded before it, and says so on its axis
    from curveplan.config import load_config
    from curveplan.plotting import convergence_figure
    from curveplan.run import run_one

    config = load_config({"scenario": {"name": "demo/five-obstacles"}, "objective": {"constraint": "graded"},
                          "optimizer": {"name": "ga", "population": 10, "iterations": 15, "seed": 0}})
    run = run_one(config)
    first = run.result.first_feasible_iteration
    assert first is not None and first > 0 and min(run.result.history[:first]) < 0.0  # the case in point
    ax = convergence_figure([run]).axes[0]
    (line,) = ax.get_lines()
    values = np.asarray(line.get_ydata(), dtype=float)
    assert len(values) == len(run.result.history)
    assert np.isnan(values[:first]).all() and np.isfinite(values[first:]).all()
    assert np.all(values[first:] >= 1.0)
    bound = run.evaluation.lower_bound
    assert values[-1] * bound == pytest.approx(run.evaluation.length[0])  # the best route, assessed afresh
    label = ax.get_ylabel()
    assert "1 / length" not in label and "1/length" not in label and "fitness" not in label
    assert "lower bound" in label
    (band,) = ax.patches
    assert band.get_label() == "no feasible route yet"
    assert band.get_x() == -0.5 and band.get_x() + band.get_width() == first - 0.5
    # without a finite lower bound, the same figure plots the lengths themselves
    import dataclasses

    unbounded = dataclasses.replace(run, evaluation=dataclasses.replace(run.evaluation, lower_bound=None))
    ax = convergence_figure([unbounded]).axes[0]
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), values * bound)
    assert ax.get_ylabel() == "best feasible length"
