"""MoveIt planning scenes and motion plan requests (YAML, the format MotionBenchMaker ships) as plain data.

A planning scene's ``world.collision_objects`` become :class:`SceneShape` s (boxes, spheres, cylinders and
triangle meshes, each with its world pose); its allowed-collision matrix becomes the robot link pairs whose
collisions are allowed. A motion plan request gives the planning group, the start joint state and the goal
joint constraints. Poses are written either as lists (``position: [x, y, z]``, ``orientation: [x, y, z, w]``)
or as mappings (``{x: .., y: .., z: .., w: ..}``), as MoveIt's message YAML allows; an object may carry its own
``pose`` under which its primitive and mesh poses are given. Every error names the file and the key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from curveplan import ConfigError

#: libyaml's safe loader where PyYAML was built with it (the same documents as the pure-Python SafeLoader,
#: checked on the 20 shipped scene and request files, in 1.5 ms a file instead of 11), else the pure one.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

__all__ = ["SceneShape", "MoveItScene", "MotionPlanRequest", "read_scene", "read_request", "quaternion_matrix"]

# shape_msgs/SolidPrimitive: the type constants and the dimensions each type takes
_PRIMITIVE_TYPES = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}
_DIMENSIONS = {"box": 3, "sphere": 1, "cylinder": 2}


@dataclass(frozen=True)
class SceneShape:
    """One collision shape in world coordinates.

    ``kind`` is box, sphere, cylinder or mesh; ``pose`` the (4, 4) world transform of the shape's centre;
    ``size`` the box's full extents (x, y, z), a sphere's (radius,) or a cylinder's (radius, height) about its
    local z axis (MoveIt writes a cylinder's dimensions as [height, radius]); a mesh has ``vertices`` (V, 3) in
    its own frame and ``faces`` (F, 3).
    """

    object_id: str
    kind: str
    pose: np.ndarray
    size: tuple[float, ...] = ()
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class MoveItScene:
    """A planning scene: its shapes and the robot link pairs its allowed-collision matrix allows."""

    source: str
    name: str
    shapes: tuple[SceneShape, ...]
    allowed_pairs: frozenset[frozenset[str]] = field(default_factory=frozenset)


@dataclass(frozen=True)
class MotionPlanRequest:
    """A motion plan request: the group, the start joint state and the goal joint positions (by joint name)."""

    source: str
    group: str
    start: dict[str, float]
    goal: dict[str, float]

    def start_configuration(self, joint_names: Sequence[str]) -> np.ndarray:
        """The start state's values of *joint_names*, in that order.

        :raises ConfigError: the start state lacks one of the joints.
        """
        return self._configuration(self.start, joint_names, "start_state.joint_state")

    def goal_configuration(self, joint_names: Sequence[str]) -> np.ndarray:
        """The goal constraints' values of *joint_names*, in that order.

        :raises ConfigError: the goal constraints lack one of the joints.
        """
        return self._configuration(self.goal, joint_names, "goal_constraints[0].joint_constraints")

    def _configuration(self, values: Mapping[str, float], joint_names: Sequence[str], key: str) -> np.ndarray:
        missing = [name for name in joint_names if name not in values]
        if missing:
            raise ConfigError(key, f"no value for joint {missing[0]!r}", source=self.source)
        return np.array([values[name] for name in joint_names])


def quaternion_matrix(xyzw: Sequence[float]) -> np.ndarray:
    """The (3, 3) rotation of the quaternion (x, y, z, w) (normalized first; ROS's order, w last)."""
    x, y, z, w = np.asarray(xyzw, dtype=float) / np.linalg.norm(xyzw)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


class _Reader:
    """Typed access to a YAML document whose every error names the file and the dotted key."""

    def __init__(self, path: str | Path) -> None:
        self.source = str(path)
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ConfigError("", f"cannot read the file: {exc.strerror}", source=self.source) from None
        try:
            self.document = yaml.load(text, Loader=_LOADER)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            raise ConfigError("", f"not valid YAML{where}", source=self.source) from None
        if not isinstance(self.document, dict):
            raise ConfigError("", "expected a YAML mapping at the top", source=self.source)

    def fail(self, key: str, message: str) -> ConfigError:
        return ConfigError(key, message, source=self.source)

    def get(self, node: Any, name: str, key: str, kind: type | tuple[type, ...], default: Any = ...) -> Any:
        if not isinstance(node, dict):
            raise self.fail(key, "expected a mapping")
        full = f"{key}.{name}" if key else name
        if name not in node or node[name] is None:
            if default is ...:
                raise self.fail(full, "missing")
            return default
        value = node[name]
        if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
            names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            raise self.fail(full, f"expected {names}, got {type(value).__name__}")
        return value

    def numbers(self, value: Any, key: str, count: int | None = None) -> list[float]:
        if not isinstance(value, list) or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                                  for v in value):
            raise self.fail(key, "expected a list of numbers")
        if count is not None and len(value) != count:
            raise self.fail(key, f"expected {count} numbers, got {len(value)}")
        if not np.all(np.isfinite(value)):
            raise self.fail(key, "expected finite numbers")
        return [float(v) for v in value]

    def vector(self, node: Any, key: str, names: str) -> list[float]:
        """A list ``[x, y, z(, w)]`` or a mapping ``{x: .., y: .., ...}``."""
        if isinstance(node, dict):
            return self.numbers([self.get(node, n, key, (int, float)) for n in names], key, len(names))
        return self.numbers(node, key, len(names))

    def pose(self, node: Any, key: str) -> np.ndarray:
        if not isinstance(node, dict):
            raise self.fail(key, "expected a mapping with position and orientation")
        T = np.eye(4)
        T[:3, 3] = self.vector(self.get(node, "position", key, (list, dict)), f"{key}.position", "xyz")
        q = self.vector(self.get(node, "orientation", key, (list, dict)), f"{key}.orientation", "xyzw")
        if not np.linalg.norm(q) > 0:
            raise self.fail(f"{key}.orientation", "the quaternion is zero")
        T[:3, :3] = quaternion_matrix(q)
        return T


def _primitive(reader: _Reader, node: Any, key: str) -> tuple[str, tuple[float, ...]]:
    kind = reader.get(node, "type", key, (str, int))
    kind = _PRIMITIVE_TYPES.get(kind, kind) if isinstance(kind, int) else kind.lower()
    if kind not in _DIMENSIONS:
        raise reader.fail(f"{key}.type", f"unsupported primitive {kind!r}; supported: box, sphere, cylinder")
    dims = reader.numbers(reader.get(node, "dimensions", key, list), f"{key}.dimensions", _DIMENSIONS[kind])
    if min(dims) <= 0:
        raise reader.fail(f"{key}.dimensions", "expected positive dimensions")
    return kind, (dims[1], dims[0]) if kind == "cylinder" else tuple(dims)


def _mesh(reader: _Reader, node: Any, key: str) -> tuple[np.ndarray, np.ndarray]:
    vertices = reader.get(node, "vertices", key, list)
    triangles = reader.get(node, "triangles", key, list)
    V = np.array([reader.vector(v, f"{key}.vertices[{i}]", "xyz") for i, v in enumerate(vertices)]).reshape(-1, 3)
    F = []
    for i, t in enumerate(triangles):
        where = f"{key}.triangles[{i}]"
        index = reader.get(t, "vertex_indices", where, list) if isinstance(t, dict) else t
        F.append(reader.numbers(index, f"{where}.vertex_indices", 3))
    faces = np.array(F, dtype=int).reshape(-1, 3)
    if len(faces) == 0 or faces.min() < 0 or faces.max() >= len(V):
        raise reader.fail(f"{key}.triangles", f"expected triangles indexing the {len(V)} vertices")
    return V, faces


def read_scene(path: str | Path) -> MoveItScene:
    """Read a MoveIt planning-scene YAML file.

    :raises ConfigError: the file is missing, not YAML, or a key is missing or malformed (naming both).
    """
    reader = _Reader(path)
    doc = reader.document
    world = reader.get(doc, "world", "", dict)
    objects = reader.get(world, "collision_objects", "world", list, default=[])
    shapes: list[SceneShape] = []
    for i, obj in enumerate(objects):
        key = f"world.collision_objects[{i}]"
        object_id = str(reader.get(obj, "id", key, (str, int), default=f"object{i}"))
        base = reader.pose(obj["pose"], f"{key}.pose") if isinstance(obj, dict) and "pose" in obj else np.eye(4)
        for part, poses_name in (("primitives", "primitive_poses"), ("meshes", "mesh_poses")):
            items = reader.get(obj, part, key, list, default=[])
            poses = reader.get(obj, poses_name, key, list, default=[])
            if len(poses) != len(items):
                raise reader.fail(f"{key}.{poses_name}", f"expected {len(items)} poses (one per {part[:-1]}), "
                                  f"got {len(poses)}")
            for j, (item, pose_node) in enumerate(zip(items, poses)):
                pose = base @ reader.pose(pose_node, f"{key}.{poses_name}[{j}]")
                if part == "primitives":
                    kind, size = _primitive(reader, item, f"{key}.{part}[{j}]")
                    shapes.append(SceneShape(object_id, kind, pose, size))
                else:
                    V, F = _mesh(reader, item, f"{key}.{part}[{j}]")
                    shapes.append(SceneShape(object_id, "mesh", pose, (), V, F))
    return MoveItScene(reader.source, str(doc.get("name") or ""), tuple(shapes), _allowed_pairs(reader, doc))


def _allowed_pairs(reader: _Reader, doc: dict) -> frozenset[frozenset[str]]:
    acm = reader.get(doc, "allowed_collision_matrix", "", dict, default=None)
    if acm is None:
        return frozenset()
    names = reader.get(acm, "entry_names", "allowed_collision_matrix", list)
    rows = reader.get(acm, "entry_values", "allowed_collision_matrix", list)
    if len(rows) != len(names) or not all(isinstance(r, list) and len(r) == len(names) for r in rows):
        raise reader.fail("allowed_collision_matrix.entry_values", f"expected a {len(names)} x {len(names)} matrix")
    return frozenset(frozenset((str(names[a]), str(names[b])))
                     for a, row in enumerate(rows) for b, allowed in enumerate(row) if allowed is True and a != b)


def _joint_state(reader: _Reader, node: Any, key: str) -> dict[str, float]:
    state = reader.get(node, "joint_state", key, dict)
    names = reader.get(state, "name", f"{key}.joint_state", list)
    values = reader.numbers(reader.get(state, "position", f"{key}.joint_state", list),
                            f"{key}.joint_state.position", len(names))
    return {str(n): v for n, v in zip(names, values)}


def read_request(path: str | Path) -> MotionPlanRequest:
    """Read a MoveIt motion-plan-request YAML file: group, start state and the first goal's joint constraints.

    :raises ConfigError: the file is missing, not YAML, or a key is missing or malformed (naming both).
    """
    reader = _Reader(path)
    doc = reader.document
    group = reader.get(doc, "group_name", "", str)
    start = _joint_state(reader, reader.get(doc, "start_state", "", dict), "start_state")
    goals = reader.get(doc, "goal_constraints", "", list)
    if not goals:
        raise reader.fail("goal_constraints", "expected at least one goal")
    constraints = reader.get(goals[0], "joint_constraints", "goal_constraints[0]", list)
    if not constraints:
        raise reader.fail("goal_constraints[0].joint_constraints", "expected joint constraints (other goals, "
                          "poses or regions, are not supported)")
    goal = {}
    for i, c in enumerate(constraints):
        key = f"goal_constraints[0].joint_constraints[{i}]"
        goal[str(reader.get(c, "joint_name", key, str))] = float(reader.get(c, "position", key, (int, float)))
    return MotionPlanRequest(reader.source, group, start, goal)
