"""Distances from a route's segments to obstacles' edges, for the analytic checker's clearance and verification:
the exact distance to a ring of many vertices culled per route by a k-d tree of points along it
(:func:`culled_segment_ring_distance`), the nearest of each segment's ragged list of edges
(:func:`nearest_edge_distance2`), and whether two segments come within a reach (:func:`segments_near`).

Written by hand for the reasons the analytic checker gives (closed forms over whole arrays at once).
"""

from __future__ import annotations

from typing import cast

import numpy as np

from curveplan.plugin import near_segment, segment_ring_distance, segment_segment_distance2, segments_cross

from ._broad import ragged

#: Rings with more vertices than this (the polygonized curved kinds) get the culled clearance.
CULL_VERTICES = 64


def culled_segment_ring_distance(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray,
                                 ring: np.ndarray, inside_a: np.ndarray) -> np.ndarray:
    """:func:`~curveplan.geometry.segment_ring_distance` for a ring of many vertices, exact where it matters.

    The ring is sampled at points no farther than e apart (its vertices, plus points along its long straight
    edges). With d the distance from a segment's midpoint to the nearest sample (a k-d tree query) and h half
    the segment's length, the segment's distance to the ring lies in [d - h - e/2, d]. In each row (route),
    only segments whose lower bound is at most the row's smallest upper bound can be the closest, so only they
    are computed exactly; every other segment gets its lower bound. The row's minimum, the route's
    clearance, is therefore exact (the only use: :meth:`.analytic.AnalyticModel.clearance`). Segments that start
    inside are 0 either way.
    """
    from scipy.spatial import cKDTree

    samples, spacing = ring_samples(ring)
    mid = np.stack([(ax + bx) / 2.0, (ay + by) / 2.0], axis=-1)
    half = np.hypot(bx - ax, by - ay) / 2.0
    upper = cast(np.ndarray, cKDTree(samples).query(mid.reshape(-1, 2))[0]).reshape(ax.shape)  # (stubs: array or float)
    lower = np.maximum(upper - half - spacing / 2.0, 0.0)
    exact = (lower <= upper.min(axis=-1, keepdims=True)) | inside_a
    out = np.where(inside_a, 0.0, lower)
    out[exact] = segment_ring_distance(ax[exact], ay[exact], bx[exact], by[exact], ring, inside_a[exact])
    return out


def ring_samples(ring: np.ndarray) -> tuple[np.ndarray, float]:
    """Points on the ring at most *spacing* apart along it: the vertices, and points inserted along every edge
    longer than the 90th percentile of the edge lengths; and that spacing."""
    ends = np.vstack([ring[1:], ring[:1]])
    lengths = np.sqrt(((ends - ring) ** 2).sum(axis=1))
    spacing = float(np.percentile(lengths, 90))
    pieces = [ring]
    for start, end, length in zip(ring, ends, lengths):
        if length > spacing:
            t = np.linspace(0.0, 1.0, int(np.ceil(length / spacing)) + 1)[1:-1, None]
            pieces.append(start + t * (end - start))
    return np.concatenate(pieces), spacing


def ring_distance_for_clearance(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray, ring: np.ndarray,
                                inside_a: np.ndarray) -> np.ndarray:
    """A segment's distance to a ring as the clearance takes it: :func:`culled_segment_ring_distance` for a
    ring of more than :data:`CULL_VERTICES` vertices, else the exact one for every segment."""
    if len(ring) > CULL_VERTICES:
        return culled_segment_ring_distance(ax, ay, bx, by, ring, inside_a)
    return segment_ring_distance(ax, ay, bx, by, ring, inside_a)


def segments_near(ax: np.ndarray, ay: np.ndarray, dx: np.ndarray, dy: np.ndarray, px: np.ndarray, py: np.ndarray,
                  ex: np.ndarray, ey: np.ndarray, reach2: np.ndarray) -> np.ndarray:
    """Whether the segments from (ax, ay) along (dx, dy) and from (px, py) along (ex, ey) come within
    sqrt(*reach2*) of each other; all broadcast. As :func:`~curveplan.geometry.segment_segment_distance2`:
    they cross or touch (orientations), or, as for any two disjoint segments, an end of one is within reach
    of the other (:func:`~curveplan.geometry.near_segment`)."""
    qx, qy, bx, by = px + ex, py + ey, ax + dx, ay + dy
    return (segments_cross(ax, ay, dx, dy, px, py, ex, ey)
            | near_segment(ax, ay, px, py, ex, ey, reach2) | near_segment(bx, by, px, py, ex, ey, reach2)
            | near_segment(px, py, ax, ay, dx, dy, reach2) | near_segment(qx, qy, ax, ay, dx, dy, reach2))


def nearest_edge_distance2(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray, start: np.ndarray,
                           vec: np.ndarray, first: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Squared distance (K,) from each segment a -> b (K,) to the nearest of its edges, segment k's edges being
    ``start[e] -> start[e] + vec[e]`` for e from ``first[k]`` to ``first[k] + count[k] - 1`` (count >= 1): one
    row per (segment, edge), the exact :func:`~curveplan.geometry.segment_segment_distance2`, the smallest per
    segment."""
    row, edge = ragged(first, count)
    sx, sy = ax[row], ay[row]
    d2 = segment_segment_distance2(sx, sy, bx[row] - sx, by[row] - sy, start[edge, 0], start[edge, 1], vec[edge, 0],
                                   vec[edge, 1])
    return np.minimum.reduceat(d2, np.cumsum(count) - count)
