"""The collision model of the search: the robot as spheres against the scene's shapes, in numpy.

Signed distances are exact for oriented boxes, cylinders and spheres (the standard closed forms); a mesh is
represented by its convex hull's face planes, whose largest plane distance is a lower bound of the distance to
the hull outside it and exact inside, so a mesh can only be judged too close, never too far (conservative). All
queries take configurations of any leading shape (..., n): a population of routes sampled at T points is one
(P, T, n) call, evaluated in chunks of configurations to bound memory.

The continuous test along a straight joint-space segment uses the robot's motion bound
(:meth:`.RobotModel.sphere_motion_bound`): a signed distance is 1-Lipschitz in the sphere's centre, so a
segment whose endpoint distances sum to at least each sphere's bound is collision-free; otherwise it is split,
down to steps whose bound is below ``tau``, where it is rejected. The test never accepts a colliding segment and
rejects only segments that pass within about ``tau`` of a collision.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .moveit_scene import SceneShape
from .robot import RobotModel

__all__ = ["SphereCollisionModel"]

_CHUNK = 2048  # configurations per numpy pass: (chunk, S, obstacles, 3) temporaries stay a few tens of MB


def _local(points: np.ndarray, inverse: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, S, 3) world points in the frames of B shapes (*inverse* (B, 3, 4), world to shape): the x, y and z
    coordinates, each (N, S, B). One matrix product per coordinate: numpy reduces over a last axis of 3
    slowly, so the shapes' coordinates are kept as separate arrays."""
    return tuple(points @ inverse[:, i, :3].T + inverse[:, i, 3] for i in range(3))


def _box_distance(points: np.ndarray, inverse: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distances of (N, S, 3) points to B oriented boxes: (N, S, B). *half* (B, 3): half extents."""
    qx, qy, qz = (np.abs(c) - half[:, i] for i, c in enumerate(_local(points, inverse)))
    ox, oy, oz = np.maximum(qx, 0.0), np.maximum(qy, 0.0), np.maximum(qz, 0.0)
    return np.sqrt(ox * ox + oy * oy + oz * oz) + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)


def _cylinder_distance(points: np.ndarray, inverse: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Signed distances to C cylinders about their local z axes: *size* (C, 2) holds (radius, half height)."""
    x, y, z = _local(points, inverse)
    dr, dz = np.sqrt(x * x + y * y) - size[:, 0], np.abs(z) - size[:, 1]
    orr, oz = np.maximum(dr, 0.0), np.maximum(dz, 0.0)
    return np.sqrt(orr * orr + oz * oz) + np.minimum(np.maximum(dr, dz), 0.0)


def _hull_planes(shape: SceneShape) -> np.ndarray:
    """The (F, 4) outward face planes (unit normal, offset) of a mesh's convex hull in world coordinates."""
    import trimesh

    assert shape.vertices is not None
    world = shape.vertices @ shape.pose[:3, :3].T + shape.pose[:3, 3]
    hull = trimesh.Trimesh(world, shape.faces, process=False).convex_hull
    normals = np.asarray(hull.face_normals)
    return np.c_[normals, -np.einsum("fi,fi->f", normals, hull.triangles[:, 0])]


class SphereCollisionModel:
    """The robot's spheres against a scene's shapes, plus self-collision, vectorized over configurations.

    :param robot: the robot model (its spheres, motion bound and self-collision link pairs).
    :param shapes: the scene's shapes in the robot's base frame.
    :param allowed_pairs: robot link pairs whose contact is allowed in addition to the SRDF's disabled pairs
        (a planning scene's allowed-collision matrix).
    :param clearance: the distance every sphere must keep from obstacles and other links.
    """

    def __init__(self, robot: RobotModel, shapes: Sequence[SceneShape],
                 allowed_pairs: Iterable[frozenset[str]] = (), clearance: float = 0.0) -> None:
        self.robot = robot
        self.clearance = float(clearance)
        by_kind: dict[str, list[SceneShape]] = {"box": [], "cylinder": [], "sphere": [], "mesh": []}
        for shape in shapes:
            by_kind[shape.kind].append(shape)
        self._box_inverse = np.array([np.linalg.inv(s.pose)[:3] for s in by_kind["box"]]).reshape(-1, 3, 4)
        self._box_half = np.array([s.size for s in by_kind["box"]]).reshape(-1, 3) / 2
        self._cyl_inverse = np.array([np.linalg.inv(s.pose)[:3] for s in by_kind["cylinder"]]).reshape(-1, 3, 4)
        self._cyl_size = np.array([(s.size[0], s.size[1] / 2) for s in by_kind["cylinder"]]).reshape(-1, 2)
        self._ball_center = np.array([s.pose[:3, 3] for s in by_kind["sphere"]]).reshape(-1, 3)
        self._ball_radius = np.array([s.size[0] for s in by_kind["sphere"]])
        self._hulls = [_hull_planes(s) for s in by_kind["mesh"]]
        allowed = {frozenset(p) for p in allowed_pairs}
        names = robot.kinematics.link_names
        pairs = {(a, b) for a, b in robot.self_pairs if frozenset((names[a], names[b])) not in allowed}
        link = robot.sphere_link
        ia, ib = np.triu_indices(len(link), k=1)
        keep = np.array([(link[i], link[j]) in pairs or (link[j], link[i]) in pairs for i, j in zip(ia, ib)],
                        dtype=bool)
        self._self_a, self._self_b = ia[keep], ib[keep]
        #: (S,) how much each sphere has been grown beyond the spherized URDF's radius (:meth:`cover`)
        self.padding = np.zeros(len(robot.sphere_radius))
        self._radius = robot.sphere_radius.copy()
        #: (S,) how far each sphere centre moves at most per radian of joint-space (Euclidean) step, from any
        #: configuration: the 2-norm of its column of ``robot.sphere_reach`` (Cauchy-Schwarz on the motion bound)
        self.sphere_speed = np.linalg.norm(robot.sphere_reach, axis=0)
        self._pair_reach = robot.relative_reach(robot.sphere_reach, self._self_a, self._self_b)
        #: (pairs,) the same for the self-collision sphere pairs: how fast their gap can shrink
        self.pair_speed = np.linalg.norm(self._pair_reach, axis=0)

    @property
    def self_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The sphere index pairs checked for self-collision: two arrays (pairs,)."""
        return self._self_a, self._self_b

    def segment_pair_bound(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """How much each self-collision pair's gap can change along the straight segments q_a -> q_b: (..., n),
        (..., n) -> (..., pairs)."""
        return np.abs(np.asarray(q_b, dtype=float) - q_a) @ self._pair_reach

    def _world_distance(self, centers: np.ndarray, which: np.ndarray | None = None) -> np.ndarray:
        """(N, S, 3) sphere centres -> (N, S) distance of each sphere's surface to the nearest obstacle; with
        *which* (s,) sphere indices, centres (N, s, 3) of those spheres only."""
        d = np.full(centers.shape[:2], np.inf)
        if len(self._box_half):
            d = np.minimum(d, _box_distance(centers, self._box_inverse, self._box_half).min(axis=-1))
        if len(self._cyl_size):
            d = np.minimum(d, _cylinder_distance(centers, self._cyl_inverse, self._cyl_size).min(axis=-1))
        if len(self._ball_radius):
            x, y, z = (centers[..., i, None] - self._ball_center[:, i] for i in range(3))
            gap = np.sqrt(x * x + y * y + z * z) - self._ball_radius
            d = np.minimum(d, gap.min(axis=-1))
        for planes in self._hulls:
            d = np.minimum(d, (centers @ planes[:, :3].T + planes[:, 3]).max(axis=-1))
        return d - (self._radius if which is None else self._radius[which])

    def _self_distance(self, centers: np.ndarray, which: np.ndarray | None = None) -> np.ndarray:
        """(N, S, 3) -> (N, pairs): the gaps between the spheres of the links checked against each other; with
        *which* (p,) pair indices, of those pairs only (N, p)."""
        a, b = (self._self_a, self._self_b) if which is None else (self._self_a[which], self._self_b[which])
        x, y, z = (centers[:, a, i] - centers[:, b, i] for i in range(3))
        gap = np.sqrt(x * x + y * y + z * z)
        return gap - self._radius[a] - self._radius[b]

    def _open_gaps(self, q: np.ndarray, spheres: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`sphere_distances` of configurations (M, n) for the spheres *spheres* (s,) and the pairs *pairs*
        (p,) only (indices): (M, s) and (M, p)."""
        world, own = np.empty((len(q), len(spheres))), np.empty((len(q), len(pairs)))
        for start in range(0, len(q), _CHUNK):
            centers = self.robot.spheres(q[start:start + _CHUNK])
            world[start:start + _CHUNK] = self._world_distance(centers[:, spheres], spheres)
            own[start:start + _CHUNK] = self._self_distance(centers, pairs)
        return world, own

    def cover(self, q: np.ndarray, links: Sequence[int], points: np.ndarray, margin: float) -> np.ndarray:
        """Grow spheres so that each world point ``points[i]`` (m, 3), a point of link ``links[i]``'s collision
        geometry at configuration *q* (n,), lies at least *margin* inside one of that link's spheres: of the
        link's spheres, the one that needs the least growth grows. Used where the independent verification
        found a part of a link's mesh outside its spheres (the spherized URDF does not cover every mesh).

        :returns: (S,) how much each sphere grew.
        """
        centers = self.robot.spheres(np.asarray(q, dtype=float))
        grown = np.zeros(len(self._radius))
        for link, point in zip(links, np.asarray(points, dtype=float).reshape(-1, 3)):
            own = np.flatnonzero(self.robot.sphere_link == link)
            if not len(own):
                continue
            need = np.linalg.norm(centers[own] - point, axis=1) - self._radius[own] + margin
            k = own[int(np.argmin(need))]
            if need.min() > 0.0:
                grown[k] += float(need.min())
                self._radius[k] += float(need.min())
        self.padding += grown
        return grown

    def uncover(self, grown: np.ndarray) -> None:
        """Undo a :meth:`cover` that returned *grown*."""
        self._radius -= grown
        self.padding -= grown

    def sphere_distances(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The signed gaps of every sphere to the scene, (..., S), and of every self-collision sphere pair,
        (..., pairs), for configurations (..., n); negative is overlap. The clearance is not subtracted."""
        q = np.asarray(q, dtype=float)
        flat = q.reshape(-1, self.robot.n)
        world = np.empty((len(flat), len(self.robot.sphere_radius)))
        own = np.empty((len(flat), len(self._self_a)))
        for start in range(0, len(flat), _CHUNK):
            centers = self.robot.spheres(flat[start:start + _CHUNK])
            world[start:start + _CHUNK] = self._world_distance(centers)
            own[start:start + _CHUNK] = self._self_distance(centers)
        return world.reshape(*q.shape[:-1], -1), own.reshape(*q.shape[:-1], -1)

    def distance(self, q: np.ndarray) -> np.ndarray:
        """The smallest signed gap (scene or self) of each configuration: (..., n) -> (...)."""
        world, own = self.sphere_distances(q)
        return np.minimum(world.min(axis=-1), own.min(axis=-1, initial=np.inf))

    def penetration(self, q: np.ndarray) -> np.ndarray:
        """How deep each configuration violates the clearance, summed over spheres and pairs (0 when free):
        (..., n) -> (...), a graded measure for constraint handling."""
        world, own = self.sphere_distances(q)
        c = self.clearance
        return np.maximum(c - world, 0.0).sum(axis=-1) + np.maximum(c - own, 0.0).sum(axis=-1)

    def in_collision(self, q: np.ndarray) -> np.ndarray:
        """Whether each configuration comes closer than the clearance to the scene or to itself: (...) bool."""
        return self.distance(q) < self.clearance

    def segment_free(self, q_a: np.ndarray, q_b: np.ndarray, tau: float = 1e-3,
                     max_depth: int | None = None, margin: np.ndarray | None = None,
                     gaps: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Whether each straight joint-space segment q_a -> q_b keeps the clearance everywhere, (M, n) pairs ->
        (M,) bool; conservative (see the module docstring), rejecting within *tau* (metres) of a collision.

        :param max_depth: also reject a segment not proven free after this many halvings (still conservative;
            it bounds the cost of segments that graze the clearance, at most 2**max_depth pieces each).
        :param margin: a joint-space radius (M,) per segment (radians, Euclidean): every configuration within it
            of the segment must keep the clearance too. A sphere moves at most ``margin * sphere_speed`` that
            far away, so its clearance is raised by that much (and a pair's by both of its spheres').
        :param gaps: the endpoints' :meth:`sphere_distances`, ``(world_a, own_a, world_b, own_b)``, when the
            caller has them (consecutive pieces of a curve share their endpoints).
        """
        q_a, q_b = np.atleast_2d(np.asarray(q_a, dtype=float)), np.atleast_2d(np.asarray(q_b, dtype=float))
        if gaps is None:
            world_a, own_a = self.sphere_distances(q_a)
            world_b, own_b = self.sphere_distances(q_b)
        else:
            world_a, own_a, world_b, own_b = gaps
        if margin is None:
            cw_all = np.full((len(q_a), 1), self.clearance)
            co_all = cw_all
        else:
            extra = np.asarray(margin, dtype=float).reshape(-1, 1)
            cw_all = self.clearance + extra * self.sphere_speed
            co_all = self.clearance + extra * self.pair_speed
        ok: np.ndarray = np.asarray((world_a >= cw_all).all(-1) & (world_b >= cw_all).all(-1)
                                    & (own_a >= co_all).all(-1) & (own_b >= co_all).all(-1))
        # pending segments: (segment id, a, b, the endpoints' distances, the clearances), on the columns (spheres
        # ws, pairs ps) that some pending segment has not proven yet. A sphere or pair proven along a segment is
        # proven along its halves: it counts as infinitely far there, and a column every pending segment has
        # proven is dropped (most of the 690 self-collision pairs are proven at the first level), so the
        # halvings measure and carry only the few spheres and pairs near a collision.
        ids = np.flatnonzero(ok)
        a, b = q_a[ids], q_b[ids]
        wa, wb, oa, ob = world_a[ids], world_b[ids], own_a[ids], own_b[ids]
        cw, co = np.broadcast_to(cw_all, world_a.shape)[ids], np.broadcast_to(co_all, own_a.shape)[ids]
        ws, ps = np.arange(world_a.shape[1]), np.arange(own_a.shape[1])
        reach = self.robot.sphere_reach
        depth = 0
        while len(ids):
            step = np.abs(b - a)
            bound = step @ reach[:, ws]
            safe_world = wa - cw + wb - cw >= bound  # (M, ws)
            safe_self = oa - co + ob - co >= step @ self._pair_reach[:, ps]  # (M, ps)
            done = safe_world.all(-1) & safe_self.all(-1)
            too_fine = ~done & (((step @ reach).max(-1) < tau) | (max_depth is not None and depth >= max_depth))
            depth += 1
            ok[ids[too_fine]] = False
            split = ~done & ~too_fine
            if not split.any():
                break
            sw, so = safe_world[split], safe_self[split]
            open_w, open_o = ~sw.all(0), ~so.all(0)
            ws, ps = ws[open_w], ps[open_o]
            sw, so = sw[:, open_w], so[:, open_o]
            cw, co = cw[split][:, open_w], co[split][:, open_o]
            mid = (a[split] + b[split]) / 2
            wm, om = self._open_gaps(mid, ws, ps)
            keep = (wm >= cw).all(-1) & (om >= co).all(-1)  # the midpoint free
            ok[ids[split][~keep]] = False
            sw, so, cw, co, mid = sw[keep], so[keep], cw[keep], co[keep], mid[keep]
            wm, om = np.where(sw, np.inf, wm[keep]), np.where(so, np.inf, om[keep])
            s_wa, s_wb = (np.where(sw, np.inf, x[split][keep][:, open_w]) for x in (wa, wb))
            s_oa, s_ob = (np.where(so, np.inf, x[split][keep][:, open_o]) for x in (oa, ob))
            # each split segment becomes two halves sharing the midpoint
            s_ids = ids[split][keep]
            ids = np.concatenate([s_ids, s_ids])
            a, b = np.concatenate([a[split][keep], mid]), np.concatenate([mid, b[split][keep]])
            cw, co = np.concatenate([cw, cw]), np.concatenate([co, co])
            wa, wb = np.concatenate([s_wa, wm]), np.concatenate([wm, s_wb])
            oa, ob = np.concatenate([s_oa, om]), np.concatenate([om, s_ob])
            # a segment already rejected through one half need not be refined through the other
            alive = ok[ids]
            ids, a, b, wa, wb, oa, ob = ids[alive], a[alive], b[alive], wa[alive], wb[alive], oa[alive], ob[alive]
            cw, co = cw[alive], co[alive]
        return ok
