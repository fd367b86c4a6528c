"""The independent verification of manipulator routes: the robot's collision meshes through python-fcl.

The search's model is the spherized robot in numpy (:mod:`.sphere_model`); this one uses other geometry (the
URDF's collision meshes as fcl BVH models, built once) and another library, so the two cannot share a mistake.

**Scene collisions, continuously.** Along a joint-space polyline the configurations checked are spaced so that
no point of any link moves more than ``2 * tau`` between neighbours (the robot's motion bound,
:meth:`.RobotModel.point_reach`, from each link's mesh radius); every intermediate pose is then within ``tau`` of
a checked one; each element is checked at the poses it needs (its own motion between two of them at most
``2 * tau``: the links near the base at fewer poses), and against the shapes whose world box its bounding ball
meets and, for a box, cylinder or sphere, whose grown solid it meets in the solid's frame (a broad phase in
numpy for all poses at once). The scene's boxes, cylinders and spheres are grown by
``tau`` (a box or cylinder grown on every side contains the shape's ``tau``-neighbourhood), and fcl's collide
between the link meshes and those solids (solid: a mesh wholly inside a box collides) is a conservative test: it
never accepts a route that touches the scene and rejects only routes passing within about ``tau`` of it. Scene
meshes are BVH surfaces and cannot be grown; they are tested as given (LIBRARY-NOTES.md: a link wholly inside
one would not be reported).

**Self-collision, continuously**, between the link pairs neither the SRDF nor the scene allows: the two BVH
models' distance (fcl) at some of the poses, chosen by conservative advancement. Along the poses a pair's
distance changes by at most its relative motion bound (:meth:`.RobotModel.relative_reach`: the joints that move
both links leave their distance unchanged); a distance d at one pose proves the pair apart at every pose and
between poses until that bound has used up d (less ``tau / 4``), and two neighbouring poses whose distances
(less ``tau / 4`` each) sum to at least the bound between them prove the stretch between them. A pair whose
distance cannot be proven above ``tau / 4`` all along is rejected. The exact distance (fcl, about 0.2 ms a
pair) is asked only where a cheaper lower bound does not advance far: the distance between the two meshes'
bounding balls, for all poses and pairs at once in numpy.

The poses' transforms are computed for the whole polyline at once (:meth:`.Kinematics.link_transforms` on
all poses); only the fcl calls are made one pose at a time.

fcl objects cannot be pickled: a worker process builds its own verifier.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .moveit_scene import SceneShape
from .robot import CollisionGeometry, RobotModel

__all__ = ["MeshVerifier", "Verification"]


@dataclass(frozen=True)
class Verification:
    """The verdict on a route: ``ok`` (collision-free by the conservative test), the number of poses checked,
    and the first offending pose (``where``: fraction of the polyline's vertex index) when not ok."""

    ok: bool
    poses: int
    where: float | None = None
    reason: str = ""


@functools.lru_cache(maxsize=64)
def _mesh_arrays(path: str, scale: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """A collision mesh file's vertices (scaled) and faces, read once per process (trimesh): a run's verifier
    is built for each run, the robot's meshes stay the same (as the robot model is read once)."""
    import trimesh

    mesh: Any = trimesh.load(path, force="mesh", process=False)
    vertices = np.asarray(mesh.vertices, dtype=float) * np.asarray(scale)
    vertices.flags.writeable = False
    faces = np.asarray(mesh.faces, dtype=np.int32)
    faces.flags.writeable = False
    return vertices, faces


def _geometry_object(fcl: Any, g: CollisionGeometry) -> tuple[Any, float, np.ndarray, float]:
    """An fcl geometry of a robot collision element, its points' largest distance from the link origin, and a
    ball containing it (centre in the element's frame, radius)."""
    t = g.origin[:3, 3]
    if g.kind == "mesh":
        assert g.mesh is not None
        vertices, faces = _mesh_arrays(g.mesh, tuple(g.scale))
        model = fcl.BVHModel()
        model.beginModel(len(vertices), len(faces))
        model.addSubModel(vertices, faces)
        model.endModel()
        center = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
        radius = float(np.linalg.norm(vertices - center, axis=1).max())
        return model, float(np.linalg.norm(vertices @ g.origin[:3, :3].T + t, axis=1).max()), center, radius
    if g.kind == "box":
        half = float(np.linalg.norm(g.size) / 2)
        return fcl.Box(*g.size), float(np.linalg.norm(t)) + half, np.zeros(3), half
    if g.kind == "cylinder":
        half = float(np.hypot(g.size[0], g.size[1] / 2))
        return fcl.Cylinder(*g.size), float(np.linalg.norm(t)) + half, np.zeros(3), half
    return fcl.Sphere(g.size[0]), float(np.linalg.norm(t) + g.size[0]), np.zeros(3), float(g.size[0])


def _scene_box(shape: SceneShape, grow: float) -> np.ndarray:
    """The world axis-aligned box (2, 3) containing a scene shape grown by *grow* (a broad phase)."""
    if shape.kind == "mesh":
        assert shape.vertices is not None
        points = np.asarray(shape.vertices, dtype=float)
    else:
        if shape.kind == "box":
            half = np.asarray(shape.size, dtype=float) / 2 + grow
        elif shape.kind == "cylinder":
            half = np.array([shape.size[0] + grow, shape.size[0] + grow, shape.size[1] / 2 + grow])
        else:
            half = np.full(3, shape.size[0] + grow)
        points = np.array(np.meshgrid(*[(-h, h) for h in half])).reshape(3, -1).T
    world = points @ shape.pose[:3, :3].T + shape.pose[:3, 3]
    return np.stack([world.min(axis=0), world.max(axis=0)])


def _grown_extent(shape: SceneShape, grow: float) -> np.ndarray:
    """A box, cylinder or sphere shape grown by *grow* as :func:`_scene_object` builds it: half extents (3,),
    (radius, half length) or (radius,)."""
    if shape.kind == "box":
        return np.asarray(shape.size, dtype=float) / 2 + grow
    if shape.kind == "cylinder":
        return np.array([shape.size[0] + grow, shape.size[1] / 2 + grow])
    return np.array([shape.size[0] + grow])


def _scene_object(fcl: Any, shape: SceneShape, grow: float) -> Any:
    if shape.kind == "box":
        geom = fcl.Box(*(np.asarray(shape.size) + 2 * grow))
    elif shape.kind == "cylinder":
        geom = fcl.Cylinder(shape.size[0] + grow, shape.size[1] + 2 * grow)
    elif shape.kind == "sphere":
        geom = fcl.Sphere(shape.size[0] + grow)
    else:
        assert shape.vertices is not None and shape.faces is not None
        geom = fcl.BVHModel()
        geom.beginModel(len(shape.vertices), len(shape.faces))
        geom.addSubModel(np.asarray(shape.vertices, dtype=float), np.asarray(shape.faces, dtype=np.int32))
        geom.endModel()
    return fcl.CollisionObject(geom, fcl.Transform(shape.pose[:3, :3].copy(), shape.pose[:3, 3].copy()))


class MeshVerifier:
    """Checks joint-space routes of *robot* against *shapes* with fcl and the robot's collision meshes.

    :param tau: the verification tolerance (metres): the scene is grown by it and poses are checked densely
        enough that no link moves more than ``2 * tau`` between neighbours.
    :param allowed_pairs: robot link pairs allowed to touch besides the SRDF's disabled pairs.
    """

    def __init__(self, robot: RobotModel, shapes: Sequence[SceneShape], tau: float = 2e-3,
                 allowed_pairs: Iterable[frozenset[str]] = ()) -> None:
        import fcl

        self._fcl = fcl
        self.robot = robot
        self.tau = float(tau)
        built = [_geometry_object(fcl, g) for g in robot.geometry]
        self._links = np.array([g.link for g in robot.geometry], dtype=int)
        self._origins = np.array([g.origin for g in robot.geometry]).reshape(-1, 4, 4)
        self._objects = [fcl.CollisionObject(geom, fcl.Transform()) for geom, *_ in built]
        # (n, G): how far each element's points can move per unit joint step
        self._reach = robot.point_reach(self._links, np.array([b[1] for b in built]))
        self._ball_center = np.array([np.r_[b[2], 1.0] for b in built]).reshape(-1, 4)
        self._ball_radius = np.array([b[3] for b in built])
        # the grown scene's shapes, and the world boxes containing them: an element whose bounding ball misses a
        # shape's box is not tested against that shape (one numpy test for all poses, elements and shapes)
        self._scene = [_scene_object(fcl, s, self.tau) for s in shapes]
        boxes = np.array([_scene_box(s, self.tau) for s in shapes]).reshape(-1, 2, 3)
        self._scene_lo, self._scene_hi = boxes[:, 0], boxes[:, 1]
        #: each grown solid in its own frame for the broad phase: (shape index, world to shape (3, 4), kind,
        #: half extents (box), or (radius, half length) (cylinder), or (radius,) (sphere)); meshes keep the box
        self._solids = [(j, np.linalg.inv(sh.pose)[:3], sh.kind, _grown_extent(sh, self.tau))
                        for j, sh in enumerate(shapes) if sh.kind != "mesh"]
        names = robot.kinematics.link_names
        allowed = {frozenset(p) for p in allowed_pairs}
        pairs = {(a, b) for a, b in robot.self_pairs if frozenset((names[a], names[b])) not in allowed}
        self._self = [(i, j) for i in range(len(self._links)) for j in range(i + 1, len(self._links))
                      if (self._links[i], self._links[j]) in pairs or (self._links[j], self._links[i]) in pairs]
        a, b = (np.array([p[k] for p in self._self], dtype=int) for k in (0, 1))
        self._self_a, self._self_b = a, b
        #: (n, pairs): how fast each self pair's distance can change per unit joint step
        self._pair_reach = robot.relative_reach(self._reach, a, b)
        #: the self pairs' distance that continuous self-collision proves everywhere (metres)
        self.self_margin = self.tau / 4

    @property
    def self_pairs(self) -> list[tuple[int, int]]:
        """The pairs of collision elements (indices into ``robot.geometry``) checked for self-collision."""
        return list(self._self)

    def _poses(self, q: np.ndarray) -> np.ndarray:
        """The elements' world poses (K, G, 4, 4) at configurations (K, n)."""
        return self.robot.kinematics.link_transforms(np.atleast_2d(q))[:, self._links] @ self._origins

    def _place(self, poses: np.ndarray, elements: Any = None) -> None:
        """Move the fcl objects (all, or those indexed by *elements*) to *poses* (G, 4, 4)."""
        for g in range(len(self._objects)) if elements is None else elements:
            pose = poses[g]
            self._objects[g].setTransform(self._fcl.Transform(pose[:3, :3].copy(), pose[:3, 3].copy()))

    def _state(self, q: np.ndarray) -> str:
        """'' when pose *q* is clear of the grown scene and of itself, else which of the two it meets."""
        fcl = self._fcl
        poses = self._poses(q)
        self._place(poses[0])
        if self._scene_hit(self._near(self._ball_centers(poses))[0], range(len(self._objects))):
            return "scene"
        for i, j in self._self:
            a, b = self._objects[i], self._objects[j]
            if fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()):
                return "self"
        return ""

    def _scene_schedule(self, q: np.ndarray) -> np.ndarray:
        """(K, G) bool: the poses at which each element is checked against the scene, so that it moves at most
        ``2 * tau`` between two of them (an element near the base moves slowly, and is checked at fewer poses
        than the hand, which sets the spacing of *q*). Each element's first and last poses are checked.

        Greedy, for all elements at once: from a checked pose, the next one is the last within ``2 * tau`` of
        the element's motion (at least the next pose). The elements' cumulative motions are laid end to end in
        one increasing array (element g's offset by g times more than any of them moves), so that one
        ``searchsorted`` answers every element's step; a loop over elements and their poses cost a
        verification about as much as fcl's tests."""
        K, G = len(q), len(self._objects)
        due = np.zeros((K, G), dtype=bool)
        due[0], due[-1] = True, True
        if K < 3:
            return due | True
        motion = np.zeros((K, G))
        np.cumsum(np.abs(np.diff(q, axis=0)) @ self._reach, axis=0, out=motion[1:])
        span = float(motion[-1].max()) + 4 * self.tau + 1.0
        flat = (motion + np.arange(G) * span).T.ravel()  # (G * K,) increasing: element g at g * K ...
        base = np.arange(G) * K
        k, g = np.zeros(G, dtype=int), np.arange(G)
        while len(g):
            # the last pose of element g's own stretch within 2 tau (element g + 1's stretch starts above)
            reach = np.searchsorted(flat, flat[base[g] + k] + 2 * self.tau, side="right") - 1 - base[g]
            k = np.maximum(k + 1, reach)
            due[k, g] = True
            going = k < K - 1
            k, g = k[going], g[going]
        return due

    def _ball_centers(self, poses: np.ndarray) -> np.ndarray:
        """The world centres (K, G, 3) of the elements' bounding balls at *poses* (K, G, 4, 4)."""
        return np.einsum("kgij,gj->kgi", poses[:, :, :3, :], self._ball_center)

    def _near(self, centers: np.ndarray) -> np.ndarray:
        """(K, G, shapes) bool: whether each element's bounding ball (world centres (K, G, 3)) meets a shape's
        world box and, for a box, cylinder or sphere, the grown solid itself (the ball's centre within its
        radius of the solid's nearest point, in the solid's frame); only those pairs can collide. The solid's
        own test lets through an eighth to four fifths of the pairs the world box does on planned paths of
        four scenes (8.6x fewer fcl tests on box/0002's, whose shapes are turned)."""
        gap = np.maximum(self._scene_lo - centers[..., None, :], 0.0) + np.maximum(
            centers[..., None, :] - self._scene_hi, 0.0)
        radius = self._ball_radius[:, None]
        near = np.einsum("kgsi,kgsi->kgs", gap, gap) <= radius ** 2
        for j, to_shape, kind, extent in self._solids:
            local = centers @ to_shape[:, :3].T + to_shape[:, 3]
            if kind == "box":
                outside = local - np.clip(local, -extent, extent)
            elif kind == "cylinder":
                axial = np.hypot(local[..., 0], local[..., 1])
                outside = np.stack([np.maximum(axial - extent[0], 0.0),
                                    np.maximum(np.abs(local[..., 2]) - extent[1], 0.0)], axis=-1)
            else:
                outside = np.maximum(np.linalg.norm(local, axis=-1) - extent[0], 0.0)[..., None]
            near[..., j] &= np.einsum("kgi,kgi->kg", outside, outside) <= radius[:, 0] ** 2
        return near

    def _scene_hit(self, near: np.ndarray, elements: Any) -> bool:
        """Whether an element among *elements*, where it is placed now, meets the grown scene; *near* (G,
        shapes) says which pairs the broad phase lets through."""
        fcl = self._fcl
        request = fcl.CollisionRequest()
        for g in elements:
            for s in np.flatnonzero(near[g]):
                if fcl.collide(self._objects[g], self._scene[s], request, fcl.CollisionResult()):
                    return True
        return False

    def _self_failure(self, poses: np.ndarray, q: np.ndarray) -> int | None:
        """The index of the first pose (K,) from which some self pair is not proven apart (module docstring:
        conservative advancement on the pairs' distances), or None; *poses* (K, G, 4, 4) at *q* (K, n)."""
        K, pairs = len(q), len(self._self)
        if not pairs:
            return None
        fcl, eps = self._fcl, self.self_margin
        centers = self._ball_centers(poses)
        a, b = self._self_a, self._self_b
        ball = (np.linalg.norm(centers[:, a] - centers[:, b], axis=-1) - self._ball_radius[a] - self._ball_radius[b])
        motion = np.zeros((K, pairs))
        if K > 1:
            np.cumsum(np.abs(np.diff(q, axis=0)) @ self._pair_reach, axis=0, out=motion[1:])
        ahead = motion[np.minimum(np.arange(K) + 8, K - 1)] - motion  # the bound over the next 8 poses
        first: int | None = None

        def distance(k: int, p: int) -> float:
            if ball[k, p] - eps >= ahead[k, p]:  # the balls alone prove 8 poses: no exact distance needed
                return float(ball[k, p])
            i, j = self._self[p]
            self._place(poses[k], (i, j))
            d = fcl.distance(self._objects[i], self._objects[j], fcl.DistanceRequest(), fcl.DistanceResult())
            return max(float(d), float(ball[k, p]))

        for p in range(pairs):
            m = motion[:, p]
            k, d = 0, distance(0, p)
            while first is None or k < first:
                if d <= eps:
                    first = k if first is None else min(first, k)
                    break
                reach = int(np.searchsorted(m, m[k] + d - eps, side="right")) - 1
                if reach >= K - 1:
                    break
                if reach > k:
                    k, d = reach, distance(reach, p)
                    continue
                d_next = distance(k + 1, p)
                if (d - eps) + (d_next - eps) < m[k + 1] - m[k]:
                    first = k if first is None else min(first, k)
                    break
                k, d = k + 1, d_next
        return first

    def verify(self, path: np.ndarray) -> Verification:
        """Check the joint-space polyline *path* (T, n) (its straight segments) as the module describes.

        :returns: the verdict; the check stops at the first offending pose.
        """
        path = np.asarray(path, dtype=float)
        if len(path) == 1:
            q, where = path, np.zeros(1)
        else:
            bound = np.abs(np.diff(path, axis=0)) @ self._reach  # (T-1, G) each element's largest motion
            steps = np.maximum(1, np.ceil(bound.max(axis=1) / (2 * self.tau)).astype(int))
            where = np.concatenate([k + np.arange(s) / s for k, s in enumerate(steps)] + [[len(path) - 1.0]])
            seg = np.minimum(where.astype(int), len(path) - 2)
            q = path[seg] + (path[seg + 1] - path[seg]) * (where - seg)[:, None]
        poses = self._poses(q)
        self_at = self._self_failure(poses, q)
        end = len(q) if self_at is None else self_at + 1
        near = self._near(self._ball_centers(poses[:end]))
        due = self._scene_schedule(q[:end])
        # every (pose, element, shape) test at once, in the order of poses, then elements, then shapes
        fcl, request, placed = self._fcl, self._fcl.CollisionRequest(), [-1] * len(self._objects)
        for k, g, s in zip(*(i.tolist() for i in np.nonzero(near & due[..., None]))):
            if placed[g] != k:
                self._place(poses[k], (g,))
                placed[g] = k
            if fcl.collide(self._objects[g], self._scene[s], request, fcl.CollisionResult()):
                return Verification(False, k + 1, float(where[k]), "scene")
        if self_at is not None:
            return Verification(False, self_at + 1, float(where[self_at]), "self")
        return Verification(True, len(q))

    def witnesses(self, q: np.ndarray) -> tuple[list[int], np.ndarray]:
        """Where the meshes at configuration *q* (n,) meet the grown scene or come within ``4 * tau`` of each
        other: the robot link of each point and the world points (m, 3), from fcl's contacts (scene, touching
        self pairs) and nearest points (close self pairs). Used to grow a search model's spheres where the
        verification found them short of the meshes."""
        fcl = self._fcl
        poses = self._poses(np.asarray(q, dtype=float))
        self._place(poses[0])
        links: list[int] = []
        points: list[np.ndarray] = []
        request = fcl.CollisionRequest(num_max_contacts=16, enable_contact=True)
        near = self._near(self._ball_centers(poses))[0]
        for g, obj in enumerate(self._objects):
            for s in np.flatnonzero(near[g]):
                result = fcl.CollisionResult()
                if fcl.collide(obj, self._scene[s], request, result):
                    links += [int(self._links[g])] * len(result.contacts)
                    points += [np.asarray(c.pos, dtype=float) for c in result.contacts]
        for i, j in self._self:
            result = fcl.CollisionResult()
            if fcl.collide(self._objects[i], self._objects[j], request, result):
                for c in result.contacts:
                    links += [int(self._links[i]), int(self._links[j])]
                    points += [np.asarray(c.pos, dtype=float)] * 2
                continue
            found = fcl.DistanceResult()
            d = fcl.distance(self._objects[i], self._objects[j], fcl.DistanceRequest(enable_nearest_points=True),
                             found)
            if d < 4 * self.tau:
                links += [int(self._links[i]), int(self._links[j])]
                points += [np.asarray(p, dtype=float) for p in found.nearest_points]
        return links, np.array(points).reshape(-1, 3)

    def state_free(self, q: np.ndarray) -> bool:
        """Whether the single pose *q* is clear of the grown scene and of itself."""
        return not self._state(np.asarray(q, dtype=float))
