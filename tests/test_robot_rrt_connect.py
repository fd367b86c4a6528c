"""The batched RRT-Connect warm start and shortcutting, on shipped MotionBenchMaker problems, verified by fcl."""

from __future__ import annotations

import numpy as np
import pytest

from curveplan_builtins.manipulator.mesh_verifier import MeshVerifier
from curveplan_builtins.manipulator.moveit_scene import SceneShape, read_request, read_scene
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.manipulator.rrt_connect import joint_path_length, rrt_connect, shortcut
from curveplan_builtins.manipulator.sphere_model import SphereCollisionModel
from curveplan_builtins.robots import builtin_problems

PROBLEMS = {p.label: p for p in builtin_problems("panda")}
CLEARANCE, TAU = 0.005, 0.002


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.builtin("panda")


@pytest.mark.parametrize("label", ["box/0001", "table_pick/0002"])
def test_finds_a_path_the_mesh_verifier_accepts(panda: RobotModel, label: str) -> None:
    problem = PROBLEMS[label]
    scene, request = read_scene(problem.scene), read_request(problem.request)
    names = panda.kinematics.joint_names
    start, goal = request.start_configuration(names), request.goal_configuration(names)
    model = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs, clearance=CLEARANCE)
    assert not model.segment_free(start[None], goal[None])[0]  # the straight line is blocked
    rng = np.random.default_rng(7)
    found = rrt_connect(model, start, goal, rng, max_rounds=400)
    assert found.success and found.path is not None
    np.testing.assert_array_equal(found.path[0], start)
    np.testing.assert_array_equal(found.path[-1], goal)
    assert model.segment_free(found.path[:-1], found.path[1:]).all()
    short = shortcut(found.path, model, rng, rounds=10)
    greedy = shortcut(found.path, model, np.random.default_rng(0), rounds=0)
    np.testing.assert_array_equal(shortcut(found.path, model, np.random.default_rng(0), deadline=0.0), greedy)
    assert joint_path_length(short) <= joint_path_length(found.path) + 1e-12
    assert (short[0] == start).all() and (short[-1] == goal).all()
    verifier = MeshVerifier(panda, scene.shapes, tau=TAU, allowed_pairs=scene.allowed_pairs)
    assert verifier.verify(found.path).ok
    assert verifier.verify(short).ok


def test_same_seed_same_path(panda: RobotModel) -> None:
    problem = PROBLEMS["box/0002"]
    scene, request = read_scene(problem.scene), read_request(problem.request)
    names = panda.kinematics.joint_names
    model = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs, clearance=CLEARANCE)
    args = (model, request.start_configuration(names), request.goal_configuration(names))
    a = rrt_connect(*args, np.random.default_rng(3), max_rounds=300)
    b = rrt_connect(*args, np.random.default_rng(3), max_rounds=300)
    assert a.path is not None and b.path is not None
    np.testing.assert_array_equal(a.path, b.path)


def test_free_line_is_returned_directly_and_blocked_ends_fail(panda: RobotModel) -> None:
    model = SphereCollisionModel(panda, [])
    start = np.array([0, -0.785, 0, -2.356, 0, 1.571, 0.785])  # the SRDF's "ready" state
    goal = start + 0.05
    found = rrt_connect(model, start, goal, np.random.default_rng(0))
    assert found.path is not None and len(found.path) == 2 and found.rounds == 0
    assert joint_path_length(found.path) == pytest.approx(np.sqrt(7) * 0.05)
    tip = panda.end_effector(goal)
    block = SceneShape("b", "box", np.block([[np.eye(3), tip[:, None]], [np.zeros(3), 1.0]]), (0.2, 0.2, 0.2))
    blocked = SphereCollisionModel(panda, [block])
    assert not rrt_connect(blocked, start, goal, np.random.default_rng(0)).success
