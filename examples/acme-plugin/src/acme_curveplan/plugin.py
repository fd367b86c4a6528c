"""The hooks of the acme plugin, found through the entry point ``acme = "acme_curveplan.plugin"``.

Each hook returns a list of contributions of one kind, keyed by their ``name``.
"""

from __future__ import annotations

import curveplan
from curveplan import Checker, Command, ConstraintHandler, Obstacle, Optimizer, PathFamily, ScenarioEntry

from .capsule import Capsule
from .conic import Conic
from .count import Count
from .ellipse import Ellipse
from .es import EvolutionStrategy
from .outline import OUTLINE
from .sine import Sine

#: A scenario as a plain [scenario] table, parsed (with every check of an inline one) when a config names it.
ELLIPSES = ScenarioEntry(
    name="acme/ellipses",
    description="two tilted ellipses and a disc between start and goal",
    source="acme_curveplan.plugin",
    table={
        "bounds": [0.0, 10.0, 0.0, 10.0],
        "start": [0.5, 5.0],
        "goal": [9.5, 5.0],
        "obstacles": [
            {"kind": "ellipse", "center": [3.0, 5.0], "axes": [1.5, 0.8], "angle": 60.0},
            {"kind": "ellipse", "center": [6.5, 4.0], "axes": [2.0, 0.6], "angle": -45.0},
            {"kind": "circle", "center": [5.5, 7.5], "radius": 0.8},
        ],
    },
)

#: A 3-D scenario (six bounds): a pipe on a slant and a ball; the analytic checker takes the capsule through
#: its exact contains and signed_distance, fcl and trimesh through its mesh.
PIPES = ScenarioEntry(
    name="acme/pipes",
    description="3-D: a slanted pipe (capsule) and a ball between start and goal",
    source="acme_curveplan.plugin",
    table={
        "bounds": [0.0, 10.0, 0.0, 10.0, 0.0, 8.0],
        "start": [0.5, 5.0, 2.0],
        "goal": [9.5, 5.0, 2.0],
        "obstacles": [
            {"kind": "capsule", "a": [5.0, 0.0, 0.0], "b": [5.0, 10.0, 6.0], "radius": 1.0},
            {"kind": "sphere", "center": [7.5, 5.0, 5.0], "radius": 1.2},
        ],
    },
)


@curveplan.hookimpl
def curveplan_register_obstacle_kinds() -> list[type[Obstacle]]:
    return [Ellipse, Capsule]


@curveplan.hookimpl
def curveplan_register_path_families() -> list[type[PathFamily]]:
    return [Sine]


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [Conic]


@curveplan.hookimpl
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    return [EvolutionStrategy]


@curveplan.hookimpl
def curveplan_register_constraints() -> list[type[ConstraintHandler]]:
    return [Count]


@curveplan.hookimpl
def curveplan_register_scenarios() -> list[ScenarioEntry]:
    return [ELLIPSES, PIPES]


@curveplan.hookimpl
def curveplan_register_commands() -> list[Command]:
    return [OUTLINE]
