"""Result objects: one optimizer's outcome (:class:`OptimizeResult`, field names as in scipy.optimize)."""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["OptimizeResult", "STATUS_MESSAGES"]

#: Why a search ended, by status code.
STATUS_MESSAGES = {
    0: "the iteration budget was completed",
    1: "the evaluation budget was spent",
    2: "stopped by the callback",
}


@dataclasses.dataclass(frozen=True)
class OptimizeResult:
    """The outcome of one optimizer on one problem, fitness maximized.

    The field names are scipy.optimize's, with two differences in meaning: ``fun`` is the largest fitness
    found (curveplan maximizes 1/length, as the paper does; scipy minimizes), and ``success`` says whether
    the best point is a feasible route (scipy: whether the solver ended normally; here ``status`` and
    ``message`` say that).

    :ivar x: best decision variables found (k,), or None when nothing was evaluated.
    :ivar fun: their fitness (the maximum found).
    :ivar success: whether that best point is feasible (collision-free).
    :ivar status: key of :data:`STATUS_MESSAGES`.
    :ivar message: why the search ended.
    :ivar nit: iterations after the initial population.
    :ivar nfev: objective evaluations, counted by the search.
    :ivar history: best fitness after the initial population and after each iteration (nit + 1 values).
    :ivar first_feasible_iteration: the iteration in which a collision-free route was first evaluated
        (0 is the initial population), or None.
    """

    x: np.ndarray | None
    fun: float
    success: bool
    status: int
    message: str
    nit: int
    nfev: int
    history: tuple[float, ...]
    first_feasible_iteration: int | None

    def __repr__(self) -> str:
        return (f"OptimizeResult(message={self.message!r}, success={self.success}, fun={self.fun!r}, "
                f"x={None if self.x is None else self.x.tolist()}, nit={self.nit}, nfev={self.nfev}, "
                f"first_feasible_iteration={self.first_feasible_iteration})")
