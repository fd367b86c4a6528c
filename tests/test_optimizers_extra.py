"""Optimizers (ga, gwo, hybrid, de, cma, random) on Search objects built directly: reproducibility under a seed,
bounds, budget accounting through Search, and the optimum of a smooth test function."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import curveplan
from curveplan import ConfigError
from curveplan.search import Search

NAMES = ["ga", "gwo", "hybrid", "de", "cma", "random"]
PLUGINS = curveplan.get_plugin_manager(autoload=False)
LOWER = np.array([-2.0, -1.0, 0.0, -3.0])
UPPER = np.array([2.0, 3.0, 1.0, 3.0])
CENTER = np.array([0.7, 1.3, 0.25, -1.1])  # inside the box


def sphere(X: np.ndarray) -> np.ndarray:
    """A smooth function to maximize, with its maximum 0 at CENTER."""
    return -((X - CENTER) ** 2).sum(axis=1)


def run(name: str, seed: int, population: int = 20, iterations: int = 25, objective=sphere, options=None,
        seen: list | None = None) -> curveplan.OptimizeResult:
    def counted(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if seen is not None:
            seen.append(X.copy())
        return objective(X), np.ones(len(X), bool)

    search = Search(objective=counted, lower=LOWER, upper=UPPER,
                    budget=curveplan.Budget(population, iterations))
    return PLUGINS.optimizers.get(name)(options).optimize(search, np.random.default_rng(seed))


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result_different_seed_different(name):
    a, b, c = run(name, 7), run(name, 7), run(name, 8)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.fun == b.fun and a.history == b.history and a.nfev == b.nfev
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("name", NAMES)
def test_every_evaluation_inside_bounds_and_budget(name):
    seen: list[np.ndarray] = []
    result = run(name, 3, population=12, iterations=15, seen=seen)
    X = np.concatenate(seen)
    assert np.all(X >= LOWER) and np.all(X <= UPPER)
    assert len(X) == result.nfev <= 12 * 16
    assert result.nit == 15 and len(result.history) == 16
    assert np.all(np.diff(result.history) >= 0)  # the best so far never falls


@settings(max_examples=10, deadline=None)
@given(st.integers(5, 30), st.integers(1, 20), st.integers(0, 2**32 - 1))
def test_de_respects_the_budget_and_counts_through_search(population, iterations, seed):
    seen: list[np.ndarray] = []
    result = run("de", seed, population, iterations, seen=seen)
    calls = [len(X) for X in seen]
    # one call for the initial population, then one per generation, each of the whole population
    assert calls == [population] * (iterations + 1)
    assert result.nfev == sum(calls) == population * (iterations + 1)
    assert result.nit == iterations


def test_de_stops_when_the_search_budget_is_smaller():
    search = Search(objective=lambda X: (sphere(X), np.ones(len(X), bool)), lower=LOWER, upper=UPPER,
                    budget=curveplan.Budget(10, 50, max_evaluations=95))
    result = PLUGINS.optimizers.get("de")().optimize(search, np.random.default_rng(0))
    assert search.nfev == result.nfev == 95
    assert result.status == 1


def test_de_on_a_plateau_runs_the_whole_budget():
    # all-zero fitness (a death-penalty plateau) must not end the run early (tol=0, atol=-1)
    result = run("de", 0, objective=lambda X: np.zeros(len(X)))
    assert result.nfev == 20 * 26 and result.nit == 25


@pytest.mark.parametrize("name, tolerance", [("hybrid", 1e-2), ("de", 1e-5)])
def test_finds_the_optimum_of_a_smooth_function(name, tolerance):
    # population 30, 100 iterations (3030 evaluations) on a 4-d sphere: each variable within `tolerance` of
    # the maximizer, for 5 seeds. (Measured over 10 seeds: hybrid worst 4.6e-3, GWO alone 2.8e-3; de 3e-8.)
    for seed in range(5):
        result = run(name, seed, population=30, iterations=100)
        np.testing.assert_allclose(result.x, CENTER, atol=tolerance)
        assert result.fun > -4 * tolerance**2


def test_random_search_is_uniform():
    seen: list[np.ndarray] = []
    run("random", 1, population=200, iterations=9, seen=seen)
    X = np.concatenate(seen)
    u = (X - LOWER) / (UPPER - LOWER)
    # mean 1/2 and variance 1/12 of a uniform variable, within 4 standard errors for 2000 samples
    np.testing.assert_allclose(u.mean(axis=0), 0.5, atol=4 * np.sqrt(1 / 12 / len(X)))
    np.testing.assert_allclose(u.var(axis=0), 1 / 12, atol=4 * np.sqrt(1 / 180 / len(X)))


@pytest.mark.parametrize("name, options, key", [
    ("de", {"mutation": (2.5,)}, "mutation[0]"),
    ("de", {"mutation": (0.9, 0.5)}, "mutation"),
    ("de", {"recombination": 1.5}, "recombination"),
    ("hybrid", {"patience": -1}, "patience"),
    ("hybrid", {"mutation_rate": 1.5}, "mutation_rate"),
])
def test_options_are_checked(name, options, key):
    with pytest.raises(ConfigError) as err:
        PLUGINS.optimizers.get(name).Options(**options)
    assert err.value.key == key


def test_de_strategy_is_a_checked_literal():
    with pytest.raises(ConfigError, match="strategy"):
        curveplan.load_config({"scenario": {"name": "demo/slalom"},
                               "optimizer": {"name": "de", "strategy": "nonsense"}})
    config = curveplan.load_config({"scenario": {"name": "demo/slalom"},
                                    "optimizer": {"name": "de", "strategy": "rand1bin", "mutation": [0.6]}})
    assert config.optimizers[0].options.strategy == "rand1bin"


def test_hybrid_keeps_exploring_a_zero_plateau_where_gwo_contracts() -> None:
    """On a death-penalty plateau (everything infeasible, fitness 0) GWO's pack collapses onto arbitrary
    leaders; the hybrid's random immigrants keep sampling the whole box."""
    lower, upper = np.zeros(4), np.full(4, 10.0)
    spread = {}
    for name in ("gwo", "hybrid"):
        last: list[np.ndarray] = []

        def plateau(X: np.ndarray, last: list[np.ndarray] = last) -> tuple[np.ndarray, np.ndarray]:
            last.append(X.copy())
            return np.zeros(len(X)), np.zeros(len(X), dtype=bool)

        search = curveplan.Search(plateau, lower, upper, curveplan.Budget(20, 25))
        optimizer = curveplan.get_plugin_manager(autoload=False).optimizers.get(name)()
        optimizer.optimize(search, np.random.default_rng(0))
        spread[name] = last[-1].std(axis=0).mean()
    assert spread["gwo"] < 0.5  # collapsed
    assert spread["hybrid"] > 2.0  # uniform on [0, 10] has std 2.9; the three leaders stay put
