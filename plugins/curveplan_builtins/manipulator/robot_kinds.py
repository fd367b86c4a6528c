"""The robot kinds: the built-in Panda and any serial-chain URDF, read into a robot scenario's world.

``[scenario] robot = "panda"`` takes the shipped Franka Panda (its ``panda_arm`` group, the 59-sphere spherized
URDF) and its 14 MotionBenchMaker problems (``problem = "box/0001"``); ``robot = "arm.urdf"`` reads any URDF
with ``srdf`` (required), ``group`` (default: the SRDF's first group) and ``spherized_urdf`` (default: the
URDF's own sphere elements). The world's ``model`` is an :class:`ArmWorld`: the robot model and the MoveIt
scene, which the ``arm`` checker (:mod:`.arm_checker`) compiles.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from curveplan.plugin import ConfigError, Robot, RobotSpec, RobotWorld

if TYPE_CHECKING:  # (yourdfpy and yaml are imported when a robot is read, not when the plugin loads)
    from .moveit_scene import MoveItScene
    from .robot import RobotModel

__all__ = ["ArmWorld", "PandaRobot", "UrdfRobot", "builtin_problem_files"]


@dataclass(frozen=True, eq=False)
class ArmWorld:
    """What the ``arm`` checker compiles: the robot model and the planning scene (shapes in the robot's base
    frame, the allowed-collision matrix)."""

    robot: RobotModel
    scene: MoveItScene


@functools.lru_cache(maxsize=8)
def _robot(urdf: str, srdf: str, group: str, spherized: str | None) -> RobotModel:
    """A robot model, read once per process (a study's runs, a test's configs)."""
    from .robot import RobotModel

    return RobotModel.load(urdf, srdf, group, spherized)


def builtin_problem_files(robot: str = "panda") -> dict[str, tuple[str, str]]:
    """The shipped problems of a built-in robot: ``{"box/0001": (scene file, request file), ...}``."""
    from curveplan_builtins.robots import builtin_problems

    return {p.label: (str(p.scene), str(p.request)) for p in builtin_problems(robot)}


def _world(spec: RobotSpec, robot: RobotModel, problems: dict[str, tuple[str, str]], prefix: str) -> RobotWorld:
    """The world of *robot* in the problem *spec* names (a built-in one, or its scene and request files)."""
    from .moveit_scene import read_request, read_scene
    from .sphere_model import SphereCollisionModel

    if spec.problem is not None:
        scene_file, request_file = problems[spec.problem]
        label = f"{robot.name}/{spec.problem}"
    else:
        assert spec.moveit_scene is not None and spec.moveit_request is not None  # checked by curveplan
        scene_file, request_file = spec.moveit_scene, spec.moveit_request
        label = f"{robot.name}/{scene_file.rsplit('/', 1)[-1].rsplit('.', 1)[0]}"
    scene, request = read_scene(scene_file), read_request(request_file)
    names = robot.kinematics.joint_names
    start, goal = request.start_configuration(names), request.goal_configuration(names)
    spheres = SphereCollisionModel(robot, scene.shapes, scene.allowed_pairs)
    for what, q in (("start", start), ("goal", goal)):
        world, own = spheres.sphere_distances(q)
        if world.min() < 0.0 or own.min(initial=np.inf) < 0.0:
            part = "the scene" if world.min() < 0.0 else "itself"
            raise ConfigError("start_state" if what == "start" else "goal_constraints",
                              f"the {what} configuration {np.round(q, 4).tolist()} puts robot {robot.name!r} into "
                              f"{part} (its collision spheres overlap, by {-min(world.min(), own.min(initial=0)):.4g}"
                              " m)", source=request_file)
    return RobotWorld(spec=spec, robot=robot.name, joint_names=tuple(names),
                      lower=tuple(float(v) for v in robot.lower), upper=tuple(float(v) for v in robot.upper),
                      start=tuple(float(v) for v in start), goal=tuple(float(v) for v in goal),
                      model=ArmWorld(robot, scene), label=label)


class PandaRobot(Robot):
    """The Franka Emika Panda shipped with curveplan (``curveplan_builtins/robots/panda``, Apache 2.0)."""

    name = "panda"
    description = "Franka Emika Panda, 7 joints (panda_arm), 59 collision spheres, 14 MotionBenchMaker problems"
    problems = tuple(builtin_problem_files("panda"))
    dependencies = ("yourdfpy", "python-fcl", "trimesh", "pyyaml")

    @classmethod
    def world(cls, spec: RobotSpec, prefix: str = "scenario") -> RobotWorld:
        from curveplan_builtins.robots import builtin_robot

        for key in ("srdf", "group", "spherized_urdf"):
            if getattr(spec, key) is not None:
                raise ConfigError(f"{prefix}.{key}", "the built-in panda comes with its own; give a robot file "
                                  "(robot = \"arm.urdf\") to choose")
        files = builtin_robot("panda")
        robot = _robot(str(files.urdf), str(files.srdf), files.group, str(files.spherized_urdf))
        return _world(spec, robot, builtin_problem_files("panda"), prefix)


class UrdfRobot(Robot):
    """Any serial-chain robot from a URDF file, with its SRDF (planning group, disabled collision pairs) and
    collision spheres (a spherized URDF, or the URDF's own sphere elements)."""

    name = "urdf"
    description = "a robot from a URDF file: robot = \"arm.urdf\", srdf = \"arm.srdf\" (group, spherized_urdf)"
    suffixes = (".urdf",)
    dependencies = ("yourdfpy", "python-fcl", "trimesh", "pyyaml")

    @classmethod
    def world(cls, spec: RobotSpec, prefix: str = "scenario") -> RobotWorld:
        if spec.file is None:
            raise ConfigError(f"{prefix}.robot", "the urdf robot kind reads a file: robot = \"path/to/arm.urdf\"")
        if spec.srdf is None:
            raise ConfigError(f"{prefix}.srdf", "missing: a URDF robot needs its SRDF (planning group, disabled "
                              "collision pairs)")
        group = spec.group
        if group is None:
            from .srdf import read_srdf

            groups = read_srdf(spec.srdf).groups
            if not groups:
                raise ConfigError("group", "the SRDF defines no planning group", source=spec.srdf)
            group = next(iter(groups))
        robot = _robot(spec.file, spec.srdf, group, spec.spherized_urdf)
        return _world(spec, robot, {}, prefix)
