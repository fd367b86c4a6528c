"""The mesh verifier's verdicts against a dense brute-force fcl check of the same meshes.

The verifier checks each link only at the poses it needs and against the shapes its bounding ball comes near,
and proves self pairs apart by conservative advancement on their distances; the reference here poses every
link at every point of a dense grid along each segment and asks fcl about every link and every pair.
"""

from __future__ import annotations

import fcl
import numpy as np
import pytest
import trimesh

from curveplan_builtins.manipulator.mesh_verifier import MeshVerifier
from curveplan_builtins.manipulator.moveit_scene import read_request, read_scene
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.robots import builtin_problems

TAU = 2e-3


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.builtin("panda")


class _BruteForce:
    """Every collision mesh as an fcl BVH, every pose checked against every scene shape (ungrown) and every
    self pair the verifier checks, with fcl's distance."""

    def __init__(self, robot: RobotModel, shapes, pairs: list[tuple[int, int]]) -> None:
        self.robot = robot
        self.objects, self.origins, self.links = [], [], []
        for g in robot.geometry:
            mesh = trimesh.load(g.mesh, force="mesh", process=False)
            bvh = fcl.BVHModel()
            bvh.beginModel(len(mesh.vertices), len(mesh.faces))
            bvh.addSubModel(np.asarray(mesh.vertices, dtype=float) * g.scale, np.asarray(mesh.faces, dtype=np.int32))
            bvh.endModel()
            self.objects.append(fcl.CollisionObject(bvh, fcl.Transform()))
            self.origins.append(g.origin)
            self.links.append(g.link)
        self.scene = []
        for s in shapes:
            geom = {"box": lambda z: fcl.Box(*z), "cylinder": lambda z: fcl.Cylinder(*z),
                    "sphere": lambda z: fcl.Sphere(*z)}[s.kind](s.size)
            self.scene.append(fcl.CollisionObject(geom, fcl.Transform(s.pose[:3, :3], s.pose[:3, 3])))
        self.pairs = pairs

    def _place(self, q: np.ndarray) -> None:
        T = self.robot.kinematics.link_transforms(q)
        for obj, link, origin in zip(self.objects, self.links, self.origins):
            pose = T[link] @ origin
            obj.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))

    def touches(self, q: np.ndarray) -> bool:
        """Whether a link meets the scene or another link at configuration q (fcl collide)."""
        self._place(q)
        return any(fcl.collide(o, s, fcl.CollisionRequest(), fcl.CollisionResult())
                   for o in self.objects for s in self.scene) or any(
            fcl.collide(self.objects[i], self.objects[j], fcl.CollisionRequest(), fcl.CollisionResult())
            for i, j in self.pairs)

    def gap(self, q: np.ndarray, reason: str) -> float:
        """The smallest distance of a link to the scene (reason "scene") or of a self pair ("self") at q."""
        self._place(q)
        pairs = ([(o, s) for o in self.objects for s in self.scene] if reason == "scene"
                 else [(self.objects[i], self.objects[j]) for i, j in self.pairs])
        return min(fcl.distance(a, b, fcl.DistanceRequest(), fcl.DistanceResult()) for a, b in pairs)


def test_verdicts_agree_with_a_dense_brute_force_check(panda: RobotModel) -> None:
    """On 14 segments from a cage problem's goal (wrist motions that fold the hand back onto link 5, and
    larger ones through the cage): a segment the verifier passes keeps every mesh clear of the scene and of
    the other links at every one of 50 poses; one it rejects comes within a few tau of the scene or of itself
    there (it is tight). Both kinds of verdict, and both reasons, occur, so the test can fail."""
    problem = next(p for p in builtin_problems("panda") if p.label == "cage/0002")
    scene, request = read_scene(problem.scene), read_request(problem.request)
    names = panda.kinematics.joint_names
    goal = request.goal_configuration(names)
    verifier = MeshVerifier(panda, scene.shapes, tau=TAU, allowed_pairs=scene.allowed_pairs)
    reference = _BruteForce(panda, scene.shapes, verifier.self_pairs)
    rng = np.random.default_rng(3)
    reasons = set()
    for k in range(14):
        step = np.zeros(panda.n)
        if k % 2:
            step[4:] = rng.uniform(-2.5, 2.5, 3)  # the wrist
        else:
            step = rng.uniform(-0.6, 0.6, panda.n)
        end = np.clip(goal + step, panda.lower, panda.upper)
        verdict = verifier.verify(np.stack([goal, end]))
        poses = goal + np.linspace(0.0, 1.0, 50)[:, None] * (end - goal)
        if verdict.ok:
            assert not any(reference.touches(q) for q in poses)
            reasons.add("ok")
        else:
            reasons.add(verdict.reason)
            near = poses[max(0, int(verdict.where * 49) - 3):int(verdict.where * 49) + 4]  # where it failed
            assert min(reference.gap(q, verdict.reason) for q in near) < 4 * TAU
    assert reasons == {"ok", "scene", "self"}


def _greedy_schedule(motion: np.ndarray, tau: float) -> np.ndarray:
    """The schedule one element at a time: from a checked pose, the last pose within 2 tau of its motion."""
    K, G = motion.shape
    due = np.zeros((K, G), dtype=bool)
    due[0], due[-1] = True, True
    for g in range(G):
        k, m = 0, motion[:, g]
        while k < K - 1:
            k = max(k + 1, int(np.searchsorted(m, m[k] + 2 * tau, side="right")) - 1)
            due[k, g] = True
    return due


def test_the_scene_schedule_is_the_greedy_one_element_at_a_time(panda: RobotModel) -> None:
    """The schedule computed for all elements at once equals the greedy schedule computed for each element
    alone, and between two of an element's checked poses it moves at most 2 tau (or they are neighbours)."""
    problem = next(p for p in builtin_problems("panda") if p.label == "box/0001")
    scene = read_scene(problem.scene)
    verifier = MeshVerifier(panda, scene.shapes, tau=TAU)
    rng = np.random.default_rng(5)
    for K in (3, 40, 300):
        q = np.cumsum(rng.normal(0.0, rng.uniform(1e-4, 2e-2), (K, panda.n)), axis=0)
        motion = np.zeros((K, len(panda.geometry)))
        np.cumsum(np.abs(np.diff(q, axis=0)) @ verifier._reach, axis=0, out=motion[1:])
        due = verifier._scene_schedule(q)
        assert np.array_equal(due, _greedy_schedule(motion, TAU))
        for g in range(due.shape[1]):
            k = np.flatnonzero(due[:, g])
            gap = np.diff(motion[k, g])
            assert ((gap <= 2 * TAU + 1e-12) | (np.diff(k) == 1)).all()
        assert due[:, 0].sum() < due[:, -1].sum() or K == 3  # the base link is checked at fewer poses
