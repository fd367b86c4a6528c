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
  +-pi; here a direction lies in a sector iff it turns from each bounding ray towards the other the way the
  sector does, by the signs of two cross products (:func:`curveplan.geometry.in_angle`: the same set, with
  no arctan2 per point).
- polygon with more vertices, or with holes: the even-odd crossing-number test (a horizontal ray from P
  crosses the boundary, its holes' rings included, an odd number of times), evaluated for every point at once
  on one row per (point, edge), with points on an edge (exactly collinear with it, within its extent) counted
  inside; a polygon of more than 64 edges (a map's blocked component) meets only the edges of its point's
  horizontal band (:class:`._rings.BandedCrossing`).
- any other kind (the paper's curve-bounded regions of Figs. 5 and 6 among them, and kinds from third-party
  plugins): its own exact test ``contains(x, y)`` where the kind has one, else the crossing-number test on its
  outline polygonized within :data:`OUTLINE_TOLERANCE` (then points within that tolerance of a convex part of
  the boundary may count as outside; the distances below stay lower bounds).

Written by hand rather than with shapely because these tests are the paper's method, and because for the
few obstacles of the paper's scenes they are faster than shapely's prepared-geometry queries (about 2.5x at
one obstacle, on par at ten; with a hundred the per-obstacle loop makes shapely faster: docs/performance.md).

Distances (:meth:`AnalyticModel.distance`, used by clearance margins and by verification) are exact and in
closed form, vectorized over every segment of the population at once (the loops run over obstacles and over
polygon edges only):

- circle: ``max(0, |centre - segment| - R)``, the point-to-segment distance of the centre less the radius.
- rectangle and polygon: 0 when the segment crosses or touches an edge (a hole's too), or when its first end
  is inside (then the whole segment is, as it crosses no edge); otherwise the smallest segment-to-edge
  distance, which for two disjoint segments is the smallest of the four endpoint-to-segment distances.
- any other kind: a lower bound, not exact. The distance to the outline polygonized within a tolerance tau
  (vertices on the boundary; a chord cuts inside a convex piece, overestimating the distance, and outside a
  concave one) less tau: the polygon lies within tau of the region's boundary, so the result never exceeds
  the true distance and is at most 2 tau below it. tau = :data:`OUTLINE_TOLERANCE` (1e-5) of the obstacle's
  bounding-box diagonal, and the polygon is built once per compile.

The segment and point distances are :mod:`curveplan.geometry`'s; those to rings and edge lists
(the culled distance to a ring of many vertices, a segment's nearest edge) are :mod:`._distances`'.

In 3-D the checker takes the solids that carry exact formulas (box, sphere, cylinder, prism: their own
``contains`` and ``signed_distance``); a segment's distance follows from those by the Lipschitz bisection of
:class:`._fields.FieldModel`. Meshes need ``fcl`` or ``trimesh``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np

import curveplan
from curveplan import Checker, Circle, CollisionModel, Obstacle, Polygon, Rectangle, Scenario, Solid
from curveplan.plugin import (
    crossing_step,
    in_angle,
    near_segment,
    point_segment_distance2,
)

from ._broad import (
    BRUTE_MAX,
    CHORD_RUN,
    RUN,
    BoxGrid,
    GridModel,
    Outlines,
    disc_sides,
    few_pairs,
    obstacle_boxes,
    ragged,
    ring_sides,
)
from ._convex import MAX_DECOMPOSED, ConvexParts, convex_parts, is_convex
from ._distances import (
    CULL_VERTICES,
    culled_segment_ring_distance,
    nearest_edge_distance2,
    ring_distance_for_clearance,
    segments_near,
)
from ._fields import FieldModel
from ._rings import BandedCrossing, edge_sides

Test = Callable[[np.ndarray, np.ndarray], np.ndarray]


#: The polygonization tolerance of kinds other than rectangles, circles and polygons, relative to the
#: obstacle's bounding-box diagonal; a route must clear such an obstacle by that much more to be verified.
OUTLINE_TOLERANCE = 1e-5


#: (segment, ring) pairs measured in one call of the clearance's exact pass: at most CULL_VERTICES edge rows
#: each, so a call's arrays stay within some 2^18 rows.
_PAIRS = 4096


# The point test behind an obstacle's box: the box is the whole test (rectangle), the disc (Eq. 8), the
# angle test (triangle), the crossing number on the flat edge array (polygon of at most CULL_VERTICES
# edges, its holes' included), the banded crossing number (a longer polygon: _rings.BandedCrossing), or a
# test of the obstacle's own (its `contains`, or the banded crossing number on its outline).
_BOX, _DISC, _TRIANGLE, _POLYGON, _LONG, _OWN = range(6)


class AnalyticModel(GridModel):
    """A scenario's obstacles as closed-form point tests, each behind its checking area.

    The checking areas (bounding boxes) are found by the shared grid broad phase (:class:`._broad.BoxGrid`):
    one pass over all points of the population gives the (point, obstacle) pairs whose point lies in the
    obstacle's box, and each kind's test then runs once on all its pairs, vectorized over obstacles too
    (per-pair centres, triangle vertices, polygon edges). Only kinds with a test of their own (their
    ``contains``, or a ring too long to expand per point) loop, over those obstacles.
    """

    def __init__(self, obstacles: tuple[Obstacle, ...]) -> None:
        self._obstacles = obstacles
        self.n_obstacles = m = len(obstacles)
        self._outlines = out = Outlines(obstacles, relative_slack=OUTLINE_TOLERANCE)
        self._grid = BoxGrid(obstacle_boxes(obstacles))
        self._kind = np.full(m, _OWN)
        self._triangle = np.zeros((m, 3, 2))
        self._own: dict[int, Test] = {}
        for i, (ob, ring) in enumerate(zip(obstacles, out.rings)):
            if isinstance(ob, Rectangle):
                self._kind[i] = _BOX
            elif isinstance(ob, Circle):
                self._kind[i] = _DISC
            elif isinstance(ob, Polygon) and len(ob.vertices) == 3 and not ob.holes:
                self._kind[i], self._triangle[i] = _TRIANGLE, ob.vertices
            elif isinstance(ob, Polygon) and out.count[i] <= CULL_VERTICES:
                self._kind[i] = _POLYGON
            else:
                assert ring is not None  # only a disc has no ring
                if isinstance(ob, Polygon):
                    self._kind[i] = _LONG
                self._own[i] = ob.contains if ob.has_contains() else BandedCrossing(*out.edges(i))
        #: per ring obstacle: its edges' starts and ends (E, 2 each), its holes' included
        self._ring_edges = {i: out.edges(i) for i, ring in enumerate(out.rings) if ring is not None}
        self._chunks: dict[int, tuple[float, list[tuple[np.ndarray, ...]]]] = {}  # _ring_chunks, by obstacle
        #: each obstacle's edge count (0 for a disc); the rings measured pair by pair in clearance (at most
        #: CULL_VERTICES edges) and their boxes (xmin, xmax, ymin, ymax), and the longer rings
        self._ring_size = np.where(out.is_disc, 0, out.count)
        self._short_rings = np.flatnonzero((self._ring_size > 0) & (self._ring_size <= CULL_VERTICES))
        self._long_rings = np.flatnonzero(self._ring_size > CULL_VERTICES)
        #: per rectangle or polygon cut into convex parts (at most CULL_VERTICES vertices if convex,
        #: _convex.MAX_DECOMPOSED if not): its parts' half-planes; all parts in one ConvexParts too, with each
        #: obstacle's first part
        self._parts: dict[int, ConvexParts] = {}
        pieces: list[np.ndarray] = []
        self._part_base = np.zeros(m, dtype=np.int64)
        for i in np.flatnonzero(np.isin(self._kind, (_BOX, _TRIANGLE, _POLYGON))).tolist():
            ring = cast(np.ndarray, out.rings[i])
            if out.holes[i] or (len(ring) > MAX_DECOMPOSED and not is_convex(ring)):
                continue
            cut = convex_parts(ring)
            self._parts[i], self._part_base[i] = ConvexParts(cut), len(pieces)
            pieces += cut
        self._all_parts = ConvexParts(pieces) if pieces else cast(ConvexParts, None)  # None: no parts to ask
        self._ring_boxes = np.array([(r[:, 0].min(), r[:, 0].max(), r[:, 1].min(), r[:, 1].max())
                                     for r in (cast(np.ndarray, out.rings[i]) for i in self._short_rings)
                                     ]).reshape(-1, 4)

    def _contains(self, x: np.ndarray, y: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        kind = self._kind[obstacle]
        hit = kind == _BOX
        sel = np.flatnonzero(kind == _DISC)
        if sel.size:
            o = obstacle[sel]
            c = self._outlines.centre[o]
            hit[sel] = (x[sel] - c[:, 0]) ** 2 + (y[sel] - c[:, 1]) ** 2 <= self._outlines.radius[o] ** 2
        sel = np.flatnonzero(kind == _TRIANGLE)
        if sel.size:
            va, vb, vc = self._triangle[obstacle[sel]].transpose(1, 0, 2)
            hit[sel] = in_angle(x[sel], y[sel], va, vb, vc) & in_angle(x[sel], y[sel], vc, va, vb)
        sel = np.flatnonzero(kind == _POLYGON)
        if sel.size:
            # one row per (point, edge of its polygon); XOR of the crossings and OR of on-edge per point
            row, edge, first = self._ring_rows(obstacle[sel])
            p, v = self._outlines.start[edge], self._outlines.vec[edge]
            crosses, on = crossing_step(x[sel][row], y[sel][row], p[:, 0], p[:, 1], p[:, 0] + v[:, 0],
                                        p[:, 1] + v[:, 1])
            hit[sel] = np.bitwise_xor.reduceat(crosses, first) | np.logical_or.reduceat(on, first)
        for i, test in self._own.items():
            sel = np.flatnonzero(obstacle == i)
            if sel.size:
                hit[sel] = test(x[sel], y[sel])
        return hit

    def _sides(self, lo: np.ndarray, hi: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        """Boxes against discs in closed form, against rectangles and polygons by their edges
        (:func:`._broad.ring_sides`, the point test on a corner; a long polygon's edges near the box only,
        :func:`._rings.edge_sides`); other kinds: 0 (their rings are outlines, not the boundary)."""
        out = np.zeros(len(obstacle), dtype=np.int64)
        kind = self._kind[obstacle]
        k = (kind == _DISC).nonzero()[0]
        o = obstacle[k]
        out[k] = disc_sides(self._outlines.centre[o], self._outlines.radius[o], lo[k], hi[k])
        k = np.isin(kind, (_BOX, _TRIANGLE, _POLYGON)).nonzero()[0]
        o = obstacle[k]

        out[k] = ring_sides(self._outlines.start, self._outlines.vec, self._outlines.first[o], self._ring_size[o],
                            lo[k], hi[k], lambda corner: self._inside_boxed(corner[:, 0], corner[:, 1], o))
        k = (kind == _LONG).nonzero()[0]
        if k.size:
            o = obstacle[k]
            out[k] = edge_sides(self._outlines, lo[k], hi[k], o,
                                lambda corner: self._inside_boxed(corner[:, 0], corner[:, 1], o))
        return out

    def _contains_one(self, i: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether points (x, y) (K,) are inside obstacle *i* (boundary included): :meth:`_contains` for one
        obstacle, without the dispatch over kinds and with the obstacle's numbers as scalars; only points in
        the obstacle's box are asked. What scenes of few obstacles ask for (the continuous test's fast path
        and :meth:`GridModel.inside`): gathering per-pair parameters costs several times the test there (a
        disc of 2,000 points: 45 against 10 microseconds)."""
        kind = self._kind[i]
        if kind == _BOX:
            return np.ones(x.shape, dtype=bool)
        if kind == _DISC:
            (cx, cy), r = self._outlines.centre[i], self._outlines.radius[i]
            return (x - cx) ** 2 + (y - cy) ** 2 <= r * r
        if kind == _TRIANGLE:
            va, vb, vc = self._triangle[i]
            return in_angle(x, y, va, vb, vc) & in_angle(x, y, vc, va, vb)
        if kind == _POLYGON:
            p, q = self._ring_edges[i]  # (edges, points): the points along numpy's inner loops
            crosses, on = crossing_step(x, y, p[:, 0, None], p[:, 1, None], q[:, 0, None], q[:, 1, None])
            return np.bitwise_xor.reduce(crosses, axis=0) | on.any(axis=0)
        return self._own[i](x, y)

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return self._outlines.distance(a, b, self.inside(a))

    def clearance(self, polylines: np.ndarray) -> np.ndarray:
        """As :meth:`CollisionModel.clearance`, exact, but only the (segment, obstacle) pairs that can be a
        route's closest are measured exactly.

        Discs are measured in full (their closed form is cheap), all at once. A segment's distance to a ring
        is at least the distance between their boxes. Per route, the discs' distances and the exact distance
        of the segment nearest by that bound to each ring give an upper bound U of the clearance; then only
        the (segment, ring) pairs whose bound is at most U (plus a rounding margin) are measured, so the
        minimum, the clearance, is the one of all pairs. Each pass measures its pairs of every ring in one
        flat array of (segment, edge) rows (:meth:`_pair_distances`): per-call overhead, not arithmetic, is
        the cost at a route or a population (six calls of ~80 numpy operations each cost 0.6 ms a route at
        the paper's scenes). Rings of many vertices are measured whole rows at a time by
        :func:`culled_segment_ring_distance`, which culls per route itself. A route with a segment that
        starts inside an obstacle has clearance 0 without more. Polylines with a non-finite coordinate are
        measured in full (NaN stays NaN)."""
        if self.n_obstacles == 0 or len(polylines) == 0:
            return np.full(len(polylines), np.inf)
        polylines = np.asarray(polylines, dtype=float)
        a, b = polylines[:, :-1], polylines[:, 1:]
        inside_a = self.inside(a)
        outlines = self._outlines
        if not np.isfinite(polylines).all():
            return outlines.distance(a, b, inside_a, ring_distance_for_clearance).min(axis=(1, 2))
        apart = ~inside_a.any(axis=(1, 2))  # a route with a segment that starts inside an obstacle keeps 0
        if apart.all():
            return self._clearance_apart(a, b, inside_a)
        best = np.zeros(len(polylines))
        if apart.any():
            best[apart] = self._clearance_apart(a[apart], b[apart], inside_a[apart])
        return best

    def _clearance_apart(self, a: np.ndarray, b: np.ndarray, inside_a: np.ndarray) -> np.ndarray:
        """:meth:`clearance` of finite routes (P, N + 1 points) none of whose segments starts inside an
        obstacle, given their segments a -> b (P, N, 2 each) and the point test of their starts."""
        outlines = self._outlines
        P, N = a.shape[:2]
        ax, ay, bx, by = a[..., 0], a[..., 1], b[..., 0], b[..., 1]
        best = np.full(P, np.inf)
        discs = np.flatnonzero(outlines.is_disc)
        if discs.size:  # (discs, P, N): the small axis first, as numpy's inner loops run along the last
            (cx, cy), r = outlines.centre[discs, :, None, None].transpose(1, 0, 2, 3), outlines.radius[discs]
            d = np.sqrt(point_segment_distance2(cx, cy, ax, ay, bx - ax, by - ay)) - r[:, None, None]
            best = np.maximum(np.where(inside_a[:, discs].transpose(1, 0, 2), 0.0, d), 0.0).min(axis=(0, 2))
        for i in self._long_rings:
            own = (cast(np.ndarray, outlines.rings[i]), *outlines.holes[i])  # its outline and its holes
            d = np.min([culled_segment_ring_distance(ax, ay, bx, by, r, inside_a[:, i]) for r in own], axis=0)
            np.minimum(best, np.maximum(np.where(inside_a[:, i], 0.0, d) - outlines.slack[i], 0.0).min(axis=1),
                       out=best)
        rings = self._short_rings
        if rings.size == 0:
            return best
        lox, hix, loy, hiy = np.minimum(ax, bx), np.maximum(ax, bx), np.minimum(ay, by), np.maximum(ay, by)
        bound = np.empty((rings.size, P, N))  # the box distances less the slack, at least 0, one ring at a time
        for row, (xmin, xmax, ymin, ymax), slack in zip(bound, self._ring_boxes, outlines.slack[rings]):
            gx, gy = lox - xmax, loy - ymax
            np.maximum(np.maximum(gx, xmin - hix, out=gx), 0.0, out=gx)
            np.maximum(np.maximum(gy, ymin - hiy, out=gy), 0.0, out=gy)
            gx *= gx
            gy *= gy
            gx += gy
            np.maximum(np.sqrt(gx, out=gx) - slack, 0.0, out=row)
        nearest = bound.argmin(axis=2).ravel()  # per (ring, route), the segment nearest by the bound
        ring, route = np.repeat(rings, P), np.tile(np.arange(P), rings.size)
        np.minimum(best, self._pair_distances(route, nearest, ring, a, b, inside_a).reshape(-1, P).min(axis=0),
                   out=best)
        # distances are >= 0: a route at 0 already (a segment starting inside) needs nothing more
        limit = np.where(best > 0.0, best * (1.0 + 1e-9) + 1e-12, -1.0)
        which, route, segment = np.nonzero(bound <= limit[:, None])
        if route.size:
            np.minimum.at(best, route, self._pair_distances(route, segment, rings[which], a, b, inside_a))
        return best

    def _pair_distances(self, route: np.ndarray, segment: np.ndarray, ring: np.ndarray, a: np.ndarray,
                        b: np.ndarray, inside_a: np.ndarray) -> np.ndarray:
        """Distances (K,) of the segments ``a[route, segment] -> b[route, segment]`` to the ring obstacles
        *ring*, as Outlines.distance gives them: 0 where the segment starts inside, else the smallest exact
        segment-to-edge distance less the outline's slack (at least 0); one row per (pair, edge of its ring),
        :data:`_PAIRS` pairs at a time."""
        outlines = self._outlines
        out = np.empty(route.size)
        for c in range(0, route.size, _PAIRS):
            part = slice(c, c + _PAIRS)
            sa, sb = a[route[part], segment[part]], b[route[part], segment[part]]
            d = np.sqrt(nearest_edge_distance2(sa[:, 0], sa[:, 1], sb[:, 0], sb[:, 1], outlines.start, outlines.vec,
                                                outlines.first[ring[part]], self._ring_size[ring[part]]))
            ins = inside_a[route[part], ring[part], segment[part]]
            out[part] = np.maximum(np.where(ins, 0.0, d) - outlines.slack[ring[part]], 0.0)
        return out

    def _ring_rows(self, ring: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For K pairs with ring obstacles *ring* (K,): one row per (pair, edge of its ring), as ``(pair of
        each row, flat element index of its edge in Outlines, first row of each pair)``."""
        count = self._ring_size[ring]
        row, edge = ragged(self._outlines.first[ring], count)
        return row, edge, np.cumsum(count) - count

    def pieces_violate_pairs(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray]:
        """The continuous test behind the grid broad phase: boxes of the segments, grown by the radius,
        against the obstacles' boxes (runs of segments first, :meth:`._broad.BoxGrid.run_pairs`). Of the
        candidates, a segment violates an obstacle where its start is inside it (the point test), or where it
        comes within the radius of a disc or of a ring's edge (the element grid of :class:`._broad.Outlines`,
        then the exact segment distance of :mod:`curveplan.geometry`). Exact for rectangles, circles and
        polygons; for other kinds True up to the outline's slack beyond the radius."""
        same = a is b
        a = np.asarray(a, dtype=float)
        b = a if same else np.asarray(b, dtype=float)
        P, N = a.shape[:2]
        m = self.n_obstacles
        if m <= BRUTE_MAX:
            return self._few_pieces_violate(a, b, np.asarray(radius, dtype=float).reshape(P))
        radius = np.broadcast_to(np.asarray(radius, dtype=float).reshape(P, 1), (P, N))
        grow = (radius + self._outlines.slack.max(initial=0.0))[..., None]
        seg, obstacle = self._grid.run_pairs(np.minimum(a, b) - grow, np.maximum(a, b) + grow,
                                                 RUN if same else CHORD_RUN)
        a, b, radius = a.reshape(-1, 2), b.reshape(-1, 2), radius.reshape(-1)
        # the segment's start inside the obstacle (then it may lie wholly inside, touching no edge)
        start = a[seg]
        lo, hi = self._grid.lo[obstacle], self._grid.hi[obstacle]
        boxed = np.flatnonzero(np.all((start >= lo) & (start <= hi), axis=1))
        boxed = boxed[self._contains(start[boxed, 0], start[boxed, 1], obstacle[boxed])]
        # near a disc or an edge: the candidate segments against the elements
        near = np.unique(seg)
        k, owner = self._outlines.violations(a[near], b[near], radius[near])
        return np.concatenate([seg[boxed], near[k]]), np.concatenate([obstacle[boxed], owner])


    def _few_pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pieces_violate_pairs` for at most :data:`._broad.BRUTE_MAX` obstacles: the segments whose box
        grown by the radius meets an obstacle's box, for every obstacle in one comparison, then per obstacle

        - a disc: the closed form, centre-to-segment distance <= R + radius;
        - a rectangle or polygon cut into convex parts (:mod:`._convex`): the signed distances of both ends
          from every part's edge lines. An end inside a part (no positive distance) violates, the end being on
          the segment; an edge line with both ends beyond the radius on its outer side clears the segment of
          that part (every point between has a distance beyond the radius). Only the (segment, part) pairs
          neither decides, segments passing a part's corner or grazing an edge, get the exact
          segment-to-edge distances, all obstacles' in one batch at the end;
        - any other kind: True where an end of the segment is inside (the point test); of the others, the
          exact segment-to-edge distances against the ring's edges, <= radius + slack."""
        P, N = a.shape[:2]
        same = a is b
        outlines = self._outlines
        grow = (float(radius.max(initial=0.0)) + outlines.slack)[:, None]
        obstacle, flat, p, j, bounds = few_pairs(a, b, self._grid.lo - grow, self._grid.hi + grow)
        r = radius[p]
        # the candidates' ends as rows (ends, K): both ends of a segment, or the point
        ends = a[p, j][None] if same else np.stack([a[p, j], b[p, j]])
        ends_x, ends_y = ends[..., 0], ends[..., 1]
        kx, ky, lx, ly = ends_x[0], ends_y[0], ends_x[-1], ends_y[-1]
        margin = r * (1.0 + 1e-9) + 1e-12 * (self._all_parts.scale if self._parts else 0.0)
        found: list[np.ndarray] = []  # the pieces that violate obstacle owner[k] (the k-th entry)
        owner: list[int] = []
        rest: list[tuple[np.ndarray, np.ndarray]] = []  # (candidate, part) pairs for the exact batch
        for i in np.flatnonzero(bounds[1:] > bounds[:-1]).tolist():
            s = slice(bounds[i], bounds[i + 1])
            sx, sy, ex, ey, sr = kx[s], ky[s], lx[s], ly[s], r[s]
            if self._kind[i] == _DISC:
                (cx, cy), reach = outlines.centre[i], outlines.radius[i]
                found.append(flat[s][near_segment(cx, cy, sx, sy, ex - sx, ey - sy, (sr + reach) ** 2)])
                owner.append(i)
            elif i in self._parts:
                hit, part, k = self._part_sides(self._parts[i], ends_x[:, s], ends_y[:, s], margin[s])
                found.append(flat[s][hit])
                owner.append(i)
                if k.size:
                    rest.append((k + bounds[i], part + self._part_base[i]))
            else:
                slack = outlines.slack[i]
                inside = self._ends_inside(i, sx, sy, ex, ey, same)
                found.append(flat[s][inside])
                owner.append(i)
                left = (~inside).nonzero()[0]
                if left.size:
                    near = self._near_ring(i, sx[left], sy[left], ex[left], ey[left], sr[left] + slack)
                    found.append(flat[s][left[near]])
                    owner.append(i)
        owners = [np.repeat(np.array(owner, dtype=np.int64), [len(f) for f in found])]
        if rest:
            k, part = (np.concatenate(v) for v in zip(*rest))
            near = k[self._near_parts(part, kx[k], ky[k], lx[k], ly[k], r[k])]
            found.append(flat[near])
            owners.append(obstacle[near])
        if not found:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        return np.concatenate(found), np.concatenate(owners)

    @staticmethod
    def _part_sides(parts: ConvexParts, x: np.ndarray, y: np.ndarray, margin: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the edge lines of an obstacle's convex parts decide of K segments with ends (x, y) (ends, K)
        and reach *margin* (K,, grown for rounding: conservative): ``(violates (K,), part, segment)``, the
        last two the (part, segment) pairs left undecided, for the exact test."""
        first = parts.first[:-1]
        # (edges, ends, K): each end's signed distance from each edge line, > 0 outside
        side = parts.nx[:, None, None] * x + parts.ny[:, None, None] * y - parts.c[:, None, None]
        # (any() over axes of a 3-D array is an array; numpy's stubs also allow a scalar)
        hit = cast(np.ndarray, np.logical_and.reduceat(side <= 0.0, first, axis=0).any(axis=(0, 1)))
        beyond = (side > margin).all(axis=1)  # (edges, K): both ends beyond the reach outside the line
        part, segment = (~np.logical_or.reduceat(beyond, first, axis=0) & ~hit).nonzero()
        return hit, part, segment

    def _near_parts(self, part: np.ndarray, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray,
                    reach: np.ndarray) -> np.ndarray:
        """Whether each segment a -> b (K,) comes within *reach* (K,) of its convex part ``part`` (K,,
        indices into :attr:`_all_parts`): the exact segment-to-edge distances, one row per (segment, edge of
        its part). The segments' ends are outside their parts, so a segment that meets a part crosses an
        edge (distance 0)."""
        parts = self._all_parts
        d2 = nearest_edge_distance2(ax, ay, bx, by, parts.start, parts.vec, parts.first[part], parts.count[part])
        grow = reach * (1.0 + 1e-9) + 1e-12 * parts.scale
        return d2 <= grow * grow

    def _ends_inside(self, i: int, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray,
                     same: bool) -> np.ndarray:
        """Whether an end of each segment is inside obstacle *i* (the point test on the ends in its box)."""
        lo, hi = self._grid.lo[i], self._grid.hi[i]
        x, y = (ax, ay) if same else (np.concatenate([ax, bx]), np.concatenate([ay, by]))
        inside = (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
        boxed = inside.nonzero()[0]
        if self._kind[i] != _BOX and boxed.size:
            inside[boxed] = self._contains_one(i, x[boxed], y[boxed])
        return inside if same else inside[:len(ax)] | inside[len(ax):]

    def _near_ring(self, i: int, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray,
                   reach: np.ndarray) -> np.ndarray:
        """Whether each segment comes within *reach* of an edge of obstacle *i*'s ring (the exact
        segment-to-segment distance, segments against edges broadcast, a chunk of edges at a time).

        Two exact culls (each with a rounding margin) keep the exact test to the pairs that can be near: a
        chunk of edges is tested only against the segments whose box grown by the reach meets the chunk's;
        and a (segment, edge) pair only when the segment's ends are not both farther than the reach on one
        side of the edge's line (the signed distance is linear along the segment, so the whole segment would
        be)."""
        scale, chunks = self._ring_chunks(i)
        grow = reach * (1.0 + 1e-9) + 1e-12 * scale
        lox, hix = np.minimum(ax, bx) - grow, np.maximum(ax, bx) + grow
        loy, hiy = np.minimum(ay, by) - grow, np.maximum(ay, by) + grow
        near = np.zeros(len(reach), dtype=bool)
        for lo, hi, e0, ex, ey, length in chunks:
            k = ((lox <= hi[0]) & (hix >= lo[0]) & (loy <= hi[1]) & (hiy >= lo[1])).nonzero()[0]
            if k.size == 0:
                continue
            # (edges, segments), the edges leading so that numpy's inner loops run along the segments;
            # reach x |edge| (the cross products below are |edge| times the signed distances), grown
            cx, cy, px, py = ex[:, None], ey[:, None], e0[:, 0, None], e0[:, 1, None]
            side = (reach[k] * (1.0 + 1e-9) + 1e-9 * scale) * length
            sa = cx * (ay[k] - py) - cy * (ax[k] - px)
            sb = cx * (by[k] - py) - cy * (bx[k] - px)
            col, row = np.nonzero(((sa <= side) | (sb <= side)) & ((sa >= -side) | (sb >= -side)))
            if row.size == 0:
                continue
            seg = k[row]
            sx, sy = ax[seg], ay[seg]
            hit = segments_near(sx, sy, bx[seg] - sx, by[seg] - sy, e0[col, 0], e0[col, 1], ex[col], ey[col],
                                 reach[seg] ** 2)
            near[seg[hit]] = True
        return near

    def _ring_chunks(self, i: int) -> tuple[float, list[tuple[np.ndarray, ...]]]:
        """What :meth:`_near_ring` needs of obstacle *i*'s ring, computed once: a rounding scale (1 plus the
        largest coordinate) and, per chunk of :data:`CULL_VERTICES` edges, the chunk's box ``lo``, ``hi`` (2,),
        the edges' starts (E, 2), vectors ``ex``, ``ey`` (E,) and lengths (E, 1)."""
        if i not in self._chunks:
            p, q = self._ring_edges[i]
            edge_lo, edge_hi = np.minimum(p, q), np.maximum(p, q)
            chunks: list[tuple[np.ndarray, ...]] = []
            for s in range(0, len(p), CULL_VERTICES):
                e0, e1 = p[s:s + CULL_VERTICES], q[s:s + CULL_VERTICES]
                ex, ey = e1[:, 0] - e0[:, 0], e1[:, 1] - e0[:, 1]
                chunks.append((edge_lo[s:s + CULL_VERTICES].min(axis=0), edge_hi[s:s + CULL_VERTICES].max(axis=0),
                               e0, ex, ey, np.sqrt(ex * ex + ey * ey)[:, None]))
            self._chunks[i] = (float(1.0 + np.abs(edge_lo).max() + np.abs(edge_hi).max()), chunks)
        return self._chunks[i]


class Analytic(Checker):
    """The paper's curve-point analysis: closed-form inside tests per obstacle kind, any other kind through
    its own ``contains`` or its outline."""

    name = "analytic"
    description = ("the paper's analytic point tests (rectangle, circle by Eq. 8, triangle by angles, polygon; "
                   "other kinds by their own exact test or their outline)")
    kinds = ("rectangle", "circle", "polygon")
    accepts_outlines = True
    dims = (2, 3)

    def _compile(self, scenario: Scenario) -> CollisionModel:
        if scenario.dim == 3:
            return _solids_model(scenario)
        return AnalyticModel(scenario.obstacles)


#: The 3-D model's tolerance relative to the scenario's extent: a hundredth of the continuous test's default.
FIELD_TOLERANCE = 1e-6


def _solids_model(scenario: Scenario) -> FieldModel:
    """In 3-D: the solids' own exact membership tests and signed distances (box, sphere, cylinder, prism),
    segments by the Lipschitz bisection of :class:`._fields.FieldModel`."""
    obs = cast(tuple[Solid, ...], scenario.obstacles)  # the kinds of 3-D scenarios derive from Solid
    return FieldModel(np.array([ob.bbox() for ob in obs]).reshape(-1, 6), [ob.contains for ob in obs],
                      [ob.signed_distance for ob in obs], FIELD_TOLERANCE * scenario.extent)


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [Analytic]
