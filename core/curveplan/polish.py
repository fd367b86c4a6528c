"""A bounded local refinement of an optimizer's best route, within the run's own evaluation budget.

``[optimizer] polish = true`` keeps back :func:`reserve` evaluations from the optimizer and spends them on
scipy.optimize's Nelder-Mead (derivative-free, bounded) started at the optimizer's best feasible point. Every
evaluation goes through the same :class:`~curveplan.Search`, so it is counted against the one budget and the
best point can only improve. Nelder-Mead rather than a gradient method: the fitness is a death penalty or
Deb's graded rule, flat or kinked where routes touch obstacles.
"""

from __future__ import annotations

import math

import numpy as np

from .search import Budget, Search, SearchStopped

__all__ = ["reserve", "polish", "initial_simplex", "SHARE", "SIMPLEX_STEP"]

#: The share of the evaluation allowance kept back for polishing (at least 2 (k + 1), a simplex and a step).
SHARE = 0.1

#: The first simplex's edge, as a share of each variable's range.
SIMPLEX_STEP = 0.02


def reserve(budget: Budget, n_var: int) -> int:
    """How many of *budget*'s evaluations polishing keeps back for a problem of *n_var* variables (at most
    all but one population)."""
    want = max(2 * (n_var + 1), math.ceil(SHARE * budget.evaluations))
    return max(0, min(want, budget.evaluations - budget.population))


def initial_simplex(x0: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Nelder-Mead's first simplex (k + 1, k) around *x0* inside the bounds: *x0* and one vertex per variable,
    moved by :data:`SIMPLEX_STEP` of its range (down where up would leave the bounds)."""
    step = SIMPLEX_STEP * (upper - lower)
    return np.vstack([x0, np.clip(x0 + np.diag(np.where(x0 + step <= upper, step, -step)), lower, upper)])


def polish(search: Search, x0: np.ndarray) -> None:
    """Nelder-Mead from *x0* inside the search's bounds, until the search's budget is spent (or the method
    converges); then one more iteration is closed, so the history shows the polish as its last step."""
    from scipy.optimize import minimize  # here: scipy.optimize costs 0.2 s to import

    lower, upper = search.lower, search.upper
    if search.remaining > 0:
        simplex = initial_simplex(x0, lower, upper)

        def negated(x: np.ndarray) -> float:
            return -float(search.evaluate(np.clip(x, lower, upper)[None])[0])

        try:
            minimize(negated, x0, method="Nelder-Mead", bounds=list(zip(lower, upper)),
                     options={"maxfev": search.remaining, "initial_simplex": simplex, "xatol": 0.0, "fatol": 0.0})
        except SearchStopped:
            pass  # the budget ran out inside scipy: what was evaluated is recorded
    search.end_iteration()
