"""The independent verification of manipulator routes: the robot's collision meshes through python-fcl.

The search's model is the spherized robot in numpy (:mod:`.sphere_model`); this one uses other geometry (the
URDF's collision meshes as fcl BVH models, built once) and another library, so the two cannot share a mistake.

**Scene collisions, continuously.** Along a joint-space polyline the configurations checked are spaced so that
no point of any link moves more than ``2 * tau`` between neighbours (the robot's motion bound,
:meth:`.RobotModel.point_reach`, from each link's mesh radius); every intermediate pose is then within ``tau`` of
a checked one. The scene's boxes, cylinders and spheres are grown by ``tau`` (a box or cylinder grown on every
side contains the shape's ``tau``-neighbourhood), and fcl's collide between the link meshes and those solids
(solid: a mesh wholly inside a box collides) is a conservative test: it never accepts a route that touches the
scene and rejects only routes passing within about ``tau`` of it. Scene meshes are BVH surfaces and cannot be
grown; they are tested as given (LIBRARY-NOTES.md: a link wholly inside one would not be reported).

**Self-collision** between the link pairs neither the SRDF nor the scene allows: fcl's collide between the
two BVH models at the same poses. This part is discrete: links cannot be grown, and fcl's mesh-to-mesh distance
would cost 26 ms a pose (measured, 21 Panda pairs) against 0.3 ms for collide; a self-contact between two
checked poses penetrates less than ``4 * tau`` (each link moves at most ``2 * tau`` from the nearer one).

fcl objects cannot be pickled: a worker process builds its own verifier.
"""

from __future__ import annotations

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


def _geometry_object(fcl: Any, trimesh: Any, g: CollisionGeometry) -> tuple[Any, float]:
    """An fcl geometry of a robot collision element, and its points' largest distance from the link origin."""
    R, t = g.origin[:3, :3], g.origin[:3, 3]
    if g.kind == "mesh":
        mesh = trimesh.load(g.mesh, force="mesh", process=False)
        vertices = np.asarray(mesh.vertices, dtype=float) * np.asarray(g.scale)
        model = fcl.BVHModel()
        model.beginModel(len(vertices), len(mesh.faces))
        model.addSubModel(vertices, np.asarray(mesh.faces, dtype=np.int32))
        model.endModel()
        return model, float(np.linalg.norm(vertices @ R.T + t, axis=1).max())
    if g.kind == "box":
        return fcl.Box(*g.size), float(np.linalg.norm(t) + np.linalg.norm(g.size) / 2)
    if g.kind == "cylinder":
        return fcl.Cylinder(*g.size), float(np.linalg.norm(t) + np.hypot(g.size[0], g.size[1] / 2))
    return fcl.Sphere(g.size[0]), float(np.linalg.norm(t) + g.size[0])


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
        import trimesh

        self._fcl = fcl
        self.robot = robot
        self.tau = float(tau)
        built = [_geometry_object(fcl, trimesh, g) for g in robot.geometry]
        self._links = np.array([g.link for g in robot.geometry], dtype=int)
        self._origins = np.array([g.origin for g in robot.geometry]).reshape(-1, 4, 4)
        self._objects = [fcl.CollisionObject(geom, fcl.Transform()) for geom, _ in built]
        # (n, G): how far each element's points can move per unit joint step
        self._reach = robot.point_reach(self._links, np.array([r for _, r in built]))
        self._scene = fcl.DynamicAABBTreeCollisionManager()
        self._scene.registerObjects([_scene_object(fcl, s, self.tau) for s in shapes])
        self._scene.setup()
        names = robot.kinematics.link_names
        allowed = {frozenset(p) for p in allowed_pairs}
        pairs = {(a, b) for a, b in robot.self_pairs if frozenset((names[a], names[b])) not in allowed}
        self._self = [(i, j) for i in range(len(self._links)) for j in range(i + 1, len(self._links))
                      if (self._links[i], self._links[j]) in pairs or (self._links[j], self._links[i]) in pairs]

    def _pose(self, q: np.ndarray) -> None:
        T = self.robot.kinematics.link_transforms(q)[self._links] @ self._origins
        for obj, pose in zip(self._objects, T):
            obj.setTransform(self._fcl.Transform(pose[:3, :3].copy(), pose[:3, 3].copy()))

    def _state(self, q: np.ndarray) -> str:
        """'' when pose *q* is clear of the grown scene and of itself, else which of the two it meets."""
        fcl = self._fcl
        self._pose(q)
        for obj in self._objects:
            data = fcl.CollisionData(request=fcl.CollisionRequest())
            self._scene.collide(obj, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return "scene"
        for i, j in self._self:
            a, b = self._objects[i], self._objects[j]
            if fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()):
                return "self"
        return ""

    def verify(self, path: np.ndarray) -> Verification:
        """Check the joint-space polyline *path* (T, n) (its straight segments) as the module describes.

        :returns: the verdict; the check stops at the first offending pose.
        """
        path = np.asarray(path, dtype=float)
        poses = 0
        for k in range(len(path) - 1):
            a, b = path[k], path[k + 1]
            bound = np.abs(b - a) @ self._reach  # (G,) each element's largest motion along the segment
            steps = max(1, int(np.ceil(bound.max() / (2 * self.tau))))
            for s in range(steps + (k == len(path) - 2)):
                reason = self._state(a + (b - a) * (s / steps))
                poses += 1
                if reason:
                    return Verification(False, poses, k + s / steps, reason)
        if len(path) == 1:
            reason = self._state(path[0])
            return Verification(not reason, 1, 0.0 if reason else None, reason)
        return Verification(True, poses)

    def state_free(self, q: np.ndarray) -> bool:
        """Whether the single pose *q* is clear of the grown scene and of itself."""
        return not self._state(np.asarray(q, dtype=float))
