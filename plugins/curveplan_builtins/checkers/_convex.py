"""Simple polygons as unions of convex parts, and the parts as half-planes: what the analytic checker's
continuous test decides most chords with (:class:`ConvexParts`).

Written by hand (ear clipping, then the Hertel-Mehlhorn merge) rather than with shapely's
``constrained_delaunay_triangles`` so that the analytic checker does not import shapely: its compile is
part of curveplan's fixed cost (docs/performance.md, issue 8). The polygons it is asked for are small (at
most :data:`MAX_DECOMPOSED` vertices), so the quadratic and cubic loops cost microseconds to a millisecond.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Non-convex polygons with at most this many vertices are cut into convex parts; longer rings keep the
#: edge-by-edge test (ear clipping is cubic in the vertices in the worst case).
MAX_DECOMPOSED = 16


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _counter_clockwise(ring: np.ndarray) -> np.ndarray:
    """The ring's vertices counter-clockwise, with collinear and repeated vertices dropped."""
    x, y = ring[:, 0], ring[:, 1]
    if float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) < 0.0:
        ring = ring[::-1]
    keep = [i for i in range(len(ring))
            if _cross(ring[i - 1], ring[i], ring[(i + 1) % len(ring)]) != 0.0]
    return ring[keep]


def is_convex(ring: np.ndarray) -> bool:
    """Whether the closed ring (V, 2), either orientation, bounds a convex region."""
    ring = _counter_clockwise(np.asarray(ring, dtype=float))
    return len(ring) >= 3 and all(_cross(ring[i - 2], ring[i - 1], ring[i]) > 0.0 for i in range(len(ring)))


def _inside_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """Whether p lies in the closed counter-clockwise triangle a, b, c."""
    return _cross(a, b, p) >= 0.0 and _cross(b, c, p) >= 0.0 and _cross(c, a, p) >= 0.0


def _triangles(ring: np.ndarray) -> list[list[int]]:
    """Ear clipping of a simple counter-clockwise ring without collinear vertices: index triples."""
    left = list(range(len(ring)))
    out: list[list[int]] = []
    while len(left) > 3:
        for k in range(len(left)):
            before, apex, after = left[k - 1], left[k], left[(k + 1) % len(left)]
            a, b, c = ring[before], ring[apex], ring[after]
            if _cross(a, b, c) <= 0.0:
                continue  # a reflex (or flat) corner is no ear
            if any(_inside_triangle(ring[v], a, b, c) for v in left if v not in (before, apex, after)):
                continue
            out.append([before, apex, after])
            del left[k]
            break
        else:  # no ear: not a simple polygon (a simple one always has two), which the obstacle refuses
            raise ValueError("the polygon is not simple")
    out.append(left)
    return out


def _merged(p: list[int], q: list[int], ring: np.ndarray) -> list[int] | None:
    """The union of two convex parts sharing an edge, when it is convex too; else None."""
    for k in range(len(p)):
        u, v = p[k], p[(k + 1) % len(p)]
        if v in q and q[(q.index(v) + 1) % len(q)] == u:
            break
    else:
        return None
    a = p[k + 1:] + p[:k + 1]  # v ... u
    s = q.index(u)
    b = q[s + 1:] + q[:s + 1]  # u's successor ... v, u
    part = a + b[:-2]  # v ... u, then q from after u to before v
    n = len(part)
    if all(_cross(ring[part[i - 1]], ring[part[i]], ring[part[(i + 1) % n]]) >= 0.0 for i in range(n)):
        return part
    return None


def convex_parts(ring: np.ndarray) -> list[np.ndarray]:
    """Convex polygons (counter-clockwise vertex arrays) whose union is the simple polygon *ring* (V, 2):
    the ring itself when it is convex; else the ear-clipping triangles, adjacent ones merged while the union
    stays convex (Hertel-Mehlhorn: at most four times the fewest convex parts). The ring must be simple, as
    the scenario's polygons are (checked when they are read); a simple polygon always has an ear to clip.
    """
    ring = _counter_clockwise(np.asarray(ring, dtype=float))
    if is_convex(ring):
        return [ring]
    parts = _triangles(ring)
    merged = True
    while merged:
        merged = False
        for i in range(len(parts)):
            for j in range(i + 1, len(parts)):
                union = _merged(parts[i], parts[j], ring)
                if union is not None:
                    parts[i] = union
                    del parts[j]
                    merged = True
                    break
            if merged:
                break
    return [ring[part] for part in parts]


class ConvexParts:
    """Convex polygons as half-planes, one flat array of edges: edge e of part q has unit outward normal
    ``(nx[e], ny[e])`` and offset ``c[e]``, so that ``nx x + ny y - c`` is the signed distance of (x, y) from
    its line (positive outside); part q's edges are rows ``first[q]`` to ``first[q + 1]``, starting at
    ``start`` along ``vec``."""

    def __init__(self, parts: Sequence[np.ndarray]) -> None:
        starts = [np.asarray(p, dtype=float) for p in parts]
        self.start = np.concatenate(starts)
        self.vec = np.concatenate([np.roll(p, -1, axis=0) - p for p in starts])
        length = np.hypot(self.vec[:, 0], self.vec[:, 1])
        self.nx, self.ny = self.vec[:, 1] / length, -self.vec[:, 0] / length
        self.c = self.nx * self.start[:, 0] + self.ny * self.start[:, 1]
        self.count = np.array([len(p) for p in starts], dtype=np.int64)
        self.first = np.concatenate([[0], np.cumsum(self.count)])
        #: a rounding scale: 1 plus the largest coordinate
        self.scale = float(1.0 + np.abs(self.start).max())
