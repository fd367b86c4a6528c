"""The shortest collision-free polyline from start to goal: a lower bound for the length of every route.

Among polygonal obstacles the shortest path bends only at obstacle vertices where the obstacle's interior
angle is below 180 degrees, and each of its edges is a free segment tangent to the obstacles at its ends: it
is a shortest path in the *visibility graph* of start, goal and those vertices (Lozano-Perez and Wesley,
1979). Here:

- every obstacle becomes a polygon that lies inside it, so that the free space can only grow and the path
  found is never longer than the true shortest path: rectangles and polygons are exact, circles are their
  inscribed regular polygons (vertices on the circle), any other kind is its ``outline(tolerance)`` shrunk by
  twice the tolerance (the outline lies within the tolerance of the boundary, so every point of the shrunk
  polygon is inside the obstacle);
- a required clearance grows each polygon by shapely's ``buffer``, whose round joins put their vertices on
  the true offset arcs, so the grown polygon lies inside the true grown obstacle;
- the polygons are merged (``shapely.union_all``), so that overlapping obstacles and the pockets between
  them are handled, and the graph's nodes are start, goal and the convex vertices strictly inside the
  bounds (a path inside the bounds never bends at a wall or at a point where an obstacle meets one);
- a segment is an edge when it is tangent at its obstacle ends (both neighbours of such an end on one side
  of its line: a shortest path cannot turn into an obstacle) and meets no obstacle once the obstacles are
  shrunk by a hair (1e-9 of the scenario's extent), so that segments along an edge or through a vertex count
  as free: numerical doubt widens the free space, never narrows it, and the bound stays valid;
- shortest paths are scipy.sparse.csgraph's Dijkstra; the shortest of each of several homotopy classes
  (:func:`shortest_paths`), a Dijkstra over the graph's nodes paired with their h-signatures.

Written here rather than taken from a library: none of this project's dependencies builds visibility graphs,
and the pieces it needs (vectorized segment predicates, prepared geometry, sparse shortest paths) are
shapely's and scipy's.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from .errors import ConfigError, CurveplanError
from .obstacles import Circle, Obstacle, Polygon, Rectangle
from .scenario import Scenario

if TYPE_CHECKING:
    import scipy.sparse
    from shapely.geometry.base import BaseGeometry

__all__ = ["ShortestPath", "shortest_path", "shortest_paths", "signature", "obstacle_region"]

#: How far the polygon of a circle or curve-bounded kind may stray inside the obstacle, relative to the
#: scenario's extent: the bound is looser by at most about this much per obstacle passed.
OUTLINE_TOLERANCE = 1e-4

#: How much the obstacles are shrunk for the visibility test, relative to the extent (see the module doc).
_HAIR = 1e-9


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
    from scipy.sparse.csgraph import dijkstra

    graph = _visibility_graph(scenario, clearance)
    if graph is None:
        return ShortestPath(np.inf, None)
    # (scipy-stubs type `indices` as an array only; scipy documents and accepts an int, giving 1-D results)
    dist, pred = dijkstra(graph.matrix(), directed=False, indices=0,  # type: ignore[call-overload]
                          return_predecessors=True)
    if not np.isfinite(dist[1]):
        return ShortestPath(np.inf, None)
    order = [1]
    while order[-1] != 0:
        order.append(int(pred[order[-1]]))
    polyline = graph.nodes[order[::-1]]
    return ShortestPath(float(dist[1]), polyline, signature(polyline, graph.anchors))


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


def shortest_paths(scenario: Scenario, k: int, clearance: float = 0.0, max_states: int = 200_000) -> list[ShortestPath]:
    """The shortest collision-free polylines from start to goal of up to *k* distinct homotopy classes
    (routes that pass the obstacles on different sides), shortest first; the first is :func:`shortest_path`.

    Two routes with the same ends are in one class when their *h-signatures* agree (Bhattacharya, Kumar and
    Likhachev 2012): each obstacle component of :func:`obstacle_region` casts a ray straight up from a point
    inside it, and a route's signature counts its crossings of each ray, +1 left to right, -1 right to left.
    ``signature[c]`` is for the c-th component, the components ordered by the first obstacle (in the
    scenario's order) each holds. Strictly the signature tells homology classes apart, which in the plane
    with holes is what "passing on different sides" means for routes without loops.

    The search is Dijkstra's over states (visibility-graph node, signature so far), popped in order of
    length; the first arrival at the goal with each new signature is a class's shortest polyline. Loops are
    pruned: a state whose signature has a count beyond +-1 for some ray, or whose path would visit a node
    twice, is not expanded. Written here with heapq rather than with scipy.sparse.csgraph, which has no
    Dijkstra over such augmented states; the work is capped at *max_states* popped states (fewer than *k*
    classes may then be returned, as when fewer exist; when the cap is reached before any class, the one
    returned is :func:`shortest_path`'s).

    :param k: how many classes at most, >= 1.
    :param clearance: the distance required between route and obstacles, >= 0.
    :returns: a list of at most *k* paths; empty when start and goal are not connected. In 3-D, the
        straight segment alone (see :func:`shortest_path`).
    """
    if scenario.dim != 2:
        return [_straight(scenario)]
    import heapq

    if k < 1:
        raise ValueError(f"shortest_paths: expected k >= 1, got {k}")
    graph = _visibility_graph(scenario, clearance)
    if graph is None:
        return []
    matrix = graph.matrix()
    # crossings (E, C) of each directed edge of the CSR matrix with each ray, looked up per neighbour below
    rows = np.repeat(np.arange(matrix.shape[0]), np.diff(matrix.indptr))
    crossing = _crossings(graph.nodes[rows], graph.nodes[matrix.indices], graph.anchors)
    zero = np.zeros(len(graph.anchors), dtype=np.int64)
    # state: (length, tie-breaker, node, signature, parent state id); parents index `states`
    states: list[tuple[int, int]] = []  # (node, parent id) of every popped state
    heap = [(0.0, 0, 0, zero.tobytes(), -1)]
    settled: set[tuple[int, bytes]] = set()
    found: list[ShortestPath] = []
    seen_at_goal: set[bytes] = set()
    pushed = 1
    while heap and len(found) < k and len(states) < max_states:
        length, _, node, key, parent = heapq.heappop(heap)
        if (node, key) in settled:
            continue
        settled.add((node, key))
        states.append((node, parent))
        path = _path_nodes(states, len(states) - 1)
        if node == 1:
            if key not in seen_at_goal:
                seen_at_goal.add(key)
                sig = tuple(int(v) for v in np.frombuffer(key, dtype=np.int64))
                found.append(ShortestPath(float(length), graph.nodes[path], sig))
            continue  # a route through the goal and back is a loop
        lo, hi = matrix.indptr[node], matrix.indptr[node + 1]
        neighbours, weights = matrix.indices[lo:hi], matrix.data[lo:hi]
        signatures = np.frombuffer(key, dtype=np.int64) + crossing[lo:hi]
        keep = ~np.isin(neighbours, path) & (np.abs(signatures) <= 1).all(axis=1)
        for j, w, sig in zip(neighbours[keep], weights[keep], signatures[keep]):
            heapq.heappush(heap, (length + float(w), pushed, int(j), sig.tobytes(), len(states) - 1))
            pushed += 1
    if not found and len(states) >= max_states:
        # the cap was reached before any class (many obstacles: the signatures multiply the states); the first
        # class is still the shortest path, from scipy's Dijkstra on the plain graph
        first = shortest_path(scenario, clearance)
        return [first] if first.polyline is not None else []
    return found


def signature(polyline: np.ndarray, anchors: np.ndarray) -> tuple[int, ...]:
    """The h-signature of *polyline* (V, 2): for each anchor (C, 2), the signed count of the polyline's
    crossings of the ray straight up from it (+1 left to right, -1 right to left; see :func:`shortest_paths`)."""
    polyline = np.asarray(polyline, dtype=float)
    return tuple(int(v) for v in _crossings(polyline[:-1], polyline[1:], anchors).sum(axis=0))


def _crossings(a: np.ndarray, b: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Signed crossings (E, C) of the segments a -> b (E, 2) with the upward rays from *anchors* (C, 2).

    The half-open rule a.x < x0 <= b.x (left to right) and b.x < x0 <= a.x (right to left) counts a polyline
    through a vertex on a ray's line once, or not at all when it only touches the line.
    """
    ax, ay, bx, by = a[:, :1], a[:, 1:], b[:, :1], b[:, 1:]
    x0, y0 = anchors[:, 0], anchors[:, 1]
    right = (ax < x0) & (x0 <= bx)
    left = (bx < x0) & (x0 <= ax)
    across = right | left
    with np.errstate(divide="ignore", invalid="ignore"):
        y = ay + (x0 - ax) * (by - ay) / np.where(across, bx - ax, 1.0)
    return (right.astype(np.int64) - left) * (y > y0)


def _path_nodes(states: list[tuple[int, int]], i: int) -> list[int]:
    """The nodes from the start to state *i*, following the parents."""
    out = []
    while i >= 0:
        node, i = states[i]
        out.append(node)
    return out[::-1]


@dataclasses.dataclass(frozen=True)
class _Graph:
    """The visibility graph: nodes (N, 2), start 0 and goal 1; undirected edges i -> j with their lengths;
    one point inside each obstacle component (C, 2), the anchors of the signature rays."""

    nodes: np.ndarray
    i: np.ndarray
    j: np.ndarray
    weight: np.ndarray
    anchors: np.ndarray

    def matrix(self) -> scipy.sparse.csr_matrix:
        """The symmetric CSR adjacency matrix (N, N) of edge lengths."""
        from scipy.sparse import coo_matrix

        n = len(self.nodes)
        both = (np.concatenate([self.i, self.j]), np.concatenate([self.j, self.i]))
        return coo_matrix((np.concatenate([self.weight, self.weight]), both), shape=(n, n)).tocsr()


def _visibility_graph(scenario: Scenario, clearance: float) -> _Graph | None:
    """The visibility graph of start, goal and the region's convex vertices (see the module doc); None when
    the start or the goal lies inside the grown obstacles."""
    import shapely  # here, not at the top: importing curveplan should not load it

    region = obstacle_region(scenario, clearance)
    start, goal = np.asarray(scenario.start, dtype=float), np.asarray(scenario.goal, dtype=float)
    blocked = shapely.buffer(region, -_HAIR * scenario.extent) if not region.is_empty else region
    shapely.prepare(blocked)
    if region.contains(shapely.points(start)) or region.contains(shapely.points(goal)):
        return None
    corners, before, after = _convex_vertices(region, scenario.bounds)
    nodes = np.vstack([start, goal, corners])
    i, j = np.triu_indices(len(nodes), k=1)
    tangent = _tangent(nodes, i, j, before, after) & _tangent(nodes, j, i, before, after)
    i, j = i[tangent], j[tangent]
    free = ~shapely.intersects(blocked, shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1)))
    i, j = i[free], j[free]
    return _Graph(nodes, i, j, np.hypot(*(nodes[j] - nodes[i]).T), _anchors(scenario, region))


def _anchors(scenario: Scenario, region: BaseGeometry) -> np.ndarray:
    """A point inside each component of *region* (C, 2), the components ordered by the first obstacle of the
    scenario's that lies in each (the union's own order depends on the geometry)."""
    import shapely  # here, not at the top: importing curveplan should not load it

    if region.is_empty:
        return np.empty((0, 2))
    parts = shapely.get_parts(region)
    tolerance = OUTLINE_TOLERANCE * scenario.extent
    probes = shapely.point_on_surface([_inscribed(ob, tolerance) for ob in scenario.obstacles])
    first = shapely.intersects(parts[:, None], probes[None, :]).argmax(axis=1)
    return shapely.get_coordinates(shapely.point_on_surface(parts[np.argsort(first, kind="stable")]))


def obstacle_region(scenario: Scenario, clearance: float = 0.0) -> BaseGeometry:
    """The union of polygons inside the obstacles, grown by *clearance*: what :func:`shortest_path` avoids."""
    import shapely  # here, not at the top: importing curveplan should not load it

    tolerance = OUTLINE_TOLERANCE * scenario.extent
    polygons = [_inscribed(ob, tolerance) for ob in scenario.obstacles]
    if clearance > 0.0:
        polygons = [shapely.buffer(p, clearance, quad_segs=_quad_segments(clearance, tolerance)) for p in polygons]
    return shapely.union_all(polygons) if polygons else shapely.Polygon()


def _quad_segments(radius: float, tolerance: float) -> int:
    """How many segments a quarter of a grown corner's arc of *radius* needs so that its chords stray at most
    *tolerance* inside the arc, as the circles' polygons do (a chord of angle a strays r (1 - cos(a / 2))).
    Every vertex of the arc's polygon is a graph node, so a finer arc than the circles' costs nodes for
    nothing: 16 segments a quarter made 14,002 nodes of 1,000 pentagon vertices at a clearance of 0.05, and a
    48 s graph (docs/warm-start.md)."""
    if tolerance >= radius:
        return 1
    return max(1, math.ceil((math.pi / 2) / (2.0 * math.acos(1.0 - tolerance / radius))))


def _inscribed(ob: Obstacle, tolerance: float) -> BaseGeometry:
    import shapely  # here, not at the top: importing curveplan should not load it

    if isinstance(ob, (Rectangle, Polygon, Circle)):
        return shapely.Polygon(ob.outline(tolerance))
    return shapely.buffer(shapely.Polygon(ob.outline(tolerance)), -2.0 * tolerance)


def _convex_vertices(region: BaseGeometry,
                     bounds: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vertices of *region* whose interior angle is below 180 degrees and that lie strictly inside
    *bounds*, with each one's neighbours along its ring: ``(vertices, previous, next)``, each (V, 2)."""
    import shapely  # here, not at the top: importing curveplan should not load it

    rings = []
    for polygon in shapely.get_parts(shapely.orient_polygons(region)):
        rings.append(shapely.get_coordinates(polygon.exterior)[:-1])
        rings.extend(shapely.get_coordinates(hole)[:-1] for hole in polygon.interiors)
    if not rings:
        empty = np.empty((0, 2))
        return empty, empty, empty
    vertex = np.concatenate(rings)
    before = np.concatenate([np.roll(r, 1, axis=0) for r in rings])
    after = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    # exteriors counterclockwise and holes clockwise: the obstacle is on the left, so a left turn is convex
    turn = _cross(vertex - before, after - vertex)
    xmin, xmax, ymin, ymax = bounds
    inside = (vertex[:, 0] > xmin) & (vertex[:, 0] < xmax) & (vertex[:, 1] > ymin) & (vertex[:, 1] < ymax)
    keep = (turn > 0.0) & inside
    return vertex[keep], before[keep], after[keep]


def _tangent(nodes: np.ndarray, i: np.ndarray, j: np.ndarray, before: np.ndarray,
             after: np.ndarray) -> np.ndarray:
    """Whether the segment from node i to node j is tangent at i: True for start and goal (nodes 0 and 1);
    for an obstacle vertex, True when its two neighbours lie on one side of the segment's line (or on it)."""
    out = i < 2
    k = i[~out] - 2
    d = nodes[j[~out]] - nodes[i[~out]]
    side_before = _cross(d, before[k] - nodes[i[~out]])
    side_after = _cross(d, after[k] - nodes[i[~out]])
    out[~out] = side_before * side_after >= 0.0
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The z-component of the cross product of 2-D vectors (N, 2) (numpy's cross deprecates 2-D vectors)."""
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
