"""OMPL's RRTConnect + ``PathSimplifier.simplifyMax`` in a robot's joint space: the ``arm`` checker's warm start
with ``planner = "ompl"`` (the optional ``ompl`` extra).

OMPL checks states one at a time through a Python validity checker (the sphere model, with the clearance) and
edges at its default discrete resolution, so its path may cut a corner of the scene between two checked
states (docs/manipulator.md: 7 of its 19 paths did); the warm start only fits it, and the search's continuous
test and the mesh verification judge the curves. OMPL's generator is global to the process: it is seeded
from the checker's ``planner_seed`` before each plan (as the ``ompl`` optimizer does).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .sphere_model import SphereCollisionModel

__all__ = ["ompl_rrt_connect"]


def ompl_rrt_connect(model: SphereCollisionModel, start: np.ndarray, goal: np.ndarray, seed: int,
                     seconds: float) -> np.ndarray | None:
    """A simplified RRTConnect path (K, n) from *start* to *goal*, or None when OMPL finds none in *seconds*.

    :raises ImportError: the ``ompl`` package is not installed.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)  # reseeding a started generator is logged, yet repeats the run
    ou.RNG.setSeed(int(seed) + 1)  # OMPL takes seeds > 0
    robot = model.robot
    n = robot.n
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for j in range(n):
        bounds.setLow(j, float(robot.lower[j]))
        bounds.setHigh(j, float(robot.upper[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda state: not bool(model.in_collision(np.array([state[j] for j in range(n)]))))
    a, b = space.allocState(), space.allocState()
    for j in range(n):
        a[j], b[j] = float(start[j]), float(goal[j])
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    if not setup.solve(float(seconds)) or not setup.haveExactSolutionPath():
        return None
    path = setup.getSolutionPath()
    og.PathSimplifier(setup.getSpaceInformation()).simplifyMax(path)
    return np.array([[path.getState(i)[j] for j in range(n)] for i in range(path.getStateCount())])
