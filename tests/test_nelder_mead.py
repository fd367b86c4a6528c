"""curveplan.nelder_mead: the generator asks for the points scipy.optimize's bounded Nelder-Mead evaluates,
in the same order, with the same values sent back (scipy itself is the reference)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from curveplan.nelder_mead import nelder_mead
from curveplan.polish import initial_simplex


def _rosenbrock(x: np.ndarray) -> float:
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def _steps(x: np.ndarray) -> float:
    """A flat, kinked function (a share of violated pieces is): ties, contractions and shrinks."""
    return float(np.floor(4.0 * np.abs(x - 0.3)).sum())


@pytest.mark.parametrize("function", [_rosenbrock, _steps])
@pytest.mark.parametrize("start", [[-0.9, 0.8, 0.5], [0.99, -0.99, 0.0], [1.0, 1.0, -1.0]])
def test_the_points_are_scipys(function, start) -> None:
    lower, upper = np.full(3, -1.0), np.full(3, 1.0)
    x0 = np.asarray(start, dtype=float)
    asked: list[np.ndarray] = []

    def recorded(x: np.ndarray) -> float:
        asked.append(np.array(x))
        return function(x)

    minimize(recorded, x0, method="Nelder-Mead", bounds=list(zip(lower, upper)),
             options={"maxfev": 150, "initial_simplex": initial_simplex(x0, lower, upper), "xatol": 0.0,
                      "fatol": 0.0})
    steps = nelder_mead(initial_simplex(x0, lower, upper), lower, upper)
    mine = [next(steps)]
    try:
        while len(mine) < len(asked):
            mine.append(steps.send(function(mine[-1])))
    except StopIteration:
        pass
    assert len(mine) == len(asked) and len(asked) >= 40
    np.testing.assert_array_equal(np.array(mine), np.array(asked))


def test_a_collapsed_simplex_stops() -> None:
    """A constant function on a simplex squeezed to a point by the bounds: scipy's convergence test (every
    vertex and value equal) ends the generator."""
    lower = upper = np.zeros(2)
    steps = nelder_mead(np.zeros((3, 2)), lower, upper)
    asked = [next(steps)]
    with pytest.raises(StopIteration):
        while True:
            asked.append(steps.send(0.0))
    assert len(asked) == 3
