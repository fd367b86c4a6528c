"""The manipulator's collision models: spheres in numpy (search) against fcl (reference), meshes through fcl."""

from __future__ import annotations

import fcl
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from curveplan_builtins.manipulator.mesh_verifier import MeshVerifier
from curveplan_builtins.manipulator.moveit_scene import SceneShape, read_request, read_scene
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.manipulator.sphere_model import SphereCollisionModel
from curveplan_builtins.robots import builtin_problems

PROBLEMS = builtin_problems("panda")


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.builtin("panda")


def _pose(quat: list[float], position: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quat).as_matrix()
    T[:3, 3] = position
    return T


def _fcl_object(shape: SceneShape) -> fcl.CollisionObject:
    geom = {"box": lambda s: fcl.Box(*s), "cylinder": lambda s: fcl.Cylinder(*s),
            "sphere": lambda s: fcl.Sphere(*s)}[shape.kind](shape.size)
    return fcl.CollisionObject(geom, fcl.Transform(shape.pose[:3, :3], shape.pose[:3, 3]))


quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4)
positions = st.lists(st.floats(-0.8, 0.8), min_size=3, max_size=3)
sizes = st.lists(st.floats(0.02, 0.5), min_size=3, max_size=3)


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["box", "cylinder", "sphere"]), quat=quats, position=positions, size=sizes,
       seed=st.integers(0, 2**32 - 1))
def test_sphere_distances_match_fcl(panda: RobotModel, kind: str, quat: list[float], position: list[float],
                                    size: list[float], seed: int) -> None:
    assume(np.linalg.norm(quat) > 1e-2)
    dims = {"box": tuple(size), "cylinder": (size[0], size[1]), "sphere": (size[0],)}[kind]
    shape = SceneShape("o", kind, _pose(quat, position), dims)
    model = SphereCollisionModel(panda, [shape])
    q = np.random.default_rng(seed).uniform(panda.lower, panda.upper)
    world, _ = model.sphere_distances(q)
    centers = panda.spheres(q)
    obstacle = _fcl_object(shape)
    for c, r, d in zip(centers, panda.sphere_radius, world):
        ball = fcl.CollisionObject(fcl.Sphere(r), fcl.Transform(c))
        hit = fcl.collide(ball, obstacle, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
        if abs(d) > 1e-6:
            assert hit == (d < 0)
        if d > 1e-6:
            reference = fcl.distance(ball, obstacle, fcl.DistanceRequest(), fcl.DistanceResult())
            assert d == pytest.approx(reference, abs=1e-5)


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.label for p in PROBLEMS])
def test_start_and_goal_are_free_in_both_models(panda: RobotModel, problem) -> None:
    scene, request = read_scene(problem.scene), read_request(problem.request)
    names = panda.kinematics.joint_names
    q = np.stack([request.start_configuration(names), request.goal_configuration(names)])
    assert ((q >= panda.lower) & (q <= panda.upper)).all()
    spheres = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs)
    assert not spheres.in_collision(q).any()
    meshes = MeshVerifier(panda, scene.shapes, tau=1e-4, allowed_pairs=scene.allowed_pairs)
    assert meshes.state_free(q[0]) and meshes.state_free(q[1])


def test_a_box_through_the_arm_collides_in_both_models(panda: RobotModel) -> None:
    q = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])
    elbow = panda.kinematics.link_transforms(q)[panda.kinematics.link_index("panda_link4"), :3, 3]
    wall = SceneShape("wall", "box", _pose([0, 0, 0, 1], list(elbow)), (0.05, 0.05, 0.05))
    assert SphereCollisionModel(panda, [wall]).in_collision(q)
    assert not MeshVerifier(panda, [wall], tau=1e-4).state_free(q)
    # fcl's BVH-vs-box test is solid: an arm wholly inside a huge box collides
    room = SceneShape("room", "box", np.eye(4), (5.0, 5.0, 5.0))
    assert not MeshVerifier(panda, [room], tau=1e-4).state_free(q)
    assert MeshVerifier(panda, [], tau=1e-4).state_free(q)


def test_mesh_obstacles_are_judged_by_their_convex_hull(panda: RobotModel) -> None:
    q = np.zeros(7)
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float) * 0.2
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    tip = panda.end_effector(q)
    mesh = SceneShape("m", "mesh", _pose([0, 0, 0, 1], list(tip + [0.3, -0.1, -0.1])), (), cube, faces)
    box = SceneShape("b", "box", _pose([0, 0, 0, 1], list(tip + [0.4, 0.0, 0.0])), (0.2, 0.2, 0.2))
    d_mesh = SphereCollisionModel(panda, [mesh]).sphere_distances(q)[0]
    d_box = SphereCollisionModel(panda, [box]).sphere_distances(q)[0]
    # the plane bound never exceeds the true distance and is exact where a face is nearest
    assert (d_mesh <= d_box + 1e-9).all() and d_mesh.min() == pytest.approx(d_box.min(), abs=1e-9)


def _segments(panda: RobotModel, seed: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a = rng.uniform(panda.lower, panda.upper, (count, 7))
    return a, np.clip(a + rng.normal(scale=0.3, size=a.shape), panda.lower, panda.upper)


def test_segment_test_is_conservative_and_tight_within_tau(panda: RobotModel) -> None:
    scene = read_scene(PROBLEMS[8].scene)  # cage
    model = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs)
    a, b = _segments(panda, 3, 60)
    tau = 2e-3
    free = model.segment_free(a, b, tau)
    t = np.linspace(0.0, 1.0, 257)[:, None, None]
    dense = model.distance(a + t * (b - a))  # (257, 60)
    assert free.any() and (~free).any()
    assert (dense[:, free] >= 0).all()  # never accepts a colliding segment
    # a rejected segment comes within tau (plus the sampling's motion) of a collision somewhere
    step = panda.sphere_motion_bound(a, b).max(axis=1) / 256
    assert (dense[:, ~free].min(axis=0) < tau + step[~free]).all()


def test_clearance_and_penetration(panda: RobotModel) -> None:
    scene = read_scene(PROBLEMS[6].scene)
    q = np.random.default_rng(5).uniform(panda.lower, panda.upper, (200, 7))
    plain = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs)
    wide = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs, clearance=0.05)
    d = plain.distance(q)
    np.testing.assert_array_equal(wide.in_collision(q), d < 0.05)
    assert ((plain.penetration(q) > 0) == (d < 0)).all()
    assert (wide.penetration(q) >= plain.penetration(q)).all()


def test_mesh_verifier_rejects_a_path_through_an_obstacle(panda: RobotModel) -> None:
    q0 = np.array([-1.2, 0.3, 0, -1.8, 0, 2.0, 0.785])
    q1 = q0.copy()
    q1[0] = 1.2
    mid = panda.end_effector((q0 + q1) / 2)
    post = SceneShape("post", "cylinder", _pose([0, 0, 0, 1], list(mid)), (0.03, 0.3))
    verifier = MeshVerifier(panda, [post], tau=1e-3)
    assert verifier.state_free(q0) and verifier.state_free(q1)
    verdict = verifier.verify(np.stack([q0, q1]))
    assert not verdict.ok and verdict.reason == "scene" and 0 < (verdict.where or 0) < 1
    assert MeshVerifier(panda, [], tau=1e-3).verify(np.stack([q0, q1])).ok


def test_self_pair_gaps_change_no_faster_than_their_bound(panda: RobotModel) -> None:
    """Along 100 random joint-space segments the gap of every self-collision sphere pair, sampled at 33 points,
    changes by at most the pair's bound (only the joints that move one of the two spheres count; a joint moving
    both moves them rigidly), and that bound is tighter than the two spheres' own bounds summed."""
    model = SphereCollisionModel(panda, ())
    rng = np.random.default_rng(4)
    a = rng.uniform(panda.lower, panda.upper, (100, panda.n))
    b = a + rng.uniform(-0.6, 0.6, a.shape)
    s = np.linspace(0.0, 1.0, 33)[:, None, None]
    _, own = model.sphere_distances(a + s * (b - a))  # (33, 100, pairs)
    change = np.abs(own - own[0]).max(axis=0)
    bound = model.segment_pair_bound(a, b)
    assert (change <= bound + 1e-12).all()
    assert (change[bound > 0] / bound[bound > 0]).max() > 0.5  # some pair comes near it: the test can fail
    summed = panda.sphere_motion_bound(a, b)
    looser = summed[:, model.self_pairs[0]] + summed[:, model.self_pairs[1]]
    assert (bound <= looser + 1e-12).all() and bound.sum() < 0.8 * looser.sum()
