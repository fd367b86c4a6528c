"""MoveIt planning scenes and motion plan requests: the 14 shipped MotionBenchMaker problems and broken copies."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from curveplan.errors import ConfigError
from curveplan_builtins.manipulator.moveit_scene import quaternion_matrix, read_request, read_scene
from curveplan_builtins.robots import builtin_problems

PROBLEMS = builtin_problems("panda")
JOINTS = [f"panda_joint{i}" for i in range(1, 8)]


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.label for p in PROBLEMS])
def test_shipped_problems_read(problem) -> None:
    scene, request = read_scene(problem.scene), read_request(problem.request)
    raw = yaml.safe_load(problem.scene.read_text())["world"]["collision_objects"]
    assert len(scene.shapes) == sum(len(o["primitives"]) for o in raw) > 0
    assert {s.kind for s in scene.shapes} <= {"box", "cylinder"}
    first = raw[0]["primitives"][0]
    shape = scene.shapes[0]
    expected = first["dimensions"][::-1] if first["type"] == "cylinder" else first["dimensions"]
    assert shape.size == tuple(expected)
    np.testing.assert_allclose(shape.pose[:3, 3], raw[0]["primitive_poses"][0]["position"])
    np.testing.assert_allclose(shape.pose[:3, :3],
                               Rotation.from_quat(raw[0]["primitive_poses"][0]["orientation"]).as_matrix(), atol=1e-12)
    assert request.group == "panda_arm"
    assert request.start_configuration(JOINTS).shape == request.goal_configuration(JOINTS).shape == (7,)
    assert frozenset(("panda_hand", "panda_leftfinger")) in scene.allowed_pairs
    assert frozenset(("panda_link0", "panda_hand")) not in scene.allowed_pairs


@settings(max_examples=50, deadline=None)
@given(q=st.lists(st.floats(-1, 1), min_size=4, max_size=4))
def test_quaternion_matrix_matches_scipy(q: list[float]) -> None:
    assume(np.linalg.norm(q) > 1e-3)
    np.testing.assert_allclose(quaternion_matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


def test_mapping_poses_object_pose_sphere_and_mesh(tmp_path: Path) -> None:
    doc = {"world": {"collision_objects": [{
        "id": "thing",
        "pose": {"position": {"x": 1, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
        "primitives": [{"type": 2, "dimensions": [0.5]}],
        "primitive_poses": [{"position": [0, 2, 0], "orientation": [0, 0, 0, 1]}],
        "meshes": [{"vertices": [[0, 0, 0], {"x": 1, "y": 0, "z": 0}, [0, 1, 0], [0, 0, 1]],
                    "triangles": [{"vertex_indices": [0, 1, 2]}, [0, 1, 3], [0, 2, 3], [1, 2, 3]]}],
        "mesh_poses": [{"position": [0, 0, 3], "orientation": [0, 0, 0, 1]}],
    }]}}
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    sphere, mesh = read_scene(path).shapes
    assert sphere.kind == "sphere" and sphere.size == (0.5,)
    np.testing.assert_allclose(sphere.pose[:3, 3], [1, 2, 0])
    assert mesh.kind == "mesh" and mesh.faces is not None and mesh.faces.shape == (4, 3)
    np.testing.assert_allclose(mesh.pose[:3, 3], [1, 0, 3])


def _broken(tmp_path: Path, source: Path, edit) -> Path:
    doc = yaml.safe_load(source.read_text())
    edit(doc)
    path = tmp_path / source.name
    path.write_text(yaml.safe_dump(doc))
    return path


def _objects(doc):
    return doc["world"]["collision_objects"]


SCENE_BREAKS = [
    (lambda d: d.pop("world"), "world: missing"),
    (lambda d: _objects(d)[0]["primitives"][0].update(type="cone"), "world.collision_objects[0].primitives[0].type"),
    (lambda d: _objects(d)[1]["primitives"][0].update(dimensions=[1, 2]),
     "world.collision_objects[1].primitives[0].dimensions"),
    (lambda d: _objects(d)[1]["primitive_poses"][0].update(orientation=[0, 0, 0]),
     "world.collision_objects[1].primitive_poses[0].orientation"),
    (lambda d: _objects(d)[1]["primitive_poses"][0].pop("position"),
     "world.collision_objects[1].primitive_poses[0].position"),
    (lambda d: _objects(d)[2]["primitive_poses"].clear(), "world.collision_objects[2].primitive_poses"),
    (lambda d: _objects(d)[0]["primitives"][0].update(dimensions=[0.1, -1]),
     "world.collision_objects[0].primitives[0].dimensions"),
    (lambda d: d["allowed_collision_matrix"]["entry_values"].pop(), "allowed_collision_matrix.entry_values"),
]


REQUEST_BREAKS = [
    (lambda d: d.pop("group_name"), "group_name: missing"),
    (lambda d: d["start_state"]["joint_state"]["position"].pop(), "start_state.joint_state.position"),
    (lambda d: d["start_state"]["joint_state"].update(position="zero"), "start_state.joint_state.position"),
    (lambda d: d["goal_constraints"].clear(), "goal_constraints"),
    (lambda d: d["goal_constraints"][0]["joint_constraints"][3].pop("position"),
     "goal_constraints[0].joint_constraints[3].position"),
]


BREAKS = [("scene", edit, key) for edit, key in SCENE_BREAKS] + [("request", edit, key) for edit, key in REQUEST_BREAKS]


@pytest.mark.parametrize("part, edit, key", BREAKS, ids=[f"{p}-{k}" for p, _, k in BREAKS])
def test_broken_file_names_file_and_key(tmp_path: Path, part: str, edit, key: str) -> None:
    read = read_scene if part == "scene" else read_request
    path = _broken(tmp_path, getattr(PROBLEMS[6], part), edit)
    with pytest.raises(ConfigError) as info:
        read(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {key}") and "\n" not in message


def test_request_missing_a_joint_and_unreadable_files(tmp_path: Path) -> None:
    request = read_request(PROBLEMS[0].request)
    with pytest.raises(ConfigError, match="goal_constraints\\[0\\].joint_constraints: no value for joint 'j9'"):
        request.goal_configuration(["j9"])
    with pytest.raises(ConfigError, match="cannot read the file"):
        read_scene(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML at line"):
        read_scene(bad)
    bad.write_text("- a list\n")
    with pytest.raises(ConfigError, match="expected a YAML mapping"):
        read_request(bad)
