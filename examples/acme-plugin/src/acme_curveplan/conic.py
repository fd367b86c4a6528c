"""Checker ``conic``: ellipses and circles by their equations, every other kind through its outline polygon.

Inside is exact for both conics. Distances are exact for circles; for an ellipse and for outline kinds they are
measured to the polygon of ``outline(tolerance)`` and lowered by ``tolerance``: that polygon is inscribed and
strays at most ``tolerance`` from the true boundary, so the result never exceeds the true distance.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import shapely

from curveplan import Checker, Circle, CollisionModel, Obstacle, Scenario
from curveplan.plugin import ToleranceOptions, point_segment_distance2

from .ellipse import Ellipse


class ConicModel(CollisionModel):
    """The compiled obstacles: circles as (centre, radius), all others as a prepared shapely polygon."""

    has_distance: ClassVar[bool] = True

    def __init__(self, obstacles: tuple[Obstacle, ...], tolerance: float) -> None:
        self.n_obstacles = len(obstacles)
        self._obstacles = obstacles
        self._tolerance = tolerance
        self._polygons = {i: shapely.Polygon(ob.outline(tolerance)) for i, ob in enumerate(obstacles)
                          if not isinstance(ob, Circle)}
        shapely.prepare(list(self._polygons.values()))

    def inside(self, points: np.ndarray) -> np.ndarray:
        x, y = points[..., 0], points[..., 1]  # (P, n) each
        out = np.empty((points.shape[0], self.n_obstacles, points.shape[1]), dtype=bool)
        for i, ob in enumerate(self._obstacles):
            if isinstance(ob, Circle):
                out[:, i] = (x - ob.center[0]) ** 2 + (y - ob.center[1]) ** 2 <= ob.radius**2
            elif isinstance(ob, Ellipse):
                out[:, i] = ob.contains(x, y)
            else:
                out[:, i] = shapely.intersects_xy(self._polygons[i], x, y)
        return out

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        P, N = a.shape[:2]
        segments = shapely.linestrings(np.stack([a, b], axis=-2).reshape(-1, 2, 2))  # a == b: a point, length 0
        out = np.empty((P, self.n_obstacles, N))
        for i, ob in enumerate(self._obstacles):
            if isinstance(ob, Circle):
                (cx, cy), d = ob.center, b - a
                gap = np.sqrt(point_segment_distance2(cx, cy, a[..., 0], a[..., 1], d[..., 0], d[..., 1])) - ob.radius
            else:
                gap = shapely.distance(self._polygons[i], segments).reshape(P, N) - self._tolerance
            out[:, i] = np.maximum(gap, 0.0)
        return out


class Conic(Checker):
    """Exact point tests for ellipses and circles; any other kind with an outline through its polygon."""

    name = "conic"
    description = "ellipses and circles by their equations, other kinds through their outline polygon"
    kinds: ClassVar[tuple[str, ...]] = ("ellipse", "circle")
    accepts_outlines: ClassVar[bool] = True
    Options = ToleranceOptions  # the `tolerance` key; None: 1e-4 of the scenario's extent

    def _compile(self, scenario: Scenario) -> ConicModel:
        return ConicModel(scenario.obstacles, self.options.resolve(scenario.extent))
