"""The shortest collision-free polyline from start to goal: a lower bound for the length of every route.

Among polygonal obstacles the shortest path is a shortest path in the *visibility graph* of start, goal and
the obstacles' convex vertices (:mod:`curveplan.visibility`). Here:

- every obstacle becomes a polygon that lies inside it, so that the free space can only grow and the path
  found is never longer than the true shortest path: rectangles and polygons are exact, circles are their
  inscribed regular polygons (vertices on the circle), any other kind is its ``outline(tolerance)`` (less its
  ``interiors(tolerance)``, the holes of a kind with courtyards) shrunk by twice
  the tolerance (the outline lies within the tolerance of the boundary, so every point of the shrunk
  polygon is inside the obstacle);
- a required clearance grows each polygon by shapely's ``buffer``, whose round joins put their vertices on
  the true offset arcs, so the grown polygon lies inside the true grown obstacle;
- the polygons are merged (``shapely.union_all``), so that overlapping obstacles and the pockets between
  them are handled, and the graph's nodes are start, goal and the convex vertices strictly inside the
  bounds (a path inside the bounds never bends at a wall or at a point where an obstacle meets one); the
  free space inside a hole of an obstacle (a courtyard) is reached only from start or goal inside it;
- the graph is built for routes of at most a *reach* (the nodes and edges inside an ellipse round start
  and goal), first a little longer than the straight line, then 4 times the slack, and so on until the
  shortest path fits in it (then it is the shortest path of the whole graph: a shorter one would fit too);
  shortest paths are scipy.sparse.csgraph's Dijkstra; several homotopy classes' shortest paths
  (:func:`shortest_paths`) are :mod:`curveplan.homotopy`'s detours.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConfigError, CurveplanError
from .homotopy import class_paths, signature
from .obstacles import Circle, Obstacle, Polygon, Rectangle
from .scenario import Scenario
from .visibility import Region, Visibility, VisibilityGraph

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["ShortestPath", "shortest_path", "shortest_paths", "shortest_path_among", "signature",
           "obstacle_region", "scenario_visibility", "clear_cache"]

#: How far the polygon of a circle or curve-bounded kind may stray inside the obstacle, relative to the
#: scenario's extent: the bound is looser by at most about this much per obstacle passed.
OUTLINE_TOLERANCE = 1e-4

#: The first reach's slack over the straight line, relative to its length (see the module doc).
FIRST_SLACK = 0.001

#: The reaches of the classes' search after the shortest path's length L: L (1 + s) for each s in turn,
#: until *k* classes are found. Small first: among 2,000 pentagons four classes lie within 0.1% of L, and
#: the graph of a wide reach is most of the whole one (0.005 first instead of 0.02: a fifth less time
#: there); the last, infinite, is the whole graph (scenes of few obstacles have few classes, far apart:
#: paper/combination-1's are 1.59 and 1.76 times L).
CLASS_SLACKS = (0.005, 0.015, 0.05, 0.32, math.inf)

#: A visibility graph of at most this many nodes is built whole at once, for the shortest path and for the
#: classes (building it for a reach costs more in repeated builds than it saves).
SMALL = 600

#: The classes of a whole graph (at most :data:`SMALL` nodes) with more edges than this are still searched
#: for the reaches of :data:`CLASS_SLACKS` in turn, the detours cut to each (the graph is not rebuilt);
#: of fewer, at once in all of it. Among 100 pentagons (502 nodes, some 3,700 edges) the search of all of it
#: took 0.38 s and the reaches' 0.02 s; on the paper's scenes (at most 351 edges) each search takes 1-12 ms,
#: mostly fixed costs, and the reaches' several searches would cost more than the one (docs/performance.md,
#: "Issue 22, fifth pass").
WHOLE_EDGES = 2_000


@dataclasses.dataclass(frozen=True)
class ShortestPath:
    """A shortest collision-free polyline from start to goal inside the bounds (of all, or of one class).

    :ivar length: its length; inf when start and goal are not connected (or lie inside a grown obstacle).
    :ivar polyline: its vertices (V, d) from start to goal, or None when there is none.
    :ivar signature: its h-signature, one signed crossing count per obstacle component (see
        :func:`shortest_paths`); empty when there is no path.
    """

    length: float
    polyline: np.ndarray | None
    signature: tuple[int, ...] = ()


def shortest_path(scenario: Scenario | str, clearance: float = 0.0) -> ShortestPath:
    """The shortest polyline from *scenario*'s start to its goal that keeps *clearance* from every obstacle
    and stays inside the bounds; a lower bound for the length of every such curve (see the module doc).

    In 3-D the bound is the straight segment from start to goal: shortest paths among polyhedra are
    NP-hard to find (Canny and Reif, 1987), and no easier bound is known to hold for every scene.

    :param scenario: a :class:`Scenario`, or a registered scenario's name (``"demo/slalom"``).
    :param clearance: the distance required between route and obstacles, >= 0.
    :raises CurveplanError: *scenario* is neither, or *clearance* is not a number >= 0.
    """
    scenario = _scenario(scenario)
    clearance = _clearance(clearance)
    if scenario.dim != 2:
        return _straight(scenario)
    return _plan(scenario, clearance).shortest()


def shortest_path_among(obstacles: BaseGeometry | Sequence[Any], start: Sequence[float], goal: Sequence[float],
                        bounds: Sequence[float], clearance: float = 0.0,
                        tolerance: float | None = None) -> ShortestPath:
    """:func:`shortest_path` among polygons given as geometry, not as a scenario's obstacle records.

    :param obstacles: a shapely Polygon or MultiPolygon (holes allowed: a courtyard's free space is reached
        only from inside it), or a sequence of obstacles, each a shapely Polygon or a list of rings (arrays
        (N, 2) of vertices, the exterior first, then the holes). They are taken as exact.
    :param bounds: ``(xmin, xmax, ymin, ymax)``; the path stays inside.
    :param tolerance: how far a grown corner's arc may stray inside the true arc; default
        :data:`OUTLINE_TOLERANCE` of the bounds' diagonal.
    """
    import shapely  # here, not at the top: importing curveplan should not load it

    if isinstance(obstacles, shapely.Geometry):
        polygons = list(shapely.get_parts(obstacles))
    else:
        polygons = [ob if isinstance(ob, shapely.Geometry) else shapely.Polygon(ob[0], ob[1:]) for ob in obstacles]
    extent = float(math.hypot(bounds[1] - bounds[0], bounds[3] - bounds[2]))
    tolerance = OUTLINE_TOLERANCE * extent if tolerance is None else tolerance
    region = Region.of(polygons, clearance, tolerance)
    return _Plan(Visibility(region, np.asarray(start, float), np.asarray(goal, float), bounds, extent),
                 extent).shortest()


def scenario_visibility(scenario: Scenario, clearance: float = 0.0) -> Visibility:
    """What :func:`shortest_path` builds the visibility graph of *scenario* from (its nodes, region, and
    :meth:`~curveplan.visibility.Visibility.graph`), for the same *clearance*; shared with the next call."""
    return _plan(scenario, clearance).visibility


def clear_cache() -> None:
    """Forget the visibility kept from the last calls (benchmarks timing fresh calls on equal scenarios)."""
    _plan.cache_clear()


def _scenario(scenario: object) -> Scenario:
    """*scenario* itself, or the registered scenario of that name; CurveplanError for anything else."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str):
        from .config import load_scenario

        return load_scenario(scenario)
    raise CurveplanError(f"expected a Scenario or a registered scenario's name, got {type(scenario).__name__}")


def _clearance(clearance: object) -> float:
    if isinstance(clearance, bool) or not isinstance(clearance, (int, float, np.integer, np.floating)) \
            or not 0.0 <= float(clearance) < math.inf:
        raise ConfigError("clearance", f"expected a number >= 0, got {clearance!r}")
    return float(clearance)


def _straight(scenario: Scenario) -> ShortestPath:
    """The segment from start to goal: the lower bound used outside the plane."""
    line = np.array([scenario.start, scenario.goal], dtype=float)
    return ShortestPath(float(np.linalg.norm(line[1] - line[0])), line)


def shortest_paths(scenario: Scenario, k: int, clearance: float = 0.0,
                   max_states: int = 200_000) -> list[ShortestPath]:
    """The shortest collision-free polylines from start to goal of up to *k* distinct homotopy classes
    (routes that pass the obstacles on different sides), shortest first; the first is :func:`shortest_path`.

    Two routes with the same ends are in one class when their *h-signatures* agree (Bhattacharya, Kumar and
    Likhachev 2012): each obstacle component of :func:`obstacle_region` casts a ray straight up from a point
    inside it, and a route's signature counts its crossings of each ray, +1 left to right, -1 right to left.
    ``signature[c]`` is for the c-th component, the components ordered by the first obstacle (in the
    scenario's order) each holds.

    The classes after the first are found by detours round the components along the shortest path and
    along each class found (:func:`curveplan.homotopy.class_paths`), among routes at most 1.005 times the
    shortest path's length (then 1.015, 1.05, 1.32 times, then any, when fewer than *k* are found,
    :data:`CLASS_SLACKS`; at once any in a graph of at most :data:`SMALL` nodes and :data:`WHOLE_EDGES` edges):
    a class found is the shortest
    path of its class, but the classes found are not always the *k* shortest. Loops (a node visited twice, a
    ray crossed twice one way) are not classes. The work is capped at *max_states* layered search states;
    fewer than *k* classes may come back, and the first always does.

    :param k: how many classes at most, >= 1.
    :param clearance: the distance required between route and obstacles, >= 0.
    :returns: a list of at most *k* paths; empty when start and goal are not connected. In 3-D, the
        straight segment alone (see :func:`shortest_path`).
    """
    if scenario.dim != 2:
        return [_straight(scenario)]
    if k < 1:
        raise ValueError(f"shortest_paths: expected k >= 1, got {k}")
    return _plan(scenario, clearance).classes(k, max_states)


@functools.lru_cache(maxsize=4)
def _plan(scenario: Scenario, clearance: float) -> _Plan:
    """The plan of a scenario and clearance, kept for the next call (the engine asks for the shortest path,
    then for the classes of the same scenario and clearance: the region and the first path are built once)."""
    return _Plan.of_scenario(scenario, clearance)


@dataclasses.dataclass
class _Plan:
    """The visibility of one region, start and goal, and the graph of the last reach built from it."""

    visibility: Visibility
    extent: float

    @classmethod
    def of_scenario(cls, scenario: Scenario, clearance: float) -> _Plan:
        tolerance = OUTLINE_TOLERANCE * scenario.extent
        region = Region.of([_inscribed(ob, tolerance) for ob in scenario.obstacles], clearance, tolerance)
        start, goal = np.asarray(scenario.start, dtype=float), np.asarray(scenario.goal, dtype=float)
        return cls(Visibility(region, start, goal, scenario.bounds, scenario.extent), scenario.extent)

    @functools.cached_property
    def _first(self) -> tuple[VisibilityGraph | None, float, np.ndarray | None]:
        """The graph the shortest path was found in, its length and its node indices (inf and None when
        start and goal are not connected).

        A graph of at most :data:`SMALL` nodes is built whole at once. A larger one is built for a reach:
        when its shortest path is no longer than the reach, it is the shortest path of the whole graph;
        when it is longer, it is still a collision-free path, and the next reach is its length (which then
        holds the shortest path for certain); when there is none, the slack grows 4 times."""
        from scipy.sparse.csgraph import dijkstra

        vis = self.visibility
        if vis.blocked_ends:
            return None, math.inf, None
        straight = float(np.hypot(*(vis.goal - vis.start)))
        slack = FIRST_SLACK * max(straight, 1e-3 * self.extent)
        reach = math.inf if len(vis.nodes) <= SMALL else straight + slack
        while True:
            if reach >= 3.0 * self.extent:  # every pair of points in the bounds is within it: all the graph
                reach = math.inf
            graph = vis.graph(reach)
            # (scipy-stubs type `indices` as an array only; scipy documents and accepts an int, giving 1-D results)
            dist, pred = dijkstra(graph.matrix(), directed=False, indices=0,  # type: ignore[call-overload]
                                  return_predecessors=True)
            if np.isfinite(dist[1]) and dist[1] <= reach:
                order = [1]
                while order[-1] != 0:
                    order.append(int(pred[order[-1]]))
                return graph, float(dist[1]), np.array(order[::-1])
            if reach == math.inf:
                return graph, math.inf, None
            if np.isfinite(dist[1]):
                reach = float(dist[1])
            else:
                slack *= 4.0
                reach = straight + slack

    def shortest(self) -> ShortestPath:
        graph, length, order = self._first
        if graph is None or order is None:
            return ShortestPath(math.inf, None)
        polyline = graph.nodes[order]
        return ShortestPath(length, polyline, signature(polyline, graph.anchors))

    def classes(self, k: int, max_states: int) -> list[ShortestPath]:
        graph, length, order = self._first
        if graph is None or order is None:
            return []
        first = ShortestPath(length, graph.nodes[order], signature(graph.nodes[order], graph.anchors))
        if k == 1:
            return [first]
        found = []
        # (with C components there are at most 2^C classes without loops: no wider reach finds more)
        most = min(k, 2 ** min(len(graph.anchors), 30))
        whole = len(graph.nodes) <= SMALL  # (then the first path's graph is the whole graph)
        at_once = whole and len(graph.i) <= WHOLE_EDGES
        for slack in CLASS_SLACKS if not at_once else (math.inf,):
            reach = length * (1.0 + slack)
            found = class_paths(graph if whole else self.visibility.graph(reach), order, k, reach, max_states)
            if len(found) >= most:
                break
        return [first] + [ShortestPath(p.length, graph.nodes[p.nodes], p.signature) for p in found[1:]]


def obstacle_region(scenario: Scenario, clearance: float = 0.0) -> BaseGeometry:
    """The union of polygons inside the obstacles, grown by *clearance*: what :func:`shortest_path` avoids."""
    tolerance = OUTLINE_TOLERANCE * scenario.extent
    return Region.of([_inscribed(ob, tolerance) for ob in scenario.obstacles], clearance, tolerance).geometry


def _inscribed(ob: Obstacle, tolerance: float) -> BaseGeometry:
    """A polygon inside the obstacle *ob*, within about *tolerance* of its boundary (the module doc)."""
    import shapely  # here, not at the top: importing curveplan should not load it

    polygon = shapely.Polygon(ob.outline(tolerance), ob.interiors(tolerance))
    if isinstance(ob, (Rectangle, Polygon, Circle)):
        return polygon
    return shapely.buffer(polygon, -2.0 * tolerance)
