"""Which pairs of a visibility graph's nodes can be tangent at both ends, by the pair's direction: the
candidate pairs of :mod:`curveplan.visibility` (its step 1) without every node against every other where the
nodes' tangent arcs are narrow.

A segment's line is tangent at an obstacle vertex when both of the vertex's ring neighbours lie on one side
of it: its direction, modulo pi, lies in the vertex's *tangent arc*, whose length is the corner's turn angle
(pi less the interior angle; :func:`turn_share` is it over pi). A pair can be an edge only when its
direction lies in both ends' arcs. With the directions cut in B *buckets* (by a pseudo-angle:
:func:`direction_bucket`), each pair is enumerated once, in the bucket of its direction, among the nodes whose
arc meets that bucket (:func:`direction_groups`); and within a bucket of half-width h round a direction t,
two nodes a segment of length at most L joins have offsets across t within L sin h of each other
(:func:`band_width`): the nodes sorted by that offset, each pairs with those in its band only. Among 100
circles grown by a margin (arcs of a few degrees) that leaves some 2% of the pairs; among pentagons
(72-degree arcs) and on street maps (90 degrees) it saves nothing, and the pairs are enumerated all against
all (one group, bucket -1).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

__all__ = ["turn_share", "direction_bucket", "bucket_angle", "band_width", "direction_groups", "block_pairs",
           "band_pairs", "ragged", "chunks", "BUCKETS", "DIRECTION_GAIN", "GROUP_PAIRS", "PAIRS"]

#: The most candidate pairs (or segment samples, or segment pieces) one step of a visibility graph's
#: construction holds: small enough for its dozen temporary arrays to stay in the processor's cache (blocks
#: of 2^20 pairs took 7 times as long as blocks of 2^15 among 10 circles, in page faults).
PAIRS = 1 << 15

Pairs = Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]

#: The bucket counts tried (:func:`direction_groups`).
BUCKETS = (16, 32, 64)

#: The buckets are used where they leave fewer than this share of the all-against-all pairs: a bucket's pair
#: costs more than one of the dense blocks (its direction's bucket, its band).
DIRECTION_GAIN = 0.5

#: What one group costs beside its pairs, in pairs (a few dozen array calls).
GROUP_PAIRS = 4_000


def turn_share(nodes: np.ndarray, before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """The turn angle over pi (N,) of each corner *nodes* between its ring neighbours *before* and *after*
    (N, 2): the share of the directions (modulo pi) in which a segment is tangent there."""
    u, v = nodes - before, after - nodes
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return np.arctan2(np.abs(cross), np.einsum("ij,ij->i", u, v)) / math.pi


def direction_bucket(dx: np.ndarray, dy: np.ndarray, buckets: int) -> np.ndarray:
    """The bucket of each direction (dx, dy) modulo pi, 0 ... *buckets* - 1, by its pseudo-angle (increasing
    with the angle from 0 to pi: 1 - dx / (|dx| + dy) with the direction turned into the upper half plane):
    the same arithmetic for a segment's direction and for a tangent arc's ends."""
    flip = (dy < 0.0) | ((dy == 0.0) & (dx < 0.0))
    dx, dy = np.where(flip, -dx, dx), np.where(flip, -dy, dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = 1.0 - dx / (np.abs(dx) + dy)
    return np.clip(np.floor(np.nan_to_num(q) * (buckets / 2.0)).astype(np.int64), 0, buckets - 1)


def bucket_angle(k: int, buckets: int) -> float:
    """The angle (0 ... pi) where bucket *k* of *buckets* begins (*k* = *buckets*: pi), the pseudo-angle of
    :func:`direction_bucket` inverted."""
    q = 2.0 * k / buckets
    return math.atan2(q, 1.0 - q) if q <= 1.0 else 0.5 * math.pi + math.atan2(q - 1.0, 2.0 - q)


def band_width(bucket: int, buckets: int, length: float, scale: float) -> tuple[float, float]:
    """The direction t (an angle) of *bucket*'s middle and the most by which the offsets across t, ``y cos t
    - x sin t``, of two points joined by a segment of length at most *length* in that bucket differ (widened
    for the rounding of coordinates of size *scale*)."""
    lo, hi = bucket_angle(bucket, buckets), bucket_angle(bucket + 1, buckets)
    half = 0.5 * (hi - lo) + 1e-9
    return 0.5 * (lo + hi), length * math.sin(min(half, 0.5 * math.pi)) * (1.0 + 1e-9) + 1e-9 * (scale + length)


def _tangent_arcs(nodes: np.ndarray, before: np.ndarray, after: np.ndarray
                  ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The directions (dx, dy) that begin and end each corner's tangent arc, counterclockwise, each widened
    by 1e-7 radians (far above the rounding of a direction's bucket)."""
    u, v = before - nodes, after - nodes
    tu = np.arctan2(u[:, 1], u[:, 0]) % math.pi
    tv = np.arctan2(v[:, 1], v[:, 0]) % math.pi
    span = (tv - tu) % math.pi  # the arc from u's direction to v's (counterclockwise, modulo pi)
    mid = tu + 0.5 * span
    mx, my = np.cos(mid), np.sin(mid)
    tangent = (mx * u[:, 1] - my * u[:, 0]) * (mx * v[:, 1] - my * v[:, 0]) >= 0.0
    start = np.where(tangent, tu, tv) - 1e-7
    stop = np.where(tangent, tu + span, tv + (math.pi - span)) + 1e-7
    return (np.cos(start), np.sin(start)), (np.cos(stop), np.sin(stop))


def direction_groups(nodes: np.ndarray, before: np.ndarray, after: np.ndarray, share: np.ndarray,
                     length: float) -> list[tuple[np.ndarray, int, int]]:
    """How to enumerate the pairs among *nodes* (M, 2) (corners between *before* and *after*, *share* their
    :func:`turn_share`, 0.5 or more for start and goal: all directions) joined by segments of at most
    *length*: ``(group, bucket, buckets)`` triples, *group* the positions of the nodes to pair in that
    bucket; one triple ``(all, -1, 1)`` where the buckets would not pay (module doc)."""
    m = len(nodes)
    whole = [(np.arange(m), -1, 1)]
    lo, hi = _tangent_arcs(nodes, before, after)
    spread = float(np.hypot(*np.ptp(nodes, axis=0))) if m else 0.0
    best, choice = DIRECTION_GAIN * 0.5 * float(m) ** 2, None
    for buckets in BUCKETS:
        first, last = direction_bucket(*lo, buckets), direction_bucket(*hi, buckets)
        b = np.arange(buckets)[:, None]
        member = np.where(first <= last, (b >= first) & (b <= last), (b >= first) | (b <= last))
        member[:, share >= 0.5] = True  # (start, goal and sharp corners: all)
        _, width = band_width(0, buckets, length, 0.0)
        band = min(1.0, 2.0 * 1.5 * width / spread) if spread > 0.0 else 1.0  # (1.5: the buckets' unevenness)
        cost = 0.5 * band * float(np.square(member.sum(axis=1, dtype=np.float64)).sum()) + GROUP_PAIRS * buckets
        if cost < best:
            best, choice = cost, (buckets, member)
    if choice is None:
        return whole
    buckets, member = choice
    return [(np.flatnonzero(member[b]), b, buckets) for b in range(buckets)]


def block_pairs(x: np.ndarray, y: np.ndarray, ds: np.ndarray, dg: np.ndarray, reach: float, kept: float) -> Pairs:
    """The pairs a < b of the points (*x*, *y*) (M,) whose segment lies within *reach* (``|ab| + min(ds[a] +
    dg[b], ds[b] + dg[a]) <= reach``, *ds* and *dg* the points' distances to start and goal) and not within
    *kept* (that test with *kept*, both points' ``ds + dg`` within it too), with their directions (dx, dy)
    = point b - point a: each row against every later point, a block of rows at a time (at most
    :data:`PAIRS` pairs a block, never the (M, M) square), in row-major order."""
    was = ds + dg <= kept  # (the points of the kept graph's ellipse)
    m = x.size
    r0 = 0
    while r0 < m - 1:
        r1 = min(m - 1, r0 + max(1, PAIRS // (m - r0)))
        r, c = slice(r0, r1), slice(r0 + 1, m)
        dx = x[None, c] - x[r, None]
        dy = y[None, c] - y[r, None]
        upper = np.arange(r0 + 1, m)[None, :] > np.arange(r0, r1)[:, None]
        if math.isfinite(reach) or math.isfinite(kept):
            # the ellipse first, on the whole block (a narrow one drops most pairs), then the tangents
            # on the pairs left: the same pairs, in the same order, as the tangents first
            f = np.hypot(dx, dy) + np.minimum(ds[r, None] + dg[None, c], ds[None, c] + dg[r, None])
            upper &= f <= reach
            if math.isfinite(kept):  # (and not the kept graph's pairs)
                upper &= ~(was[r, None] & was[None, c] & (f <= kept))
        a, b = np.nonzero(upper)
        yield a + r0, b + r0 + 1, dx[a, b], dy[a, b]
        r0 = r1


def band_pairs(x: np.ndarray, y: np.ndarray, ds: np.ndarray, dg: np.ndarray, reach: float, kept: float,
               bucket: int, buckets: int) -> Pairs:
    """:func:`block_pairs` for the pairs whose direction may lie in *bucket* of *buckets* (and some others,
    in no particular order): the points in the order of their offsets across the bucket's middle direction,
    each against the later ones within :func:`band_width`; the same ellipse and kept tests, with the same
    arithmetic."""
    if x.size < 2:
        return
    was = ds + dg <= kept
    length = reach if math.isfinite(reach) else float(np.hypot(np.ptp(x), np.ptp(y)))
    t, width = band_width(bucket, buckets, length, float(np.abs(x).max() + np.abs(y).max()))
    offset = y * math.cos(t) - x * math.sin(t)
    order = np.argsort(offset, kind="stable")
    sorted_ = offset[order]
    count = np.searchsorted(sorted_, sorted_ + width, side="right") - np.arange(x.size) - 1
    for part in chunks(count, PAIRS):
        row, col = ragged(part + 1, count[part])
        u, w = order[part[row]], order[col]
        a, b = np.minimum(u, w), np.maximum(u, w)
        dx, dy = x[b] - x[a], y[b] - y[a]
        if math.isfinite(reach) or math.isfinite(kept):
            f = np.hypot(dx, dy) + np.minimum(ds[a] + dg[b], ds[b] + dg[a])
            keep = f <= reach
            if math.isfinite(kept):
                keep &= ~(was[a] & was[b] & (f <= kept))
            a, b, dx, dy = a[keep], b[keep], dx[keep], dy[keep]
        yield a, b, dx, dy


def ragged(first: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Runs of consecutive integers, run r being ``first[r]`` to ``first[r] + count[r] - 1``, laid end to end:
    ``(run, value)`` of every element."""
    run = np.repeat(np.arange(len(count)), count)
    return run, np.arange(run.size) - (np.cumsum(count) - count)[run] + np.asarray(first)[run]


def chunks(count: np.ndarray, most: int) -> Iterator[np.ndarray]:
    """Consecutive index ranges of *count* whose sums stay near *most* (one row at least each)."""
    total = np.cumsum(count)
    start = 0
    while start < len(count):
        base = total[start - 1] if start else 0
        stop = max(start + 1, int(np.searchsorted(total, base + most, side="right")))
        yield np.arange(start, min(stop, len(count)))
        start = stop
