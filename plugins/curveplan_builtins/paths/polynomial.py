"""Plugin: the quartic polynomial path of the paper's Section V.E (Eqs. 17-19).

The route is y(x) = a4 x^4 + a3 x^3 + a2 x^2 + a1 x + a0 from the start (x0, y0) to the goal (xf, yf). The
decision variables are a4, a3, a2 (Eq. 17); a1 and a0 follow from the two boundary conditions. The printed
Eq. 18 has sign errors; the conditions y(x0) = y0, y(xf) = yf give

    a1 = (yf - y0 - a4 (xf^4 - x0^4) - a3 (xf^3 - x0^3) - a2 (xf^2 - x0^2)) / (xf - x0)
    a0 = y0 - a4 x0^4 - a3 x0^3 - a2 x0^2 - a1 x0.

As a parametric curve, x = x0 + (xf - x0) t and P(t) = (x, y(x)) for t in [0, 1]; then
|P'(t)| = |xf - x0| sqrt(1 + y'(x)^2), so the base class's Simpson rule over |P'(t)| is Eq. 19's length
integral over x. A start and goal with equal x make the family inapplicable (the route would be vertical).

The paper does not print the coefficients' bounds. The defaults, a4 in [-0.05, 0.05], a3 in [-0.5, 0.5],
a2 in [-2, 2], hold Table VI's solutions (|a4| ~ 0.004, |a3| ~ 0.02, |a2| ~ 0.4) with room to spare, and keep
every term of the polynomial within the same order of magnitude on the paper's worlds (|x| <= 15): a
coefficient box much larger than that makes almost every candidate leave the world by orders of magnitude.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import curveplan
from curveplan import InapplicableError, PathFamily
from curveplan.plugin import check_interval

__all__ = ["Polynomial"]


class Polynomial(PathFamily):
    """Quartic y(x) through start and goal; decision variables a4, a3, a2 (the paper's Eq. 17)."""

    name = "polynomial"
    description = "quartic y(x) = a4 x^4 + ... + a0 through start and goal (Eqs. 17-19); searches a4, a3, a2"

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: search interval of a4, [low, high].
        a4: tuple[float, ...] = (-0.05, 0.05)
        #: search interval of a3, [low, high].
        a3: tuple[float, ...] = (-0.5, 0.5)
        #: search interval of a2, [low, high].
        a2: tuple[float, ...] = (-2.0, 2.0)

        def __post_init__(self) -> None:
            for key in ("a4", "a3", "a2"):
                check_interval(getattr(self, key), key)

    def __init__(self, scenario: curveplan.Scenario, options: object = None, samples: int = 700) -> None:
        super().__init__(scenario, options, samples)  # first: it refuses a 3-D scenario (dims)
        (x0, _), (xf, _) = scenario.start, scenario.goal
        if x0 == xf:
            raise InapplicableError(
                f"path family 'polynomial' needs start and goal at different x (a route y(x) cannot run "
                f"vertically), got x = {x0:g} for both; use the 'bezier' family")

    def _variables(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        o = self.options
        return ["a4", "a3", "a2"], np.array([o.a4[0], o.a3[0], o.a2[0]]), np.array([o.a4[1], o.a3[1], o.a2[1]])

    def coefficients(self, params: np.ndarray) -> np.ndarray:
        """All five coefficients (P, 5), [a4, a3, a2, a1, a0], from the decision variables (P, 3)."""
        (x0, y0), (xf, yf) = self.scenario.start, self.scenario.goal
        X = np.asarray(params, dtype=float).reshape(-1, 3)
        a4, a3, a2 = X[:, 0], X[:, 1], X[:, 2]
        a1 = (yf - y0 - a4 * (xf**4 - x0**4) - a3 * (xf**3 - x0**3) - a2 * (xf**2 - x0**2)) / (xf - x0)
        a0 = y0 - a4 * x0**4 - a3 * x0**3 - a2 * x0**2 - a1 * x0
        return np.column_stack([a4, a3, a2, a1, a0])

    def _x(self, t: np.ndarray | None) -> np.ndarray:
        (x0, _), (xf, _) = self.scenario.start, self.scenario.goal
        return x0 + (xf - x0) * (self.t if t is None else np.asarray(t, dtype=float))

    def _points(self, params: np.ndarray, t: np.ndarray | None) -> np.ndarray:
        x = self._x(t)
        c = self.coefficients(params)
        y = (((c[:, 0:1] * x + c[:, 1:2]) * x + c[:, 2:3]) * x + c[:, 3:4]) * x + c[:, 4:5]
        return np.stack([np.broadcast_to(x, y.shape), y], axis=-1)

    def _fit(self, t: np.ndarray, target: np.ndarray, guess: np.ndarray | None) -> np.ndarray:
        # y(x) = (the line through start and goal) + sum over p = 4, 3, 2 of a_p (x^p - its own such line):
        # linear in a4, a3, a2, and x(t) does not depend on them, so the fit is a linear solve on y
        (x0, y0), (xf, yf) = self.scenario.start, self.scenario.goal
        x = self._x(t)
        share = (x - x0) / (xf - x0)
        columns = np.column_stack([x**p - (x0**p + share * (xf**p - x0**p)) for p in (4, 3, 2)])
        coefficients, *_ = np.linalg.lstsq(columns, target[:, 1] - (y0 + share * (yf - y0)), rcond=None)
        return coefficients

    def _derivative(self, params: np.ndarray, t: np.ndarray | None, order: int) -> np.ndarray:
        (x0, _), (xf, _) = self.scenario.start, self.scenario.goal
        x = self._x(t)
        c = self.coefficients(params)
        # d^k y / dx^k: the term a_p x^p becomes p! / (p - k)! a_p x^(p - k) (gone for p < k).
        y = np.zeros((c.shape[0], x.size))
        for j, p in enumerate(range(4, -1, -1)):
            if p >= order:
                y = y + (math.perm(p, order) * c[:, j : j + 1]) * x ** (p - order)
        dx = xf - x0
        xs = np.full_like(y, dx if order == 1 else 0.0)
        return np.stack([xs, y * dx**order], axis=-1)

    def _acceleration_bound(self, params: np.ndarray) -> np.ndarray:
        # P''(t) = (0, (xf - x0)^2 y''(x)) with y'' = 12 a4 x^2 + 6 a3 x + 2 a2, a quadratic: its largest
        # magnitude on [x0, xf] is at an end or at its vertex when the vertex lies inside.
        (x0, _), (xf, _) = self.scenario.start, self.scenario.goal
        c = self.coefficients(params)
        q2, q1, q0 = 12.0 * c[:, 0], 6.0 * c[:, 1], 2.0 * c[:, 2]
        lo, hi = min(x0, xf), max(x0, xf)
        ends = np.maximum(np.abs(q2 * lo**2 + q1 * lo + q0), np.abs(q2 * hi**2 + q1 * hi + q0))
        with np.errstate(divide="ignore", invalid="ignore"):
            vx = np.where(q2 != 0.0, -q1 / np.where(q2 != 0.0, 2.0 * q2, 1.0), lo)
        vx = np.clip(vx, lo, hi)
        vertex = np.abs(q2 * vx**2 + q1 * vx + q0)
        bound = np.maximum(ends, vertex) * (xf - x0) ** 2
        return bound * (1.0 + 1e-12) + 1e-300  # a hair above, for the rounding of the evaluation


@curveplan.hookimpl
def curveplan_register_path_families() -> list[type[PathFamily]]:
    return [Polynomial]
