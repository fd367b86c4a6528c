"""The search's contracts: an optimizer's (:func:`check_optimizer`, on a smooth function, or for a planner on a
polyline problem) and a constraint handler's ranking (:func:`check_constraint`)."""

from __future__ import annotations

import numpy as np

from ..interfaces import ConstraintHandler, Optimizer
from ..result import OptimizeResult
from ..search import Budget, Search
from ._common import check_identity, fail


def _sphere(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centre = np.linspace(0.3, 0.7, X.shape[1])
    return -((X - centre) ** 2).sum(axis=1), np.ones(len(X), dtype=bool)


def _solve(cls: type[Optimizer], seed: int, budget: Budget, seen: list[np.ndarray]) -> OptimizeResult:
    def objective(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        seen.append(X.copy())
        return _sphere(X)

    search = Search(objective, np.zeros(4), np.ones(4), budget)
    return cls(cls.Options()).optimize(search, np.random.default_rng(seed))


def check_optimizer(cls: type[Optimizer], population: int = 12, iterations: int = 15) -> None:
    """Every evaluated point lies in the bounds; the evaluations stay within the budget; one iteration is
    closed after the initial population and one per iteration; a seed gives the same run twice and another
    seed another run; on a smooth function the best fitness improves on the initial population's."""
    who = check_identity(cls, "optimizer")
    population = max(population, cls.min_population)
    budget = Budget(population, iterations)
    if cls.needs_problem:
        _check_planner(who, cls, budget)
        return
    seen: list[np.ndarray] = []
    first = _solve(cls, 1, budget, seen)
    X = np.concatenate(seen)
    if np.any(X < 0.0) or np.any(X > 1.0):
        fail(who, "evaluated a point outside the bounds")
    if first.nfev > budget.evaluations:
        fail(who, f"spent {first.nfev} evaluations of a budget of {budget.evaluations}")
    if first.nit != iterations or len(first.history) != iterations + 1:
        fail(who, f"must call end_iteration once after the initial population and once per iteration: "
              f"{len(first.history)} calls for {iterations} iterations")
    if first.x is None:
        fail(who, "evaluated points, but its result has no best point (x is None)")
    again = _solve(cls, 1, budget, [])
    other = _solve(cls, 2, budget, [])
    if again.history != first.history or again.x is None or not np.array_equal(again.x, first.x):
        fail(who, "the same seed gave a different run: draw only from the rng passed in")
    if other.x is not None and np.array_equal(other.x, first.x):
        fail(who, "two seeds gave the same best point: is the rng used at all?")
    if not first.history[-1] > first.history[0]:
        fail(who, "did not improve on its initial population on a smooth function")


#: The problem a planner (``Optimizer.needs_problem``) is checked on: a polyline (degree-1 B-spline) family
#: among the five obstacles of demo/five-obstacles.
_PLANNER_CONFIG = {"scenario": {"name": "demo/five-obstacles"}, "path": {"family": "bspline", "degree": 1,
                                                                        "control_points": 12, "samples": 703},
                   "optimizer": {"name": "random"}}


def _check_planner(who: str, cls: type[Optimizer], budget: Budget) -> None:
    """check_optimizer for a planner: on :data:`_PLANNER_CONFIG`, its evaluations stay in the bounds and the
    budget, it finds a route, and a seed gives the same route twice."""
    from ..run import build_problem

    problem = build_problem(_PLANNER_CONFIG)
    found = []
    for seed in (1, 1):
        seen: list[np.ndarray] = []

        def objective(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            seen.append(X.copy())  # noqa: B023 - called within this iteration
            return problem.objective(X)

        search = Search(objective, problem.lower, problem.upper, budget, problem=problem)
        found.append(cls(cls.Options()).optimize(search, np.random.default_rng(seed)))
        X = np.concatenate(seen) if seen else np.empty((0, problem.n_var))
        if np.any(X < problem.lower) or np.any(X > problem.upper):
            fail(who, "evaluated a point outside the bounds")
        if found[-1].nfev > budget.evaluations:
            fail(who, f"spent {found[-1].nfev} evaluations of a budget of {budget.evaluations}")
    first, again = found
    if first.x is None:
        fail(who, "found no route on demo/five-obstacles")
    if again.x is None or not np.array_equal(again.x, first.x):
        fail(who, "the same seed gave a different route: seed the planner from the rng passed in")


def check_constraint(cls: type[ConstraintHandler], samples: int = 50) -> None:
    """Every feasible route ranks above every infeasible one, whatever the lengths; among feasible routes a
    shorter one ranks higher; fitness is (P,) and finite."""
    who = check_identity(cls, "constraint handler")
    handler = cls(cls.Options())
    rng = np.random.default_rng(0)
    P = 64
    length = rng.uniform(1.0, 1e4, P)
    violated = rng.random((P, 3, samples)) < rng.uniform(0.0, 0.3, (P, 1, 1))
    violated[: P // 2] = False
    violated[P // 2:, 0, 0] = True  # at least one violation in every other route
    fitness = handler.fitness(length, violated)
    if fitness.shape != (P,) or not np.all(np.isfinite(fitness)):
        fail(who, f"fitness must be a finite array of shape ({P},)")
    if not fitness[: P // 2].min() > fitness[P // 2:].max():
        fail(who, "an infeasible route ranks at or above a feasible one")
    order = np.argsort(length[: P // 2])
    if not np.all(np.diff(fitness[: P // 2][order]) < 0):
        fail(who, "among feasible routes a shorter one must rank higher")
