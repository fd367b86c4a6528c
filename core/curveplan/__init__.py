"""curveplan: collision-free routes as parametric curves searched by meta-heuristics.

The public API: load a configuration, run it, evaluate given decision variables; the plugin contracts and the
``hookimpl`` marker for plugin authors. What a plugin may import is :mod:`curveplan.plugin` (these names and
the helpers plugins use) and :mod:`curveplan.testing` (the contract checks); everything else is internal.
"""

from __future__ import annotations

from ._version import __version__
from .config import Config, load_config
from .errors import ConfigError, CurveplanError, DuplicatePluginError, InapplicableError, UnknownPluginError
from .hookspecs import hookimpl
from .interfaces import Checker, CollisionModel, Command, ConstraintHandler, Optimizer, PathFamily
from .manager import get_plugin_manager
from .obstacles import Circle, Obstacle, Polygon, Rectangle, Solid
from .problem import RouteEvaluation, RouteProblem
from .result import OptimizeResult
from .robots import Robot, RobotSpec, RobotWorld
from .run import Report, RunResult, build_problem, evaluate, run
from .scenario import Scenario, ScenarioEntry
from .search import Budget, Search
from .shortest_path import ShortestPath, shortest_path
from .studies import Study, StudyResult, load_study, study

__all__ = [
    "__version__",
    "hookimpl",
    "load_config",
    "run",
    "evaluate",
    "build_problem",
    "study",
    "load_study",
    "Study",
    "StudyResult",
    "shortest_path",
    "ShortestPath",
    "Config",
    "Report",
    "RunResult",
    "RouteProblem",
    "RouteEvaluation",
    "OptimizeResult",
    "Budget",
    "Search",
    "Scenario",
    "ScenarioEntry",
    "Robot",
    "RobotSpec",
    "RobotWorld",
    "Obstacle",
    "Rectangle",
    "Circle",
    "Polygon",
    "Solid",
    "PathFamily",
    "Checker",
    "CollisionModel",
    "Optimizer",
    "ConstraintHandler",
    "Command",
    "get_plugin_manager",
    "CurveplanError",
    "ConfigError",
    "UnknownPluginError",
    "DuplicatePluginError",
    "InapplicableError",
]
