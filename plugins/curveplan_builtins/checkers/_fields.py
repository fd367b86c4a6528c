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

An obstacle may instead give the *unsigned* distance to its surface (``signed=False``), which is what a
triangle mesh answers cheaply (:class:`MeshSurface`): it is 1-Lipschitz too, so the same bisection finds where
a segment comes near the surface; a segment that keeps clear of the surface lies wholly inside or wholly
outside (a closed surface separates the two), and one containment test of its first end tells which; the
consecutive chords of a route share their ends, so a run of chords clear of the surface needs one test, or none
when it reaches a chord outside the obstacle's box. So a mesh costs one membership query per crossing of its
surface, not one per bisection point or per chord; :func:`chain_inside` does the same for sample points.

Written here because none of the dependencies computes segment-to-solid distances for primitives and meshes
alike: python-fcl's distances are unreliable (LIBRARY-NOTES.md), trimesh has point queries only.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

from curveplan import CollisionModel

PointQuery = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

#: The most rounds of bisection: a segment 2^60 times longer than the tolerance is beyond any scene.
MAX_ROUNDS = 60

#: Consecutive segments of a route per box in the broad phase (:func:`near_pairs`).
RUN = 24


def near_pairs(lo: np.ndarray, hi: np.ndarray, box_lo: np.ndarray, box_hi: np.ndarray,
               run: int = RUN) -> tuple[np.ndarray, np.ndarray]:
    """``(flat index p * N + j, obstacle)`` of the boxes lo, hi (P, N, 3 each) that meet the obstacles' boxes
    box_lo, box_hi (m, 3 each), in obstacle order.

    Two levels, all in numpy: the common box of each run of :data:`RUN` consecutive boxes of a route against
    every obstacle's box at once (P * N / RUN x m comparisons, not P * N x m), then the members of the runs
    that meet one against it. Exact: a box that meets an obstacle's box lies in a run whose box does."""
    P, N, _ = lo.shape
    m = len(box_lo)
    if not (P and N and m):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    first = np.arange(0, N, run)
    run_lo = np.minimum.reduceat(lo, first, axis=1).reshape(-1, 1, 3)
    run_hi = np.maximum.reduceat(hi, first, axis=1).reshape(-1, 1, 3)
    meet = ((run_lo <= box_hi[None]) & (run_hi >= box_lo[None])).all(axis=2)  # (P * runs, m)
    obstacle, r = np.nonzero(meet.T)
    p, k = np.divmod(r, len(first))
    j = (k * run)[:, None] + np.arange(run)
    keep = j < N
    flat = ((p * N)[:, None] + j)[keep]
    obstacle = np.broadcast_to(obstacle[:, None], j.shape)[keep]
    lo, hi = lo.reshape(-1, 3), hi.reshape(-1, 3)
    exact = ((lo[flat] <= box_hi[obstacle]) & (hi[flat] >= box_lo[obstacle])).all(axis=1)
    return flat[exact].astype(np.int64), obstacle[exact].astype(np.int64)


def chain_inside(points: np.ndarray, near: np.ndarray, crosses: Callable[[np.ndarray], np.ndarray],
                 holds: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """(P * n,) which points (P, n, 3) lie inside a closed surface, given the flat indices *near* of those in
    its box, with few membership queries.

    ``crosses(chords)`` says for flat indices q whether the chord from point q to point q + 1 may meet the
    surface (True when unsure); ``holds(p (K, 3))`` is the membership test. Samples joined by chords that do
    not meet the surface lie on one side; a run of them that reaches a sample outside the box is outside, and
    any other run takes one membership query of its first sample: so the membership test is paid per crossing
    of the surface, not per sample."""
    P, n = points.shape[:2]
    flat = points.reshape(-1, 3)
    in_box = np.zeros(P * n, dtype=bool)
    in_box[near] = True
    row_end = (np.arange(P * n) % n) == n - 1
    chord = np.flatnonzero(~row_end[:-1] & (in_box[:-1] | in_box[1:]))  # chords with an end in the box
    link = ~row_end  # two consecutive samples of a route outside the box: both outside
    link[chord] = ~np.asarray(crosses(chord), dtype=bool)
    start = np.concatenate([[True], ~link[:-1]])
    run = np.cumsum(start) - 1
    outside = np.zeros(run[-1] + 1, dtype=bool)
    outside[run[~in_box]] = True
    first = np.flatnonzero(start)
    ask = np.flatnonzero(~outside)
    inside_run = np.zeros(outside.size, dtype=bool)
    if ask.size:
        inside_run[ask] = holds(flat[first[ask]])
    return inside_run[run] & in_box


def chord_links(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(P * N,) True where segment j of route p (a, b shaped (P, N, 3)) ends where segment j + 1 starts (a
    route's chords do): what :meth:`FieldModel.clear_inside` chains the sides of clear segments along."""
    P, N, _ = a.shape
    link = np.zeros((P, N), dtype=bool)
    link[:, :-1] = (b[:, :-1] == a[:, 1:]).all(axis=-1)
    return link.ravel()


def _by_obstacle(flat: np.ndarray, obstacle: np.ndarray, m: int) -> list[np.ndarray]:
    """:func:`near_pairs`' indices split per obstacle (they come in obstacle order)."""
    return np.split(flat, np.searchsorted(obstacle, np.arange(1, m)))


class FieldModel(CollisionModel):
    """Obstacles in 3-D given by bounding boxes (m, 6), membership tests and signed distances.

    :param boxes: ``(xmin, xmax, ymin, ymax, zmin, zmax)`` per obstacle.
    :param contains: per obstacle, ``contains(x, y, z) -> bool`` (surface included).
    :param signed_distance: per obstacle, the signed distance (positive outside, 1-Lipschitz).
    :param tolerance: how far above the true distance :meth:`pieces_violate` may still say True, and how far
        below it :meth:`distance` may answer.
    :param signed: per obstacle, whether its *signed_distance* is signed (default, all True) or the unsigned
        distance to its closed surface (then containment decides the segments that keep clear of the surface).
    """

    def __init__(self, boxes: np.ndarray, contains: Sequence[PointQuery], signed_distance: Sequence[PointQuery],
                 tolerance: float, signed: Sequence[bool] | None = None) -> None:
        self.boxes = np.asarray(boxes, dtype=float).reshape(-1, 6)
        self.lo, self.hi = self.boxes[:, 0::2], self.boxes[:, 1::2]
        self._contains, self._sdf = list(contains), list(signed_distance)
        self.tolerance = float(tolerance)
        self.n_obstacles = len(self.boxes)
        self._signed = [True] * self.n_obstacles if signed is None else [bool(v) for v in signed]

    def holds(self, i: int, p: np.ndarray) -> np.ndarray:
        """Whether the points p (K, 3) lie in obstacle i (its membership test), a bool array (K,)."""
        return np.asarray(self._contains[i](p[:, 0], p[:, 1], p[:, 2]), dtype=bool)

    def clear_inside(self, i: int, a: np.ndarray, link: np.ndarray, near: np.ndarray, met: np.ndarray) -> np.ndarray:
        """Which of the segments *near* obstacle i (sorted flat indices p * N + j into a (P, N, 3)) that keep
        clear of its surface (``~met``) lie inside it, with as few membership queries as the chain allows.

        A segment that is not near lies outside (its box misses the obstacle's box). Consecutive segments
        that share an end (*link*, :func:`chord_links`) lie on one side while both keep clear of the surface, so a
        run of clear segments takes the side of a linked neighbour that is not near (outside), or else one
        query of its first segment's start. Returns the flat indices of the clear segments found inside.
        """
        clear = near[~met]
        if not clear.size:
            return clear

        def member(q: np.ndarray, of: np.ndarray) -> np.ndarray:
            k = np.minimum(np.searchsorted(of, q), len(of) - 1)
            return of[k] == q

        previous = np.maximum(clear - 1, 0)
        joined = (clear > 0) & link[previous] & member(previous, clear)  # the previous segment: clear, linked
        first, run = clear[~joined], np.cumsum(~joined) - 1
        last = clear[np.concatenate([np.flatnonzero(~joined)[1:], [clear.size]]) - 1]
        before = np.maximum(first - 1, 0)
        outside_before = (first > 0) & link[before] & ~member(before, near)
        after = np.minimum(last + 1, len(link) - 1)
        outside_after = link[last] & ~member(after, near)
        inside_run = np.zeros(first.size, dtype=bool)
        ask = np.flatnonzero(~outside_before & ~outside_after)
        if ask.size:
            inside_run[ask] = self.holds(i, a.reshape(-1, 3)[first[ask]])
        return clear[inside_run[run]]

    def inside(self, points: np.ndarray) -> np.ndarray:
        P, n, _ = points.shape
        flat = points.reshape(-1, 3)
        out = np.zeros((self.n_obstacles, P * n), dtype=bool)
        for i, near in enumerate(_by_obstacle(*near_pairs(points, points, self.lo, self.hi), self.n_obstacles)):
            if not near.size:
                continue
            if self._signed[i]:
                q = flat[near]
                out[i, near] = self._contains[i](q[:, 0], q[:, 1], q[:, 2])
            else:  # membership queries only where the samples' chords cross the surface
                def crosses(q: np.ndarray, i: int = i) -> np.ndarray:
                    return self._hits(i, flat[q], flat[q + 1], np.zeros(q.size))

                def holds(p: np.ndarray, i: int = i) -> np.ndarray:
                    return self.holds(i, p)

                out[i] = chain_inside(points, near, crosses, holds)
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
        point of its route is from any obstacle (so the route's smallest distance, its clearance, is exact
        within the tolerance)."""
        P, N, _ = a.shape
        fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
        out = np.empty((self.n_obstacles, P * N))
        # an upper bound of route p's distance to the obstacles: the smallest distance of a few of its points
        stride = max(1, N // 16)
        probe = a[:, ::stride].reshape(-1, 3)
        reach = np.full(P, np.inf)
        for i in range(self.n_obstacles):
            f = np.maximum(self._f(i, probe), 0.0)
            if not self._signed[i]:  # the distance to the surface: 0 where the probe is inside
                box = np.flatnonzero(((probe >= self.lo[i]) & (probe <= self.hi[i])).all(axis=1))
                f[box[self.holds(i, probe[box])]] = 0.0
            reach = np.minimum(reach, f.reshape(P, -1).min(axis=1))
        grow = reach.reshape(-1, 1, 1)
        link = None
        candidates = _by_obstacle(*near_pairs(np.minimum(a, b) - grow, np.maximum(a, b) + grow, self.lo, self.hi),
                                  self.n_obstacles)
        for i, near in enumerate(candidates):
            out[i] = self._gap(i, fa, fb)
            near = near[out[i, near] <= reach[near // N]]
            if near.size:
                d = self._segment_distance(i, fa[near], fb[near])
                out[i, near] = d
                if not self._signed[i]:  # clear of the surface: wholly inside (distance 0) or wholly outside
                    if link is None:
                        link = chord_links(a, b)
                    out[i, self.clear_inside(i, a, link, near, d <= 0.0)] = 0.0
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

    def _hits(self, i: int, p0: np.ndarray, p1: np.ndarray, rr: np.ndarray) -> np.ndarray:
        """Whether each segment p0 -> p1 (K, 3) comes within rr (K,) of obstacle i (by its distance function):
        True where a point found is that close or a part shorter than the tolerance stays undecided."""
        tol = self.tolerance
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
        else:  # parts still undecided after MAX_ROUNDS (unreachable in a sane scene): conservatively True
            hit[item] = True
        return hit

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """True where segment j of route p comes within ``radius[p]`` of obstacle i: where an end is that
        close, or where bisection finds a point that close; False where the Lipschitz bound keeps every part
        of the segment farther; True for parts shorter than the tolerance that stay undecided (so at most the
        tolerance beyond the radius)."""
        P, N, _ = a.shape
        fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
        r = np.repeat(np.asarray(radius, dtype=float).reshape(-1), N)
        out = np.zeros((self.n_obstacles, P * N), dtype=bool)
        grow = np.asarray(radius, dtype=float).reshape(-1, 1, 1)
        link = None
        candidates = _by_obstacle(*near_pairs(np.minimum(a, b) - grow, np.maximum(a, b) + grow, self.lo, self.hi),
                                  self.n_obstacles)
        for i, near in enumerate(candidates):
            near = near[self._gap(i, fa[near], fb[near]) <= r[near]]
            if not near.size:
                continue
            hit = self._hits(i, fa[near], fb[near], r[near])
            out[i, near] = hit
            if not self._signed[i]:  # clear of the surface by more than the radius: inside or outside
                if link is None:
                    link = chord_links(a, b)
                out[i, self.clear_inside(i, a, link, near, hit)] = True
        return out.reshape(self.n_obstacles, P, N).transpose(1, 0, 2)


class MeshSurface:
    """Point queries of one closed triangle mesh (vertices (V, 3), faces (F, 3)), vectorized over points.

    - :meth:`distance`: the exact unsigned distance to the surface. trimesh's ``closest_point`` (and
      ``ProximityQuery``, ``signed_distance`` on top of it) took 2.0 s for 20,000 points on the 1,280 faces of
      demo/mesh's torus, most of it in a per-point Python loop over the candidate faces; this is the same
      method without that loop: the faces around the nearest vertex (a k-d tree) bound the distance by d0;
      the faces whose centroid lies within d0 plus the face's radius (a k-d tree of the centroids: a ball
      about the point meets only a cap of the mesh, where the r-tree's box about it, as trimesh queries,
      held every face of a fine sphere for a point far from it), and whose plane is that close, hold the
      nearest one; trimesh's vectorized
      ``triangles.closest_point`` on every (point, candidate) pair, with a per-point minimum, gives the
      distance.
    - :meth:`contains_rays`: trimesh's ray test (``mesh.contains``; embree when embreex is installed).
    - :meth:`contains_winding`: the generalized winding number (the solid angles of the faces seen from the
      point, Van Oosterom and Strackee's formula, summed over all faces, > 1/2 inside), in numpy, independent
      of trimesh's rays; exact for a closed mesh except on the surface itself, but O(faces) a point (1.6 ms a
      point on 1,280 faces against 0.2 ms for the rays): the tests' reference, not a checker's.
    """

    #: The most (point, face) pairs held at once by the winding number and by the candidate pairs.
    PAIRS = 1 << 21

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        import trimesh
        from scipy.spatial import cKDTree

        self.mesh = trimesh.Trimesh(np.asarray(vertices, dtype=float), np.asarray(faces), process=False)
        self.triangles = np.asarray(self.mesh.triangles, dtype=float)
        self._closest = trimesh.triangles.closest_point
        self._vertex_ids = np.flatnonzero(self.mesh.referenced_vertices)
        self._kdtree = cKDTree(self.mesh.vertices[self._vertex_ids])
        self._vertex_faces = np.asarray(self.mesh.vertex_faces)
        self._pad = 1e-9 * (1.0 + float(np.abs(self.mesh.bounds).max()))
        self._centre = self.triangles.mean(axis=1)
        self._normal = np.asarray(self.mesh.face_normals, dtype=float)
        self._radius = np.sqrt(((self.triangles - self._centre[:, None]) ** 2).sum(axis=-1)).max(axis=1)
        self._radius_max = float(self._radius.max(initial=0.0)) + self._pad
        self._centres = cKDTree(self._centre)

    def distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        p = np.column_stack([np.ravel(x), np.ravel(y), np.ravel(z)]).astype(float)
        out = np.empty(len(p))
        step = max(1, self.PAIRS // 64)
        for k in range(0, len(p), step):
            out[k:k + step] = self._distance(p[k:k + step])
        return out.reshape(np.shape(x))

    def _pairs(self, p: np.ndarray, owner: np.ndarray, face: np.ndarray) -> np.ndarray:
        """Squared distances of points p[owner] to faces *face* (trimesh's closest point on each triangle)."""
        close = self._closest(self.triangles[face], p[owner])
        return ((close - p[owner]) ** 2).sum(axis=1)

    def _distance(self, p: np.ndarray) -> np.ndarray:
        if not len(p):
            return np.empty(0)
        n = np.arange(len(p))
        # an upper bound: the distance to the faces around the nearest vertex
        vertex = self._vertex_ids[self._kdtree.query(p)[1]]
        around = self._vertex_faces[vertex]  # (K, w), -1 padded
        owner, slot = np.nonzero(around >= 0)
        upper = np.full(len(p), np.inf)
        np.minimum.at(upper, owner, self._pairs(p, owner, around[owner, slot]))
        reach = np.sqrt(upper) + self._pad
        # the faces that can come that close hold the nearest point: those whose centroid lies within the
        # reach plus the face's radius (a k-d tree of the centroids; a ball, unlike a box, stays a small cap
        # of the mesh when the point is far from it)
        lists = self._centres.query_ball_point(p, reach + self._radius_max)
        counts = np.fromiter(map(len, lists), dtype=np.int64, count=len(p))
        face = np.fromiter(itertools.chain.from_iterable(lists), dtype=np.int64, count=int(counts.sum()))
        owner = np.repeat(n, counts)
        rel = p[owner] - self._centre[face]
        gap = np.sqrt((rel * rel).sum(axis=1)) - self._radius[face]
        # a face is no nearer than its plane either (the sharper bound on a finely meshed curved surface)
        gap = np.maximum(gap, np.abs((rel * self._normal[face]).sum(axis=1)))
        keep = gap <= reach[owner]
        face, owner = face[keep], owner[keep]
        best = upper.copy()
        for lo in range(0, len(face), self.PAIRS):
            np.minimum.at(best, owner[lo:lo + self.PAIRS],
                          self._pairs(p, owner[lo:lo + self.PAIRS], face[lo:lo + self.PAIRS]))
        return np.sqrt(best)

    def contains_rays(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        p = np.column_stack([np.ravel(x), np.ravel(y), np.ravel(z)]).astype(float)
        out = np.asarray(self.mesh.contains(p), dtype=bool) if len(p) else np.zeros(0, dtype=bool)
        return out.reshape(np.shape(x))

    def contains_winding(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        p = np.column_stack([np.ravel(x), np.ravel(y), np.ravel(z)]).astype(float)
        tri = self.triangles
        step = max(1, self.PAIRS // max(len(tri), 1))
        total = np.empty(len(p))
        for k in range(0, len(p), step):
            r = tri[None, :, :, :] - p[k:k + step, None, None, :]  # (K, F, 3, 3): corners seen from the point
            a, b, c = r[:, :, 0], r[:, :, 1], r[:, :, 2]
            la, lb, lc = (np.sqrt((v * v).sum(axis=-1)) for v in (a, b, c))
            det = (a * np.cross(b, c)).sum(axis=-1)
            den = la * lb * lc + (a * b).sum(axis=-1) * lc + (a * c).sum(axis=-1) * lb + (b * c).sum(axis=-1) * la
            total[k:k + step] = np.arctan2(det, den).sum(axis=1)
        return (total > np.pi).reshape(np.shape(x))  # winding number = sum(2 atan2) / 4 pi > 1/2
