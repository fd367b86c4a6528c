"""Plugin: manipulator problems, planning in a robot arm's joint space (docs/manipulator.md).

Registered here: the robot kinds ``panda`` (built in) and ``urdf`` (any URDF file) (:mod:`.robot_kinds`), the
``arm`` checker (:mod:`.arm_checker`) and the Panda's MotionBenchMaker problems as named scenarios
(``panda/box/0001``, ...). One concept per module below them: :mod:`.kinematics` (URDF parsing and forward
kinematics vectorized over a population), :mod:`.srdf` (the planning group and the disabled collision pairs),
:mod:`.robot` (a robot model: kinematics, joint limits, collision spheres and meshes), :mod:`.moveit_scene`
(MoveIt planning scenes and motion plan requests), :mod:`.sphere_model` (the vectorized collision model of the
search), :mod:`.mesh_verifier` (the independent fcl verification with the collision meshes),
:mod:`.rrt_connect` (a vectorized bidirectional RRT as a warm start) and :mod:`.drawing` (the arm along a
route in its scene: path.png and the ``--animate`` GIF). yourdfpy, yaml and fcl are imported when a robot
scenario is read, not when the plugin loads.
"""

from __future__ import annotations

import curveplan
from curveplan.plugin import Checker, Robot, ScenarioEntry

from .arm_checker import ArmChecker
from .robot_kinds import PandaRobot, UrdfRobot


@curveplan.hookimpl
def curveplan_register_robots() -> list[type[Robot]]:
    return [PandaRobot, UrdfRobot]


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [ArmChecker]


@curveplan.hookimpl
def curveplan_register_scenarios() -> list[ScenarioEntry]:
    return [ScenarioEntry(name=f"panda/{problem}", table={"robot": "panda", "problem": problem},
                          description=f"MotionBenchMaker {problem} for the Franka Panda (MoveIt scene and request)",
                          source="curveplan_builtins/robots/panda/problems")
            for problem in PandaRobot.problems]
