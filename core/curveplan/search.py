"""The budget and the search context through which an optimizer sees its problem.

Evaluations are counted here, centrally, not by each optimizer: every optimizer gets the same
``population * (iterations + 1)`` evaluations (the initial population plus one per iteration) unless the
budget says otherwise, and the search refuses to evaluate past it. The search also keeps the best point,
the best fitness per iteration and the iteration at which a collision-free route was first evaluated, so
what a run reports does not depend on each optimizer's bookkeeping.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .result import STATUS_MESSAGES, OptimizeResult

if TYPE_CHECKING:
    from .problem import RouteProblem

__all__ = ["Budget", "Search", "SearchStopped", "ARCHIVE", "START_SPREAD"]

#: How many of the best feasible points a search keeps at least, for verification after the run.
ARCHIVE = 1024

#: The standard deviation of the initial points drawn around each start, as a share of each variable's range.
START_SPREAD = 0.02


@dataclasses.dataclass(frozen=True)
class Budget:
    """How much an optimizer may spend.

    :param population: individuals per iteration (P); the paper's 20 by default (also ``[optimizer]``'s).
    :param iterations: iterations after the initial population; the paper's 25 by default.
    :param max_evaluations: total objective evaluations allowed; ``population * (iterations + 1)`` if None.
    """

    population: int = 20
    iterations: int = 25
    max_evaluations: int | None = None

    @property
    def evaluations(self) -> int:
        """The evaluation allowance."""
        if self.max_evaluations is not None:
            return self.max_evaluations
        return self.population * (self.iterations + 1)


class SearchStopped(Exception):
    """Raised inside an optimizer by :class:`Search` to end it; caught by :meth:`curveplan.Optimizer.optimize`
    alone. ``status`` says why."""

    def __init__(self, status: int) -> None:
        self.status = status
        super().__init__(STATUS_MESSAGES[status])


Objective = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class Search:
    """What an optimizer is given: bounds, budget and a counted, recorded objective.

    :param objective: maps decision variables (P, k) to ``(fitness (P,), feasible (P,))``; fitness is
        maximized.
    :param lower: lower bounds (k,).
    :param upper: upper bounds (k,).
    :param budget: population, iterations and evaluation allowance.
    :param callback: called as ``callback(intermediate_result)`` with an :class:`OptimizeResult` after each
        iteration; raising ``StopIteration`` ends the run (as in scipy.optimize).
    :param starts: points (M, k) inside the bounds, best first, around which part of the initial population
        is drawn (the fits of the shortest paths of distinct homotopy classes); None or empty: all uniform.
    :param start_share: the share of the initial population drawn around *starts*, in (0, 1].
    :param problem: the route problem the objective evaluates, for optimizers that plan in its scenario
        rather than search a black box (``Optimizer.needs_problem``: OMPL's planners); None for a bare
        objective.
    """

    def __init__(self, objective: Objective, lower: np.ndarray, upper: np.ndarray, budget: Budget,
                 callback: Callable[[OptimizeResult], Any] | None = None, *, starts: np.ndarray | None = None,
                 start_share: float = 0.5, problem: RouteProblem | None = None) -> None:
        self.problem = problem
        self._objective = objective
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.budget = budget
        self._callback = callback
        self.starts = None if starts is None or len(starts) == 0 else np.asarray(starts, dtype=float)
        self.start_share = float(start_share)
        self._slack = 1e-9 * np.maximum(1.0, np.abs(self.upper - self.lower))
        self._low, self._high = self.lower - self._slack, self.upper + self._slack  # what evaluate accepts
        self.nfev = 0
        self.history: list[float] = []
        self.best_x: np.ndarray | None = None
        self.best_fitness = -np.inf
        self.best_feasible = False
        self.first_feasible_iteration: int | None = None
        self._archive_x: list[np.ndarray] = []
        self._archive_f: list[np.ndarray] = []
        self._archived = 0

    @property
    def n_var(self) -> int:
        """The number k of decision variables."""
        return self.lower.size

    @property
    def population(self) -> int:
        """P, the population the budget is for."""
        return self.budget.population

    @property
    def iterations(self) -> int:
        """The number of iterations after the initial population."""
        return self.budget.iterations

    @property
    def nit(self) -> int:
        """Iterations completed after the initial population (0 until it closes its first one)."""
        return max(len(self.history) - 1, 0)

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """*n* points (n, k) drawn uniformly in the bounds from *rng*."""
        return self.lower + rng.random((n, self.n_var)) * (self.upper - self.lower)

    def initial_population(self, rng: np.random.Generator) -> np.ndarray:
        """The first population (P, k) of an optimizer, P = :attr:`population`: uniform in the bounds, or,
        given :attr:`starts` (M, k), ``S = round(start_share * P)`` (at least 1) rows around them and the
        other P - S uniform.

        The S rows go to the starts in turn (row r to start r mod M, so the first starts are the ones kept
        when S < M: the warm start's are ordered best first); the first time each start comes, it is taken
        as it is, later ones add a Gaussian step of standard deviation :data:`START_SPREAD` times each
        variable's range, clipped to the bounds.

        Every optimizer draws its initial population here, so that how it is drawn is decided in one place.
        """
        if self.starts is None:
            return self.uniform(rng, self.population)
        count = min(self.population, max(1, round(self.start_share * self.population)))
        around = self.starts[np.arange(count) % len(self.starts)]
        step = rng.normal(size=around.shape) * (START_SPREAD * (self.upper - self.lower))
        step[: len(self.starts)] = 0.0
        warm = np.clip(around + step, self.lower, self.upper)
        return np.concatenate([warm, self.uniform(rng, self.population - count)])

    @property
    def remaining(self) -> int:
        """Evaluations left in the budget."""
        return self.budget.evaluations - self.nfev

    def evaluate(self, X: Any) -> np.ndarray:
        """Fitness (P,) of the decision variables X (P, k), counted against the budget.

        When fewer than P evaluations remain, the first rows that fit are evaluated and recorded, then the
        search stops the optimizer.

        :raises ValueError: X is not (P, k) or leaves the bounds (a bug in the optimizer).
        """
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.n_var:
            raise ValueError(f"optimizer evaluated X of shape {X.shape}; expected (P, {self.n_var})")
        if ((X < self._low) | (X > self._high)).any():
            raise ValueError("optimizer evaluated a point outside the bounds")
        remaining = self.remaining
        if remaining <= 0:
            raise SearchStopped(1)
        cut = X.shape[0] > remaining
        X = X[:remaining]
        fitness, feasible = self._objective(X)
        self.nfev += X.shape[0]
        self._record(X, fitness, feasible)
        if cut:
            raise SearchStopped(1)
        return fitness

    def end_iteration(self) -> None:
        """Close an iteration: record the best fitness so far and call the callback."""
        self.history.append(float(self.best_fitness))
        if self._callback is not None:
            try:
                self._callback(self.result(0))
            except StopIteration:
                raise SearchStopped(2) from None

    def result(self, status: int) -> OptimizeResult:
        """The search's outcome so far, with *status* a key of :data:`STATUS_MESSAGES`."""
        return OptimizeResult(
            x=None if self.best_x is None else self.best_x.copy(),
            fun=float(self.best_fitness),
            success=self.best_feasible,
            status=status,
            message=STATUS_MESSAGES[status],
            nit=self.nit,
            nfev=self.nfev,
            history=tuple(self.history),
            first_feasible_iteration=self.first_feasible_iteration,
        )

    def _record(self, X: np.ndarray, fitness: np.ndarray, feasible: np.ndarray) -> None:
        if X.shape[0] == 0:
            return
        i = int(fitness.argmax())
        if fitness[i] > self.best_fitness:
            self.best_fitness = float(fitness[i])
            self.best_x = X[i].copy()
            self.best_feasible = bool(feasible[i])
        if feasible.any():
            if self.first_feasible_iteration is None:
                self.first_feasible_iteration = len(self.history)
            self._archive_x.append(X[feasible])
            self._archive_f.append(fitness[feasible])
            self._archived += int(np.count_nonzero(feasible))
            if self._archived > 4 * ARCHIVE:
                X, f = self.feasible_seen()
                self._archive_x, self._archive_f = [X[:ARCHIVE]], [f[:ARCHIVE]]
                self._archived = min(ARCHIVE, f.size)

    def feasible_seen(self) -> tuple[np.ndarray, np.ndarray]:
        """The feasible points evaluated so far, best first, and their fitness: ``(X (F, k), fitness (F,))``.

        At least the best :data:`ARCHIVE` of them are kept; the runner verifies them when the best one fails
        verification.
        """
        if not self._archive_x:
            return np.empty((0, self.n_var)), np.empty(0)
        X, f = np.concatenate(self._archive_x), np.concatenate(self._archive_f)
        order = np.argsort(-f, kind="stable")
        return X[order], f[order]
