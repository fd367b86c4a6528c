"""Exact planar distances between segments and polygonal regions, vectorized over whole arrays of segments.

Shared by checker backends that compute distances in numpy (loops run over a ring's edges only, never over
the segments). Written by hand because shapely's ``distance`` takes geometry objects, one per segment, which
costs an object per curve segment, and because python-fcl's distances between thin boxes and convex prisms
were measured too large here (docs/checkers.md); these formulas are exact.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

__all__ = ["near_segment", "point_segment_distance2", "segment_segment_distance2", "segment_ring_distance",
           "point_ring_distance", "in_angle", "crossing_step", "segments_cross"]


def in_angle(x: np.ndarray, y: np.ndarray, apex: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Whether (x, y) lies in the closed angle at *apex* from the ray towards *first* to the ray towards
    *second* (the narrower way round, narrower than pi): the paper's angle test (Figs. 4-6).

    The test is decided by signs rather than by angles. With e = first - apex, f = second - apex and
    d = (x, y) - apex, every d is a combination alpha e + beta f, and cross(e, d) = beta cross(e, f),
    cross(d, f) = alpha cross(e, f); so d lies in the angle (alpha, beta >= 0) iff both cross products have
    the sign of cross(e, f) or are 0. This is the set the paper's criterion describes (each direction's angle
    measured from the ray towards *first* and compared with the angle's width; printed with absolute angles,
    ambiguous where they wrap at +-pi), without an arctan2 per point, which cost about 2.5 ms of a
    paper-budget run on paper/triangle. The apex itself is in it.

    *apex*, *first* and *second* are (2,) or, one triangle per point, (..., 2) broadcasting with x and y.
    """
    e, f = first - apex, second - apex
    ex, ey, fx, fy = e[..., 0], e[..., 1], f[..., 0], f[..., 1]
    turn = np.sign(ex * fy - ey * fx)
    dx, dy = x - apex[..., 0], y - apex[..., 1]
    return (turn * (ex * dy - ey * dx) >= 0.0) & (turn * (dx * fy - dy * fx) >= 0.0)


def point_segment_distance2(px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray, dx: np.ndarray,
                            dy: np.ndarray) -> np.ndarray:
    """Squared distance from points (px, py) to the segments from (ax, ay) along (dx, dy); all broadcast.

    A segment of length 0 is its point.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _nearest_point_distance2(((px, py),), ax, ay, dx, dy)


def _nearest_point_distance2(points: tuple[tuple[np.ndarray, np.ndarray], ...], ax: np.ndarray, ay: np.ndarray,
                             dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The smallest squared distance from the points ``(px, py)`` of *points* to the segments from (ax, ay)
    along (dx, dy), all broadcast: the segment's squared length and its guard computed once for them all (the
    segment distance's callers measure two ends against one segment). The caller sets numpy's errstate."""
    len2 = dx * dx + dy * dy
    positive = len2 > 0.0
    scale = np.where(positive, len2, 1.0)
    best = None
    for px, py in points:
        ux, uy = px - ax, py - ay
        t = np.where(positive, (ux * dx + uy * dy) / scale, 0.0)
        t = np.minimum(np.maximum(t, 0.0), 1.0)
        ex, ey = ux - t * dx, uy - t * dy
        d2 = ex * ex + ey * ey
        best = d2 if best is None else np.minimum(best, d2)
    assert best is not None
    return best


def near_segment(px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray, dx: np.ndarray, dy: np.ndarray,
                 reach2: np.ndarray) -> np.ndarray:
    """Whether points (px, py) lie within sqrt(*reach2*) of the segments from (ax, ay) along (dx, dy); all
    broadcast. Exact, with no division: the distance is the nearer end's where the point's projection falls
    outside the segment (so testing both ends is exact there, the other end being farther), and the distance
    to the line, |cross| / |d|, where it falls inside (compared as cross^2 <= reach2 |d|^2)."""
    ux, uy = px - ax, py - ay
    wx, wy = ux - dx, uy - dy
    t, len2, cross = ux * dx + uy * dy, dx * dx + dy * dy, ux * dy - uy * dx
    return ((ux * ux + uy * uy <= reach2) | (wx * wx + wy * wy <= reach2)
            | ((t > 0.0) & (t < len2) & (cross * cross <= reach2 * len2)))


def segments_cross(ax: np.ndarray, ay: np.ndarray, dx: np.ndarray, dy: np.ndarray, px: np.ndarray,
                   py: np.ndarray, ex: np.ndarray, ey: np.ndarray) -> np.ndarray:
    """Whether the segments from (ax, ay) along (dx, dy) and from (px, py) along (ex, ey) cross or touch, by
    orientations; all broadcast. The orientations of p, q against the first segment and of a, b against the
    second: a proper or touching crossing has both pairs on opposite sides or on the line. Four zeros mean
    collinear segments, which this leaves to the callers' endpoint distances (0 where they overlap)."""
    qx, qy, bx, by = px + ex, py + ey, ax + dx, ay + dy
    o1 = dx * (py - ay) - dy * (px - ax)
    o2 = dx * (qy - ay) - dy * (qx - ax)
    o3 = ex * (ay - py) - ey * (ax - px)
    o4 = ex * (by - py) - ey * (bx - px)
    return (o1 * o2 <= 0.0) & (o3 * o4 <= 0.0) & ~((o1 == 0.0) & (o2 == 0.0))


def segment_segment_distance2(ax: np.ndarray, ay: np.ndarray, dx: np.ndarray, dy: np.ndarray, px: np.ndarray,
                              py: np.ndarray, ex: np.ndarray, ey: np.ndarray) -> np.ndarray:
    """Squared distance between the segments from (ax, ay) along (dx, dy) and from (px, py) along (ex, ey);
    all broadcast. 0 where they cross or touch; otherwise, as for any two disjoint segments, the smallest of
    the four endpoint-to-segment distances."""
    qx, qy, bx, by = px + ex, py + ey, ax + dx, ay + dy
    cross = segments_cross(ax, ay, dx, dy, px, py, ex, ey)
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = np.minimum(_nearest_point_distance2(((ax, ay), (bx, by)), px, py, ex, ey),
                        _nearest_point_distance2(((px, py), (qx, qy)), ax, ay, dx, dy))
    return np.where(cross, 0.0, d2)


def segment_ring_distance(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray, ring: np.ndarray,
                          inside_a: np.ndarray) -> np.ndarray:
    """Exact distance from segments a -> b (arrays of one shape) to the closed region bounded by *ring*
    (V, 2): 0 where a segment touches or crosses an edge or starts inside (*inside_a*, from the caller's
    point test; a segment that starts inside and crosses no edge lies inside); otherwise the smallest
    segment-to-edge distance (:func:`segment_segment_distance2`), edges broadcast against the segments a
    chunk at a time (:func:`_edge_chunks`)."""
    shape = np.broadcast(ax, ay, bx, by).shape
    ax, ay, bx, by = (np.ravel(v) for v in np.broadcast_arrays(ax, ay, bx, by))
    dx, dy = bx - ax, by - ay
    best = np.full(ax.shape, np.inf)
    for px, py, ex, ey in _edge_chunks(ring, ax.size):
        np.minimum(best, segment_segment_distance2(ax, ay, dx, dy, px, py, ex, ey).min(axis=0), out=best)
    return np.where(inside_a, 0.0, np.sqrt(best).reshape(shape))


def point_ring_distance(x: np.ndarray, y: np.ndarray, ring: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Exact distance from points to the closed region bounded by *ring* (0 where *inside*): the segment
    case with a == b, at a quarter of the cost."""
    shape = np.broadcast(x, y).shape
    x, y = (np.ravel(v) for v in np.broadcast_arrays(x, y))
    best = np.full(x.shape, np.inf)
    for px, py, ex, ey in _edge_chunks(ring, x.size):
        np.minimum(best, point_segment_distance2(x, y, px, py, ex, ey).min(axis=0), out=best)
    return np.where(inside, 0.0, np.sqrt(best).reshape(shape))


def _edge_chunks(ring: np.ndarray, count: int,
                 entries: int = 1 << 16) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """The edges of *ring* (V, 2) as columns ``(px, py, ex, ey)`` of shape (c, 1) each (start and vector), c
    edges at a time so that c x *count* stays within *entries* (at least one edge): broadcast against
    *count* flat segments or points, one call per chunk computes all their (edge, element) pairs. Edges
    lead, so that numpy's inner loops run along the long axis; one call per edge (the simple loop) costs
    some 80 numpy calls an edge, 60 ms a route against an outline of 800 edges."""
    ring = np.asarray(ring, dtype=float)
    p, e = ring, np.roll(ring, -1, axis=0) - ring
    step = max(1, entries // max(count, 1))
    for c in range(0, len(ring), step):
        yield p[c:c + step, 0, None], p[c:c + step, 1, None], e[c:c + step, 0, None], e[c:c + step, 1, None]


def crossing_step(x: np.ndarray, y: np.ndarray, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray,
                  y1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One edge (x0, y0) -> (x1, y1) of the even-odd crossing-number test for points (x, y); all broadcast.

    Returns ``(crosses, on_edge)``: whether the horizontal ray from the point to +x crosses the edge (a point
    is inside a ring iff an odd number of its edges are crossed), and whether the point lies on the edge
    (exactly collinear with it, within its extent), which makes it inside the closed set. Callers combine the
    edges of a ring by XOR and OR: one edge at a time (a loop over the edges) or as a flat array of
    (point, edge) rows reduced per point.
    """
    dx, dy = x1 - x0, y1 - y0
    run = (y - y0) * dx
    with np.errstate(divide="ignore", invalid="ignore"):
        # a horizontal edge never crosses a horizontal ray: its straddle test is False, its division masked
        crosses = ((y0 > y) != (y1 > y)) & (x < x0 + run / np.where(dy == 0.0, 1.0, dy))
    on_edge = run == dy * (x - x0)  # collinear; within the edge's extent only where any point is (rarely)
    if on_edge.any():
        on_edge &= ((y >= np.minimum(y0, y1)) & (y <= np.maximum(y0, y1)) & (x >= np.minimum(x0, x1))
                    & (x <= np.maximum(x0, x1)))
    return crosses, on_edge
