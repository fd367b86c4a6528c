"""GA and GWO: Eq. 11 decoding, convergence on smooth functions, exact budget accounting (reproducibility and
bounds of every optimizer: test_optimizers_extra.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import curveplan
from curveplan_builtins.optimizers.ga import GeneticAlgorithm, decode, encode
from curveplan_builtins.optimizers.gwo import GreyWolf

LOWER, UPPER = np.array([-5.0, -5.0, 0.0]), np.array([5.0, 5.0, 10.0])
OPTIMUM = np.array([1.3, -2.2, 7.1])


def sphere(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A smooth function maximized at OPTIMUM, every point feasible."""
    return -((X - OPTIMUM) ** 2).sum(axis=1), np.ones(len(X), dtype=bool)


def solve(optimizer: curveplan.Optimizer, population: int, iterations: int, seed: int,
          objective=sphere, callback=None) -> curveplan.OptimizeResult:
    search = curveplan.Search(objective, LOWER, UPPER, curveplan.Budget(population, iterations), callback)
    return optimizer.optimize(search, np.random.default_rng(seed))


def test_decode_by_eq_11_on_hand_computed_codes() -> None:
    lower, upper = np.array([0.0, -20.0]), np.array([10.0, 20.0])
    bits = np.array([
        [0] * 10 + [1] * 10,                          # 0 -> xmin; 1023 -> xmax
        [1] + [0] * 9 + [0] * 9 + [1],                # b_0 weighs 2^0 = 1; b_9 weighs 2^9 = 512
        [1, 0, 1, 1, 0, 0, 0, 1, 1, 0] + [0, 1] * 5,  # 1 + 4 + 8 + 128 + 256 = 397; 2+8+32+128+512 = 682
    ], dtype=np.uint8)
    got = decode(bits, lower, upper, 10)
    want = np.array([
        [0.0, 20.0],
        [10 / 1023, -20 + 512 * 40 / 1023],
        [397 * 10 / 1023, -20 + 682 * 40 / 1023],
    ])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert got[2, 0] == pytest.approx(3.8807, abs=5e-5)  # the paper's triangle GA value B1x is code 397


@pytest.mark.parametrize("value, low, high", [
    (3.8807, 0, 10), (0.2346, 0, 10), (1.6129, 0, 10), (0.41056, 0, 10),
    (16.4809, -20, 20), (0.449658, -20, 20), (12.7273, -20, 20), (14.8387, -20, 20),
    (12.1017, -20, 20), (-0.762463, -20, 20), (16.911, -20, 20), (5.14174, -20, 20),
])
def test_published_ga_values_are_10_bit_codes(value: float, low: float, high: float) -> None:
    code = round((value - low) * 1023 / (high - low))
    bits = ((code >> np.arange(10)) & 1).astype(np.uint8)[None]
    decoded = decode(bits, np.array([float(low)]), np.array([float(high)]), 10)[0, 0]
    assert decoded == pytest.approx(value, abs=5e-4)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.integers(0, 1), min_size=21, max_size=21), min_size=1, max_size=5))
def test_encode_inverts_decode(rows: list[list[int]]) -> None:
    bits = np.array(rows, dtype=np.uint8)
    lower, upper = np.array([-20.0, 0.0, 3.0]), np.array([20.0, 10.0, 3.5])
    np.testing.assert_array_equal(encode(decode(bits, lower, upper, 7), lower, upper, 7), bits)


def test_encode_takes_the_nearest_code() -> None:
    lower, upper = np.array([0.0]), np.array([1023.0])
    X = np.array([[0.0], [0.49], [0.51], [511.6], [1023.0]])
    np.testing.assert_array_equal(decode(encode(X, lower, upper, 10), lower, upper, 10)[:, 0], [0, 0, 1, 512, 1023])


def test_ga_finds_the_optimum_within_its_resolution() -> None:
    ga = GeneticAlgorithm(GeneticAlgorithm.Options(bits=16, crossover="two"))
    res = solve(ga, population=60, iterations=150, seed=4)
    assert np.max(np.abs(res.x - OPTIMUM)) < 0.05
    assert res.fun > -5e-3


def test_gwo_finds_the_optimum() -> None:
    res = solve(GreyWolf(), population=30, iterations=100, seed=4)
    np.testing.assert_allclose(res.x, OPTIMUM, atol=1e-2)
    assert res.fun > -1e-4


# Reproducibility, bounds and the budget of every optimizer, ga and gwo among them: test_optimizers_extra.py


def test_gwo_spends_exactly_the_budget() -> None:
    assert solve(GreyWolf(), 20, 25, seed=1).nfev == 20 * 26


def test_the_budget_cuts_an_evaluation_that_would_exceed_it() -> None:
    search = curveplan.Search(sphere, LOWER, UPPER, curveplan.Budget(10, 3, max_evaluations=25))
    result = GreyWolf().optimize(search, np.random.default_rng(0))
    assert search.nfev == result.nfev == 25
    assert result.status == 1 and result.message == "the evaluation budget was spent"


def test_a_callback_can_stop_the_run() -> None:
    calls = []

    def stop_after_three(intermediate: curveplan.OptimizeResult) -> None:
        calls.append(intermediate.nit)
        if len(calls) == 3:
            raise StopIteration

    res = solve(GreyWolf(), 10, 50, seed=0, callback=stop_after_three)
    assert calls == [0, 1, 2]
    assert res.status == 2 and res.nit == 2 and res.nfev == 30


def test_first_feasible_iteration_is_recorded() -> None:
    def feasible_late(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        fit, _ = sphere(X)
        ok = fit > -1.0  # only near the optimum; the infeasible rest still slopes towards it
        return np.where(ok, fit, fit - 100.0), ok

    res = solve(GreyWolf(), 20, 40, seed=2, objective=feasible_late)
    assert res.success and res.first_feasible_iteration is not None and res.first_feasible_iteration > 0
    never = solve(GreyWolf(), 5, 3, seed=2, objective=lambda X: (np.zeros(len(X)), np.zeros(len(X), bool)))
    assert not never.success and never.first_feasible_iteration is None
