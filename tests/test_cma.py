"""The `cma` optimizer (CMA-ES from the cma package): budget counted by the search, one evaluate call per
population, bounds, seeding from the run's Generator alone, silence, the optimum of a sphere, and a paper case.
(Reproducibility and bounds are also checked for every optimizer in test_optimizers_extra.py and by
check_optimizer in test_contracts.py.)"""

from __future__ import annotations

import cma  # noqa: F401 - required: a broken install fails here, it is not skipped
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import curveplan
from curveplan import ConfigError
from curveplan.search import Search
from curveplan.testing import check_optimizer

PLUGINS = curveplan.get_plugin_manager(autoload=False)
CMA = PLUGINS.optimizers.get("cma")
LOWER = np.array([-2.0, -1.0, 0.0, -3.0])
UPPER = np.array([2.0, 3.0, 1.0, 3.0])
CENTER = np.array([0.7, 1.3, 0.25, -1.1])  # inside the box, not at its centre


def run(seed: int, population: int = 20, iterations: int = 25, center=CENTER, options=None, seen=None,
        max_evaluations: int | None = None, objective=None) -> curveplan.OptimizeResult:
    def counted(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if seen is not None:
            seen.append(X.copy())
        f = objective(X) if objective is not None else -((X - center) ** 2).sum(axis=1)
        return f, np.ones(len(X), bool)

    search = Search(counted, LOWER, UPPER, curveplan.Budget(population, iterations, max_evaluations))
    return CMA(CMA.Options(**(options or {}))).optimize(search, np.random.default_rng(seed))


def test_keeps_the_optimizer_contract():
    check_optimizer(CMA)


@settings(max_examples=10, deadline=None)
@given(st.integers(4, 30), st.integers(1, 20), st.integers(0, 2**32 - 1))
def test_one_evaluate_call_per_population_and_the_exact_budget(population, iterations, seed):
    seen: list[np.ndarray] = []
    result = run(seed, population, iterations, seen=seen)
    assert [len(X) for X in seen] == [population] * (iterations + 1)
    assert result.nfev == population * (iterations + 1) and result.nit == iterations
    X = np.concatenate(seen)
    assert np.all(X >= LOWER) and np.all(X <= UPPER)


def test_stops_when_the_search_budget_is_smaller():
    seen: list[np.ndarray] = []
    result = run(0, population=10, iterations=50, max_evaluations=95, seen=seen)
    assert result.nfev == sum(len(X) for X in seen) == 95 and result.status == 1


def test_on_a_plateau_runs_the_whole_budget():
    # all-zero fitness (a death-penalty plateau): cma's flat-fitness criterion fires, the run goes on
    for options in ({}, {"restarts": 2}):
        result = run(0, objective=lambda X: np.zeros(len(X)), options=options)
        assert result.nfev == 20 * 26 and result.nit == 25


@pytest.mark.parametrize("options", [{}, {"start": "mean"}, {"restarts": 2}, {"sigma": 0.1}])
def test_same_seed_same_history_other_seed_other(options):
    a, b, c = (run(s, options=options) for s in (5, 5, 6))
    assert a.history == b.history and np.array_equal(a.x, b.x)
    assert a.history != c.history and not np.array_equal(a.x, c.x)


def test_draws_nothing_from_numpys_global_state_and_writes_and_prints_nothing(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    np.random.seed(1)  # the global state is what this test watches
    before = np.random.get_state()
    first = run(3)
    after = np.random.get_state()
    assert before[0] == after[0] and np.array_equal(before[1], after[1]) and before[2:] == after[2:]
    np.random.seed(2)
    assert run(3).history == first.history  # the global seed does not matter either
    assert list(tmp_path.iterdir()) == []  # no outcmaes/ folder
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_finds_the_optimum_of_a_shifted_sphere():
    # population 30, 100 iterations (3030 evaluations) on a 4-d sphere: every variable within 1e-8 of the
    # maximizer for 5 seeds (measured over 10 seeds: worst 2.6e-10, median 3.7e-11)
    for seed in range(5):
        result = run(seed, population=30, iterations=100)
        np.testing.assert_allclose(result.x, CENTER, atol=1e-8)


def test_reaches_an_optimum_on_the_boundary():
    # BoundTransform maps onto the closed box: a maximizer at a corner is reached, not only approached
    for seed in range(3):
        result = run(seed, population=30, iterations=100, center=UPPER + 1.0)
        np.testing.assert_allclose(result.x, UPPER, atol=1e-9)


@pytest.mark.parametrize("options, key", [
    ({"sigma": 0.0}, "sigma"),
    ({"sigma": 1.5}, "sigma"),
    ({"restarts": -1}, "restarts"),
])
def test_options_are_checked(options, key):
    with pytest.raises(ConfigError) as err:
        CMA.Options(**options)
    assert err.value.key == key


def test_config_checks_start_and_the_population():
    base = {"scenario": {"name": "demo/slalom"}}
    with pytest.raises(ConfigError, match="start"):
        curveplan.load_config({**base, "optimizer": {"name": "cma", "start": "centre"}})
    with pytest.raises(ConfigError, match="population"):
        curveplan.load_config({**base, "optimizer": {"name": "cma", "population": 3}})
    config = curveplan.load_config({**base, "optimizer": {"name": "cma", "sigma": 0.5, "restarts": 1}})
    assert config.optimizers[0].options == CMA.Options(sigma=0.5, restarts=1)


def test_combination_2_at_the_paper_budget():
    # paper/combination-2 with the paper's samples test, population 20, 25 iterations, 10 seeds. Measured over
    # 50 seeds (0-49): cma 44/50 feasible (median fitness 0.0509), gwo 40/50 (0.0550), de 50/50 (0.0590), ga
    # 50/50 (0.0535).
    config = {"scenario": {"name": "paper/combination-2"}, "path": {"family": "bezier", "samples": 700},
              "checker": {"test": "samples"},
              "optimizer": [{"name": "cma", "label": f"cma {s}", "population": 20, "iterations": 25, "seed": s}
                            for s in range(10)]}
    runs = curveplan.run(config).runs
    assert all(r.result.nfev == 20 * 26 for r in runs)
    assert sum(r.result.success for r in runs) >= 8  # measured: 9 of seeds 0-9
    assert max(r.result.fun for r in runs) > 0.058  # measured: 0.0604 (the paper's GA: 0.0561)
