"""The plugin API: every name a curveplan plugin may import, in one place.

A plugin (the built-ins in ``curveplan_builtins`` included) imports only from ``curveplan`` (the public API
of :mod:`curveplan`), from this module and from :mod:`curveplan.testing` (the contract checks, for its
tests); ``tests/test_plugins.py`` enforces it on the built-ins and on ``examples/acme-plugin``. The other
modules of curveplan are internal: they may be split, merged or renamed without notice, and these names
stay where they are (docs/writing_plugins.md, "The plugin API")::

    import curveplan
    from curveplan.plugin import ConfigError, Optimizer, Search, require_range

Groups of names:

- the marker and the contracts: :data:`hookimpl`, :class:`PathFamily`, :class:`Checker`,
  :class:`CollisionModel`, :class:`Optimizer`, :class:`ConstraintHandler`, :class:`Command`;
- records: the obstacles (:class:`Obstacle`, :class:`Solid`, :class:`Rectangle`, :class:`Circle`,
  :class:`Polygon`), :class:`Scenario` and :class:`ScenarioEntry`, the robots' :class:`Robot`,
  :class:`RobotSpec` and :class:`RobotWorld`, :class:`Search`, :class:`Budget`,
  :class:`OptimizeResult`, :class:`RouteProblem`;
- errors: :class:`CurveplanError`, :class:`ConfigError`, :class:`InapplicableError`;
- options: :class:`NoOptions`, :class:`ToleranceOptions`, :data:`ANY_DIMS` and :func:`axis_names` (a
  family of any dimension) and the checks of an ``Options.__post_init__``
  (:func:`require_range`, :func:`check_point`, :func:`check_positive`, :func:`check_interval`);
- :class:`Expression`, the safe expressions of curve obstacles;
- the planar distance kernels of :mod:`curveplan.geometry` (on split coordinate arrays);
- for commands: :func:`dumps` and :func:`output_folder` (strict JSON, an atomic output folder),
  :func:`figure`, :func:`draw_scene` and :func:`draw_route` (matplotlib, imported when first drawn),
  :func:`load_config`, :func:`run`, :func:`load_study`, :func:`study`, :class:`Study`, :class:`StudyResult`
  and :func:`add_parallel_arguments` (the ``--jobs``/``--dask`` flags of a study-running command);
- for caches keyed by modification times: :func:`settled` (whether a read may be kept).
"""

from __future__ import annotations

from .config import load_config
from .errors import ConfigError, CurveplanError, InapplicableError
from .expressions import Expression
from .fit import fit_control_points
from .geometry import (
    crossing_step,
    in_angle,
    near_segment,
    point_ring_distance,
    point_segment_distance2,
    segment_ring_distance,
    segment_segment_distance2,
    segments_cross,
)
from .hookspecs import hookimpl
from .interfaces import Checker, CollisionModel, Command, ConstraintHandler, Optimizer, PathFamily
from .maps import MapData, MapFileError, MapQuery, MapReader, grid_obstacles
from .obstacles import Circle, Obstacle, Polygon, Rectangle, Solid
from .options import (
    ANY_DIMS,
    NoOptions,
    ToleranceOptions,
    axis_names,
    check_interval,
    check_point,
    check_positive,
    require_range,
)
from .output import dumps, output_folder
from .plotting import draw_route, draw_scene, figure
from .problem import RouteProblem
from .result import OptimizeResult
from .robots import Robot, RobotSpec, RobotWorld
from .run import run
from .scenario import Scenario, ScenarioEntry
from .search import Budget, Search
from .stamps import settled
from .studies import Study, StudyResult, add_parallel_arguments, load_study, study

__all__ = [
    # the marker and the contracts
    "hookimpl",
    "PathFamily",
    "Checker",
    "CollisionModel",
    "Optimizer",
    "ConstraintHandler",
    "Command",
    # records
    "Obstacle",
    "Solid",
    "Rectangle",
    "Circle",
    "Polygon",
    "Scenario",
    "ScenarioEntry",
    "Robot",
    "RobotSpec",
    "RobotWorld",
    "Search",
    "Budget",
    "OptimizeResult",
    "RouteProblem",
    # errors
    "CurveplanError",
    "ConfigError",
    "InapplicableError",
    # options
    "NoOptions",
    "ToleranceOptions",
    "require_range",
    "check_point",
    "check_positive",
    "check_interval",
    "axis_names",
    "ANY_DIMS",
    # map readers
    "MapReader",
    "MapData",
    "MapQuery",
    "MapFileError",
    "grid_obstacles",
    # fitting a family linear in its control points (its _fit hook)
    "fit_control_points",
    # expressions and geometry
    "Expression",
    "near_segment",
    "point_segment_distance2",
    "segment_segment_distance2",
    "segment_ring_distance",
    "point_ring_distance",
    "in_angle",
    "crossing_step",
    "segments_cross",
    # for commands
    "dumps",
    "output_folder",
    "figure",
    "draw_scene",
    "draw_route",
    "load_config",
    "run",
    "load_study",
    "study",
    "Study",
    "StudyResult",
    "add_parallel_arguments",
    # caches keyed by modification times
    "settled",
]
