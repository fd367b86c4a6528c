"""The collision model of 3-D checkers whose obstacles answer two point queries: membership and signed
distance (exact formulas for ``analytic``, trimesh's mesh queries for ``trimesh``).

A segment's distance to an obstacle follows from point distances alone, because a signed distance f is
1-Lipschitz: on a segment of length L between points where f takes f0 and f1, no point is closer than
(f0 + f1 - L) / 2, and min(f0, f1) is attained. Branch and bound on that interval bound (split at the middle,
drop the halves whose bound cannot beat the best value seen) finds the minimum within a tolerance in about
log2(L / tolerance) rounds, and in each round only the few halves that can still hold it are evaluated, for
every segment of the population at once. Obstacles' bounding boxes give the broad phase: the gap between a
segment's box and an obstacle's box is a lower bound of their distance, so segments far from an obstacle
are never evaluated against it.

Written here because none of the dependencies computes segment-to-solid distances for primitives and meshes
alike: python-fcl's distances are unreliable (LIBRARY-NOTES.md), trimesh has point queries only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from curveplan import CollisionModel

PointQuery = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

#: The most rounds of bisection: a segment 2^60 times longer than the tolerance is beyond any scene.
MAX_ROUNDS = 60


class FieldModel(CollisionModel):
    """Obstacles in 3-D given by bounding boxes (m, 6), membership tests and signed distances.

    :param boxes: ``(xmin, xmax, ymin, ymax, zmin, zmax)`` per obstacle.
    :param contains: per obstacle, ``contains(x, y, z) -> bool`` (surface included).
    :param signed_distance: per obstacle, the signed distance (positive outside, 1-Lipschitz).
    :param tolerance: how far above the true distance :meth:`pieces_violate` may still say True, and how far
        below it :meth:`distance` may answer.
    """

    def __init__(self, boxes: np.ndarray, contains: Sequence[PointQuery], signed_distance: Sequence[PointQuery],
                 tolerance: float) -> None:
        self.boxes = np.asarray(boxes, dtype=float).reshape(-1, 6)
        self.lo, self.hi = self.boxes[:, 0::2], self.boxes[:, 1::2]
        self._contains, self._sdf = list(contains), list(signed_distance)
        self.tolerance = float(tolerance)
        self.n_obstacles = len(self.boxes)

    def inside(self, points: np.ndarray) -> np.ndarray:
        P, n, _ = points.shape
        flat = points.reshape(-1, 3)
        out = np.zeros((self.n_obstacles, P * n), dtype=bool)
        for i in range(self.n_obstacles):
            near = np.flatnonzero(((flat >= self.lo[i]) & (flat <= self.hi[i])).all(axis=1))
            if near.size:
                q = flat[near]
                out[i, near] = self._contains[i](q[:, 0], q[:, 1], q[:, 2])
        return out.reshape(self.n_obstacles, P, n).transpose(1, 0, 2)

    def _gap(self, i: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The distance between each segment's box and obstacle i's box: a lower bound of their distance."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        d = np.maximum(np.maximum(self.lo[i] - hi, lo - self.hi[i]), 0.0)
        return np.sqrt((d * d).sum(axis=-1))

    def _f(self, i: int, p: np.ndarray) -> np.ndarray:
        return self._sdf[i](p[:, 0], p[:, 1], p[:, 2])

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Distances (P, m, N) of segments a -> b (P, N, 3): within :attr:`tolerance` below the true ones
        where they matter, the box gap (a lower bound) where a segment is farther from an obstacle than some
        point of its route is (so the route's smallest distance is exact within the tolerance)."""
        P, N, _ = a.shape
        fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
        out = np.empty((self.n_obstacles, P * N))
        for i in range(self.n_obstacles):
            gap = self._gap(i, fa, fb)
            # an upper bound of route p's distance to obstacle i: the smallest distance of a few of its points
            stride = max(1, N // 16)
            probe = a[:, ::stride].reshape(-1, 3)
            reach = np.maximum(self._f(i, probe).reshape(P, -1).min(axis=1), 0.0)
            near = np.flatnonzero(gap <= np.repeat(reach, N))
            out[i] = gap
            if near.size:
                out[i, near] = self._segment_distance(i, fa[near], fb[near])
        return out.reshape(self.n_obstacles, P, N).transpose(1, 0, 2)

    def _segment_distance(self, i: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Lower bounds (K,) of the distances of segments a -> b (K, 3) to obstacle i, within the tolerance."""
        tol = self.tolerance
        fa, fb = self._f(i, a), self._f(i, b)
        best = np.minimum(fa, fb)
        low = np.full(len(a), np.inf)
        item, p0, p1, f0, f1 = np.arange(len(a)), a, b, fa, fb
        for _ in range(MAX_ROUNDS):
            length = np.sqrt(((p1 - p0) ** 2).sum(axis=1))
            bound = (f0 + f1 - length) / 2.0
            done = bound >= best[item] - tol
            np.minimum.at(low, item[done], bound[done])
            keep = ~done
            if not keep.any():
                break
            item, p0, p1, f0, f1 = item[keep], p0[keep], p1[keep], f0[keep], f1[keep]
            mid = (p0 + p1) / 2.0
            fm = self._f(i, mid)
            np.minimum.at(best, item, fm)
            item, p0, p1 = np.concatenate([item, item]), np.concatenate([p0, mid]), np.concatenate([mid, p1])
            f0, f1 = np.concatenate([f0, fm]), np.concatenate([fm, f1])
        else:
            np.minimum.at(low, item, (f0 + f1 - np.sqrt(((p1 - p0) ** 2).sum(axis=1))) / 2.0)
        return np.clip(np.minimum(low, best), 0.0, None)

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """True where segment j of route p comes within ``radius[p]`` of obstacle i: where an end is that
        close, or where bisection finds a point that close; False where the Lipschitz bound keeps every part
        of the segment farther; True for parts shorter than the tolerance that stay undecided (so at most the
        tolerance beyond the radius)."""
        P, N, _ = a.shape
        fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
        r = np.repeat(np.asarray(radius, dtype=float).reshape(-1), N)
        out = np.zeros((self.n_obstacles, P * N), dtype=bool)
        tol = self.tolerance
        for i in range(self.n_obstacles):
            near = np.flatnonzero(self._gap(i, fa, fb) <= r)
            if not near.size:
                continue
            p0, p1, rr = fa[near], fb[near], r[near]
            f0, f1 = self._f(i, p0), self._f(i, p1)
            hit = np.minimum(f0, f1) <= rr
            item = np.flatnonzero(~hit)
            p0, p1, f0, f1 = p0[item], p1[item], f0[item], f1[item]
            for _ in range(MAX_ROUNDS):
                length = np.sqrt(((p1 - p0) ** 2).sum(axis=1))
                open_ = (f0 + f1 - length) / 2.0 <= rr[item]
                short = open_ & (length <= tol)
                hit[item[short]] = True
                keep = open_ & ~short & ~hit[item]
                if not keep.any():
                    break
                item, p0, p1, f0, f1 = item[keep], p0[keep], p1[keep], f0[keep], f1[keep]
                mid = (p0 + p1) / 2.0
                fm = self._f(i, mid)
                hit[item[fm <= rr[item]]] = True
                item, p0, p1 = np.concatenate([item, item]), np.concatenate([p0, mid]), np.concatenate([mid, p1])
                f0, f1 = np.concatenate([f0, fm]), np.concatenate([fm, f1])
            out[i, near] = hit
        return out.reshape(self.n_obstacles, P, N).transpose(1, 0, 2)
