"""Plugin: the paper's analytic point tests (Section III.C), vectorized over whole populations.

Each obstacle becomes a closed-form test on the coordinate arrays x, y of shape (P, n). As in the paper's
Section III.B, every point outside an obstacle's *checking area* (here its bounding box) is in the free
area at once; only the points inside that box get the obstacle's own test:

- rectangle (Fig. 2): inside iff a <= x <= b and c <= y <= d (the box test is the whole test).
- circle (Fig. 3, Eq. 8): the checking area is the square ABCD around the circle; inside iff the distance
  to the centre is at most R (compared squared).
- triangle (Fig. 4), a polygon of three vertices: the paper's angle test. With vertices A, B, C, a point P is
  inside iff the direction A->P lies in the angle between A->B and A->C and the direction C->P lies in the
  angle between C->A and C->B; the two angular sectors meet exactly in the triangle. The printed criterion
  ``|theta_p1 - theta_1| > dtheta_1`` compares absolute angles, which is ambiguous where angles wrap at
  +-pi; here each angle is measured *relative to one edge* with ``arctan2(cross, dot)``, a signed value in
  (-pi, pi] that never wraps inside a triangle's sector (every sector is narrower than pi), and P is in the
  sector iff that value has the sector's sign and a magnitude of at most its width.
- polygon with more vertices: the even-odd crossing-number test (a horizontal ray from P crosses the
  boundary an odd number of times), evaluated for every point at once, one edge at a time. Points exactly on
  an edge of such a polygon may come out either way (the rule is exact elsewhere).

Written by hand rather than with shapely because these tests are the paper's method, and because on arrays of
a population's points they are several times faster than a prepared-geometry query (benchmarks/).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

import curveplan
from curveplan import Checker, Circle, CollisionModel, Obstacle, Polygon, Rectangle, Scenario

Test = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _rectangle(ob: Rectangle) -> None:
    """None: a rectangle's checking area is the rectangle, so the box test is the whole test."""
    return None


def _circle(ob: Circle) -> Test:
    (cx, cy), r2 = ob.center, ob.radius**2
    return lambda x, y: (x - cx) ** 2 + (y - cy) ** 2 <= r2


def _in_sector(x: np.ndarray, y: np.ndarray, apex: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Whether (x, y) lies in the closed angle at *apex* from the ray towards *first* to the ray towards
    *second* (the narrower way round)."""
    e = first - apex
    width = np.arctan2(e[0] * (second - apex)[1] - e[1] * (second - apex)[0], e @ (second - apex))
    dx, dy = x - apex[0], y - apex[1]
    angle = np.arctan2(e[0] * dy - e[1] * dx, e[0] * dx + e[1] * dy)
    return (angle * np.sign(width) >= 0.0) & (np.abs(angle) <= abs(width))


def _triangle(ob: Polygon) -> Test:
    a, b, c = np.asarray(ob.vertices, dtype=float)
    return lambda x, y: _in_sector(x, y, a, b, c) & _in_sector(x, y, c, a, b)


def _crossing(ob: Polygon) -> Test:
    ring = np.asarray(ob.vertices, dtype=float)
    edges = list(zip(ring, np.roll(ring, -1, axis=0)))

    def test(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        inside = np.zeros(np.broadcast(x, y).shape, dtype=bool)
        for (x0, y0), (x1, y1) in edges:
            if y0 == y1:
                continue  # a horizontal edge never crosses a horizontal ray
            straddles = (y0 > y) != (y1 > y)
            inside ^= straddles & (x < x0 + (y - y0) * (x1 - x0) / (y1 - y0))
        return inside

    return test


def _polygon(ob: Polygon) -> Test:
    return _triangle(ob) if len(ob.vertices) == 3 else _crossing(ob)


_BUILDERS: dict[str, Callable[[Obstacle], Test | None]] = {
    "rectangle": _rectangle,  # type: ignore[dict-item]
    "circle": _circle,  # type: ignore[dict-item]
    "polygon": _polygon,  # type: ignore[dict-item]
}


class AnalyticModel(CollisionModel):
    """A scenario's obstacles as closed-form point tests, each behind its checking area."""

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self._tests = [(ob.bbox(), _BUILDERS[ob.name](ob)) for ob in obstacles]
        self.n_obstacles = len(obstacles)

    def inside(self, points: np.ndarray) -> np.ndarray:
        x, y = points[..., 0], points[..., 1]
        out = np.empty((points.shape[0], self.n_obstacles, points.shape[1]), dtype=bool)
        for i, ((xmin, xmax, ymin, ymax), test) in enumerate(self._tests):
            check = (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)
            if test is not None and check.any():
                check[check] = test(x[check], y[check])
            out[:, i] = check
        return out


class Analytic(Checker):
    """The paper's curve-point analysis: closed-form inside tests per obstacle kind."""

    name = "analytic"
    description = "the paper's analytic point tests (rectangle, circle by Eq. 8, triangle by angles, polygon)"
    kinds = tuple(_BUILDERS)

    def _compile(self, scenario: Scenario) -> AnalyticModel:
        return AnalyticModel(scenario.obstacles)


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [Analytic]
