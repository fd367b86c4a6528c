"""Every hook a curveplan plugin can implement: the plugin author's reference.

A plugin is a module (or object) with functions marked ``@curveplan.hookimpl`` whose names are the hooks
below. It is found through the entry-point group ``curveplan``::

    [project.entry-points.curveplan]
    acme = "acme_curveplan.plugin"

The built-in plugins (``curveplan_builtins.*``) are registered by the very same call. All registration hooks
have the same shape: they take no arguments and return a list of contributions, each carrying a ``name``;
curveplan collects the lists of every plugin and keys each contribution by its name; a name two plugins
provide is ambiguous (reported in one line; only a config that uses it fails, telling which plugin to
disable). Hooks are called with keyword arguments only; an implementation may accept fewer arguments
than its spec (specs grow by adding arguments, never by renaming them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    from .interfaces import Checker, Command, ConstraintHandler, Optimizer, PathFamily
    from .maps import MapReader
    from .obstacles import Obstacle
    from .robots import Robot
    from .scenario import ScenarioEntry

__all__ = [
    "PROJECT",
    "hookspec",
    "hookimpl",
    "curveplan_register_obstacle_kinds",
    "curveplan_register_path_families",
    "curveplan_register_checkers",
    "curveplan_register_optimizers",
    "curveplan_register_constraints",
    "curveplan_register_scenarios",
    "curveplan_register_map_readers",
    "curveplan_register_robots",
    "curveplan_register_commands",
]

#: The project name: pluggy's marker name and the entry-point group.
PROJECT = "curveplan"

hookspec = pluggy.HookspecMarker(PROJECT)
#: The marker plugin authors put on their hook implementations.
hookimpl = pluggy.HookimplMarker(PROJECT)


# -------------------------------------------------------------------------------------------------------------
# Registration hooks: contributions keyed by their ``name``
# -------------------------------------------------------------------------------------------------------------


@hookspec
def curveplan_register_obstacle_kinds() -> list[type[Obstacle]]:
    """Contribute obstacle kinds: frozen dataclasses deriving from :class:`curveplan.Obstacle`.

    The class attribute ``name`` is the ``kind`` a config writes in ``[[scenario.obstacles]]``; the dataclass
    fields are the keys of that table, type-checked like plugin options.

    :returns: a list of obstacle classes.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_path_families() -> list[type[PathFamily]]:
    """Contribute path families: subclasses of :class:`curveplan.PathFamily`, selected by ``[path] family``.

    :returns: a list of path-family classes.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_checkers() -> list[type[Checker]]:
    """Contribute obstacle-checker backends: subclasses of :class:`curveplan.Checker`, selected by
    ``[checker] backend``.

    :returns: a list of checker classes.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    """Contribute optimizers: subclasses of :class:`curveplan.Optimizer`, selected by ``[optimizer] name``.

    :returns: a list of optimizer classes.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_constraints() -> list[type[ConstraintHandler]]:
    """Contribute constraint handling: subclasses of :class:`curveplan.ConstraintHandler`, selected by
    ``[objective] constraint``.

    :returns: a list of constraint-handler classes.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_scenarios() -> list[ScenarioEntry]:
    """Contribute named scenarios, selected by ``[scenario] name``.

    Each :class:`curveplan.ScenarioEntry` carries the scenario as a plain ``[scenario]`` table; curveplan
    parses it, with the same checks as an inline scenario, when a config selects it.

    :returns: a list of scenario entries.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_map_readers() -> list[type[MapReader]]:
    """Contribute map-file readers: subclasses of :class:`curveplan.maps.MapReader`, one file format each.

    A config names a map with ``[scenario] map = "FILE"`` (relative to the config's folder); curveplan picks
    the reader whose ``suffixes`` end the file's name (the longest match), or the one named by
    ``[scenario] map_format``, parses ``[scenario.map_options]`` against its ``Options`` and calls
    ``read(path) -> MapData``: the world's ``bounds``, the blocked region as ``obstacles`` (2-D obstacle
    records; :func:`curveplan.maps.grid_obstacles` turns a grid's blocked cells into polygons with holes) and
    the file's start/goal ``queries`` (``[scenario] query = N``), if any. A file that is not of the format
    raises :class:`curveplan.maps.MapFileError` (or OSError when it cannot be opened); the user sees one line
    naming the file and the key, exit status 2.

    :returns: a list of map-reader classes.

    .. versionadded:: 0.1
    """


@hookspec
def curveplan_register_robots() -> list[type[Robot]]:
    """Contribute robot kinds: subclasses of :class:`curveplan.Robot`, selected by ``[scenario] robot``.

    ``robot = "NAME"`` picks the kind whose ``name`` it is (a robot of its own, such as the built-in
    ``"panda"``); ``robot = "path/to/arm.urdf"`` picks the kind whose ``suffixes`` end the file's name (the
    longest match), which reads that file. curveplan parses the scenario's robot keys (``robot``, ``srdf``,
    ``group``, ``spherized_urdf``, ``moveit_scene``, ``moveit_request``, ``problem``; files relative to the
    config's folder, made absolute, ``problem`` one of the kind's ``problems``) into a
    :class:`curveplan.RobotSpec` and calls the class method ``world(spec, prefix) -> RobotWorld``, which reads
    the robot and its problem: the planning group's joint names and limits (the scenario's bounds), the start
    and goal configurations, the scene, and ``model``, anything the plugin's own checker needs to compile the
    world into a :class:`curveplan.CollisionModel` (curveplan never looks inside it). A missing or malformed
    file or key raises :class:`curveplan.ConfigError` naming the file (``source``) and the key: the user sees
    one line, exit status 2.

    The scenario is d-dimensional, d the number of joints: path families with ``dims = ANY_DIMS`` (the
    built-in Bezier and B-spline) plan in it, and a checker whose ``dims`` include d compiles it (reading
    ``scenario.world``). The collision model's optional hooks (``verify_polylines``, ``plan_polylines``,
    ``describe_route``, ``draw_routes``) give such a world its own verification, warm start, result fields and
    figure.

    :returns: a list of robot classes.

    .. versionadded:: 0.2
    """


# -------------------------------------------------------------------------------------------------------------
# Command line
# -------------------------------------------------------------------------------------------------------------


@hookspec
def curveplan_register_commands() -> list[Command]:
    """Contribute subcommands of the ``curveplan`` command line: :class:`curveplan.Command` objects.

    Each has a ``name`` (the subcommand), a ``description`` (its help line), ``add_arguments(parser)``
    to declare its arguments on an ``argparse`` parser and ``run(args) -> int`` returning the exit status.
    A :class:`curveplan.CurveplanError` raised by ``run`` is printed as one line with exit status 2, as for
    the built-in commands.

    :returns: a list of commands.

    .. versionadded:: 0.1
    """
