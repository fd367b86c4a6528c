"""Plugin: the ``shapely`` checker, obstacles as prepared shapely 2 geometries queried with array functions.

Compiling turns each obstacle into one geometry, once:

- rectangle: ``shapely.box`` (exact); polygon: its vertices and holes (exact);
- circle: no polygon at all. Inside is ``|p - c| <= R`` and the distance is ``max(0, d(c, segment) - R)``
  with ``shapely.distance`` from the centre point to the segments: exact, simpler and faster than a
  polygonized disc;
- any other kind (a curve-bounded region from another plugin): the polygon of its ``outline(tolerance)``
  with the holes of its ``interiors(tolerance)``.
  That ring's vertices lie on the true boundary, so it strays from it by at most ``tolerance``; the distance
  to such an obstacle is reported as ``max(0, d - tolerance)`` so that it stays a lower bound of the true
  distance, and inside is the polygon's own test (exact except within ``tolerance`` of the boundary).

``tolerance`` (option, absolute) defaults to 1e-4 of the scenario's extent (the diagonal of its bounds); it is
the continuous test's tolerance tau, and outlines are polygonized at a quarter of it
(``ToleranceOptions.outline_tolerance``), so that the test stays tight within tau.

Queries never loop over points or obstacles in Python: the shared grid broad phase
(:class:`._broad.BoxGrid`) gives the candidate (point, obstacle) pairs, and ``shapely.intersects_xy`` takes
an array of the pairs' prepared geometries with their coordinates (closed sets: boundary points intersect).
The continuous test (``pieces_violate``) builds the candidate segments with one ``shapely.linestrings`` call
and asks one ``shapely.dwithin``. Distances build every segment of the population with one
``shapely.linestrings`` call (``shapely.points`` when a == b) and measure them against every obstacle with
one broadcast ``shapely.distance``.

Geometries are rebuilt per process (prepared geometries and trees do not pickle; the scenario does).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar, cast

import numpy as np

import curveplan
from curveplan import Checker, Circle, Obstacle, Polygon, Rectangle, Scenario
from curveplan.plugin import ToleranceOptions, near_segment

from ._broad import BRUTE_MAX, CHORD_RUN, RUN, BoxGrid, GridModel, disc_sides, few_pairs, obstacle_boxes

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry


class ShapelyModel(GridModel):
    """A scenario's obstacles as prepared shapely geometries (circles as centre and radius), behind the
    shared grid broad phase (:class:`._broad.BoxGrid`) over their boxes.

    Every query first finds the candidate (point or segment, obstacle) pairs with the grid, then asks
    shapely once for all of them: ``intersects_xy`` and ``dwithin`` broadcast over an array holding each
    pair's geometry, so neither loops over obstacles. (Measured against an STRtree bulk ``query`` with
    ``predicate="dwithin"``, which needs a geometry per segment first: docs/checkers.md.)
    """

    def __init__(self, obstacles: tuple[Obstacle, ...], tolerance: float) -> None:
        import shapely  # here, not at the top: registering the plugin should not import shapely

        self.n_obstacles = len(obstacles)
        self.tolerance = tolerance
        geoms, reach = [], np.zeros(len(obstacles))
        self._disc = np.zeros(len(obstacles), dtype=bool)
        self._centre, self._radius = np.zeros((len(obstacles), 2)), np.zeros(len(obstacles))
        for i, ob in enumerate(obstacles):
            geom: BaseGeometry
            if isinstance(ob, Circle):
                self._disc[i], self._centre[i], self._radius[i] = True, ob.center, ob.radius
                geom = shapely.Point(ob.center)  # measured from the centre, less the radius
                reach[i] = ob.radius
            elif isinstance(ob, Rectangle):
                geom = shapely.box(ob.x[0], ob.y[0], ob.x[1], ob.y[1])
            elif isinstance(ob, Polygon):
                geom = shapely.Polygon(ob.vertices, ob.holes)
            else:
                geom = shapely.Polygon(ob.outline(tolerance), ob.interiors(tolerance))
                reach[i] = tolerance
            geoms.append(geom)
        #: per obstacle: the geometry distances are measured to, and what is subtracted from them (a disc's
        #: radius; the slack of a polygonized outline)
        self._geoms = np.array(geoms, dtype=object)
        shapely.prepare(self._geoms)
        self._reach = reach
        boxes = obstacle_boxes(obstacles)
        self._grid = BoxGrid(boxes + np.where(self._disc, 0.0, reach)[:, None] * [-1.0, 1.0, -1.0, 1.0])

    def _contains(self, x: np.ndarray, y: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        import shapely

        hit = np.empty(len(obstacle), dtype=bool)
        disc = self._disc[obstacle]
        o = obstacle[disc]
        c = self._centre[o]
        hit[disc] = (x[disc] - c[:, 0]) ** 2 + (y[disc] - c[:, 1]) ** 2 <= self._radius[o] ** 2
        hit[~disc] = shapely.intersects_xy(self._geoms[obstacle[~disc]], x[~disc], y[~disc])
        return hit

    def _sides(self, lo: np.ndarray, hi: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        """Boxes against discs in closed form, else ``shapely.covers`` (inside) and ``shapely.disjoint``
        (outside) of the boxes and the prepared geometries (the ones ``_contains`` asks)."""
        import shapely

        out = np.empty(len(obstacle), dtype=np.int64)
        disc = self._disc[obstacle]
        o = obstacle[disc]
        out[disc] = disc_sides(self._centre[o], self._radius[o], lo[disc], hi[disc])
        k = (~disc).nonzero()[0]
        geoms, boxes = self._geoms[obstacle[k]], shapely.box(lo[k, 0], lo[k, 1], hi[k, 0], hi[k, 1])
        out[k] = np.where(shapely.covers(geoms, boxes), 1, np.where(shapely.disjoint(geoms, boxes), -1, 0))
        return out

    def _segments(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Segments a -> b (K, 2 each) as shapely geometries in one call; points where a == b (GEOS measures
        no distance to a LineString of two equal points)."""
        import shapely

        # (K,) arrays of geometries for K rows of coordinates (the stubs also allow a single geometry)
        if a is b or np.array_equal(a, b):
            return cast(np.ndarray, shapely.points(a))
        geoms = cast(np.ndarray, shapely.linestrings(np.stack([a, b], axis=-2)))
        same = np.all(a == b, axis=1)
        if same.any():
            geoms[same] = shapely.points(a[same])
        return geoms

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        import shapely

        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        P, N = a.shape[:2]
        segs = self._segments(a.reshape(-1, 2), b.reshape(-1, 2))
        d = shapely.distance(self._geoms[:, None], segs[None, :]) - self._reach[:, None]
        return np.maximum(d, 0.0).reshape(self.n_obstacles, P, N).transpose(1, 0, 2)

    def pieces_violate_pairs(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray]:
        """Boxes of the segments grown by the radius against the obstacles' boxes (at most
        :data:`._broad.BRUTE_MAX` obstacles: all at once, :func:`._broad.few_pairs`; more: the grid, runs of
        segments first). Of the candidate pairs, a disc's in closed form
        (:func:`~curveplan.geometry.near_segment`); the others' segments violate where an end lies in the
        obstacle (one ``shapely.intersects_xy`` call), and the rest, segments with both ends outside, are
        built by one ``shapely.linestrings`` call and asked one ``shapely.dwithin``. Exact for rectangles,
        circles and polygons; for other kinds True up to the tolerance beyond the radius."""
        import shapely

        same = a is b
        a = np.asarray(a, dtype=float)
        b = a if same else np.asarray(b, dtype=float)
        P, N = a.shape[:2]
        radius = np.asarray(radius, dtype=float).reshape(P)
        if self.n_obstacles <= BRUTE_MAX:
            largest = float(radius.max(initial=0.0))
            obstacle, seg, p, j, _ = few_pairs(a, b, self._grid.lo - largest, self._grid.hi + largest)
        else:
            grow = np.broadcast_to(radius[:, None, None], (P, N, 1))
            seg, obstacle = self._grid.run_pairs(np.minimum(a, b) - grow, np.maximum(a, b) + grow,
                                                 RUN if same else CHORD_RUN)
            p, j = np.divmod(seg, N)
        ax, ay, r = a[p, j, 0], a[p, j, 1], radius[p]
        bx, by = (ax, ay) if same else (b[p, j, 0], b[p, j, 1])
        hit = np.empty(obstacle.size, dtype=bool)
        disc = self._disc[obstacle]
        k, o = disc.nonzero()[0], obstacle[disc]
        c = self._centre[o]
        hit[k] = near_segment(c[:, 0], c[:, 1], ax[k], ay[k], bx[k] - ax[k], by[k] - ay[k],
                              (r[k] + self._radius[o]) ** 2)
        k = (~disc).nonzero()[0]
        geoms = self._geoms[obstacle[k]]
        inside = shapely.intersects_xy(geoms, ax[k], ay[k])
        if not same:
            inside |= shapely.intersects_xy(geoms, bx[k], by[k])
        hit[k] = inside
        k = k[~inside]
        if k.size:
            start, end = np.stack([ax[k], ay[k]], axis=1), np.stack([bx[k], by[k]], axis=1)
            hit[k] = shapely.dwithin(self._geoms[obstacle[k]], self._segments(start, end),
                                     r[k] + self._reach[obstacle[k]])
        return seg[hit], obstacle[hit]


class ShapelyChecker(Checker):
    """Obstacles as prepared shapely 2 geometries; whole populations per array call.

    :cvar kinds: the kinds with a special case (exact geometry). Every other kind whose record implements
        ``outline(tolerance)`` is accepted too, through its polygonized outline; a kind without an outline is
        refused by name at compile.
    """

    name = "shapely"
    description = "prepared shapely 2 geometries, vectorized contains/distance (any kind with an outline)"
    kinds: ClassVar[tuple[str, ...]] = ("rectangle", "circle", "polygon")

    accepts_outlines = True
    Options = ToleranceOptions

    def _compile(self, scenario: Scenario) -> ShapelyModel:
        return ShapelyModel(scenario.obstacles, self.options.outline_tolerance(scenario.extent))


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [ShapelyChecker]


__all__ = ["ShapelyChecker", "ShapelyModel"]
