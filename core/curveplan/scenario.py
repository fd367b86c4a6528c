"""Scenarios: the world a route is planned in (bounds, start, goal, obstacles, search box)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConfigError
from .obstacles import Obstacle
from .options import check_point, check_value, parse_options
from .registry import Registry
from .robots import ROBOT_KEYS, RobotWorld, robot_world

if TYPE_CHECKING:
    from .maps import MapData, MapReader
    from .robots import Robot

__all__ = ["Scenario", "ScenarioEntry", "MapSource", "SCENARIO_KEYS"]

#: The keys of an inline ``[scenario]`` table.
SCENARIO_KEYS = ("name", "description", "bounds", "start", "goal", "control_bounds", "obstacles", "map", "map_format",
                 "map_options", "query", *ROBOT_KEYS)

#: The keys a robot scenario takes besides :data:`~curveplan.robots.ROBOT_KEYS`: its bounds are the joint
#: limits, its start and goal the request's, its obstacles the scene's.
_ROBOT_ALSO = ("name", "description")


@dataclasses.dataclass(frozen=True)
class MapSource:
    """The map file a scenario's first obstacles were read from (``[scenario] map``), as :meth:`Scenario.to_dict`
    writes it back.

    :param file: the map file's absolute path.
    :param format: the map reader's name.
    :param options: the ``map_options`` table as written, as sorted (key, value) pairs.
    :param query: the index of the file's query that gave start and goal, or None.
    :param obstacles: how many of the scenario's obstacles, the first ones, the map gave.
    """

    file: str
    format: str
    options: tuple[tuple[str, Any], ...] = ()
    query: int | None = None
    obstacles: int = 0


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A planning problem's world, independent of path family, checker and optimizer.

    The world is 2-D or 3-D (:attr:`dim`): bounds, start, goal and the obstacles' kinds agree on it.

    :param name: a label, e.g. ``"paper/triangle"``.
    :param bounds: ``(xmin, xmax, ymin, ymax)`` of the world, ``(xmin, xmax, ymin, ymax, zmin, zmax)`` in 3-D;
        start and goal lie inside.
    :param start: the route's first point ``(x, y)`` or ``(x, y, z)``.
    :param goal: the route's last point.
    :param obstacles: the obstacle records, in config order (their indices name them in results); in 3-D
        :class:`~curveplan.Solid` kinds.
    :param control_bounds: the box the optimizer searches control points in, laid out as *bounds*; defaults
        to *bounds*.
    :param map: the map file the first obstacles came from, if any.
    :param world: a robot's world (``[scenario] robot = ...``, :mod:`curveplan.robots`): the scenario is then
        the joint space of the robot's planning group, its bounds the joint limits, and its obstacles are in
        the world, which the robot's checker compiles; None for a 2-D or 3-D scenario.
    """

    name: str
    bounds: tuple[float, ...]
    start: tuple[float, ...]
    goal: tuple[float, ...]
    obstacles: tuple[Obstacle, ...] = ()
    control_bounds: tuple[float, ...] | None = None
    description: str = ""
    map: MapSource | None = None
    world: RobotWorld | None = None

    @property
    def search_box(self) -> tuple[float, ...]:
        """The control-point search box: *control_bounds*, or *bounds* when not given."""
        return self.control_bounds or self.bounds

    @property
    def dim(self) -> int:
        """Number of dimensions d: 2 or 3, or a robot's joints (:attr:`world`)."""
        return len(self.start)

    @property
    def lower(self) -> np.ndarray:
        """The bounds' lower corner (d,)."""
        return np.asarray(self.bounds[0::2], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """The bounds' upper corner (d,)."""
        return np.asarray(self.bounds[1::2], dtype=float)

    @property
    def extent(self) -> float:
        """The diagonal of the bounds: the scale for tolerances."""
        return float(np.linalg.norm(self.upper - self.lower))

    @classmethod
    def from_table(cls, table: Mapping[str, Any], obstacle_kinds: Registry[type[Obstacle]],
                   prefix: str = "scenario", base: str | os.PathLike[str] | None = None,
                   map_readers: Registry[type[MapReader]] | None = None,
                   robots: Registry[type[Robot]] | None = None) -> Scenario:
        """Parse an inline ``[scenario]`` table; errors name the dotted key under *prefix*. Relative file
        names in obstacles (a mesh's ``file``) and the ``map`` file are taken relative to the folder *base*
        (default: the current one).

        With ``map = "FILE"`` the map's blocked region (read by the reader of *map_readers* its suffix or
        ``map_format`` names, with ``map_options``) comes first among the obstacles, then the table's own;
        ``bounds`` default to the map's, and ``query = N`` takes start and goal from the file's N-th query
        (0 is the first) instead of ``start`` and ``goal``. A start or goal inside an obstacle of the map is
        an error.

        With ``robot = ...`` the scenario is a robot's joint space (:func:`curveplan.robots.robot_world`, the
        robot kinds of *robots* reading the files)."""
        for key in table:
            if key not in SCENARIO_KEYS:
                raise ConfigError(f"{prefix}.{key}", f"unknown key; valid keys here: {', '.join(SCENARIO_KEYS)}")
        if "robot" in table:
            return cls._of_robot(table, robots, prefix, base)
        for key in ROBOT_KEYS[1:]:
            if key in table:
                raise ConfigError(f"{prefix}.{key}", "only in a robot scenario: give robot = \"NAME\" (or a robot "
                                  "file) too")
        source, data = _map(table, prefix, base, map_readers)
        required = ("bounds", "start", "goal") if source is None else ("start", "goal") if source.query is None else ()
        for key in required:
            if key not in table:
                raise ConfigError(f"{prefix}.{key}", "missing required key" + (
                    " (or query = N, one of the map's queries)" if source is not None else ""))
        default_name = "inline" if source is None else Path(source.file).stem + (
            f"/query-{source.query}" if source.query is not None else "")
        name = check_value(table.get("name", default_name), str, f"{prefix}.name")
        description = check_value(table.get("description", ""), str, f"{prefix}.description")
        bounds = _box(table["bounds"], f"{prefix}.bounds") if "bounds" in table or data is None else data.bounds
        dim = len(bounds) // 2
        if source is not None and dim != 2:
            raise ConfigError(f"{prefix}.bounds", "a map's scenario is 2-D: expected [xmin, xmax, ymin, ymax]")
        control = _box(table["control_bounds"], f"{prefix}.control_bounds", dim) if "control_bounds" in table \
            else None
        if data is not None and source is not None and source.query is not None:  # (both or neither)
            query = data.queries[source.query]
            start = _point_in(query.start, bounds, f"{prefix}.query")
            goal = _point_in(query.goal, bounds, f"{prefix}.query")
        else:
            start = _point_in(table["start"], bounds, f"{prefix}.start")
            goal = _point_in(table["goal"], bounds, f"{prefix}.goal")
        if start == goal:
            raise ConfigError(f"{prefix}.goal" if source is None or source.query is None else f"{prefix}.query",
                              "the goal equals the start")
        raw = table.get("obstacles", [])
        if not isinstance(raw, list):
            raise ConfigError(f"{prefix}.obstacles", "expected an array of tables [[scenario.obstacles]]")
        obstacles = tuple(_obstacle(entry, obstacle_kinds, f"{prefix}.obstacles[{i}]", dim, base)
                          for i, entry in enumerate(raw))
        if data is not None and source is not None:
            for key, point in (("start", start), ("goal", goal)):
                hit = _blocked(data, point)
                if hit is not None:
                    where = f"{prefix}.query" if source.query is not None else f"{prefix}.{key}"
                    raise ConfigError(where, f"the {key} {list(point)} is blocked: it lies in obstacle {hit} (blocked "
                                      f"cells or a polygon) of the map {source.file}")
            obstacles = data.obstacles + obstacles
        return cls(name=name, bounds=bounds, start=start, goal=goal, obstacles=obstacles,
                   control_bounds=control, description=description, map=source)

    @classmethod
    def _of_robot(cls, table: Mapping[str, Any], robots: Registry[type[Robot]] | None, prefix: str,
                  base: str | os.PathLike[str] | None) -> Scenario:
        for key in table:
            if key not in (*ROBOT_KEYS, *_ROBOT_ALSO):
                raise ConfigError(f"{prefix}.{key}", "not in a robot scenario: its bounds are the joint limits, its "
                                  "start and goal the request's and its obstacles the scene's; keys here: "
                                  f"{', '.join((*_ROBOT_ALSO, *ROBOT_KEYS))}")
        world = robot_world(table, robots, prefix, base)
        bounds = tuple(float(v) for pair in zip(world.lower, world.upper) for v in pair)
        where = f"{prefix}.problem" if world.spec.problem is not None else f"{prefix}.moveit_request"
        if len(world.start) != len(world.lower) or len(world.goal) != len(world.lower):
            raise ConfigError(where, f"start and goal need {len(world.lower)} joint values each")
        start = _point_in(world.start, bounds, where)
        goal = _point_in(world.goal, bounds, where)
        if start == goal:
            raise ConfigError(where, "the goal configuration equals the start")
        name = check_value(table.get("name", world.label or world.robot), str, f"{prefix}.name")
        description = check_value(table.get("description", ""), str, f"{prefix}.description")
        return cls(name=name, bounds=bounds, start=start, goal=goal, description=description, world=world)

    def to_dict(self) -> dict[str, Any]:
        """Plain data that :meth:`from_table` reads back (obstacles as tables with their ``kind``; a map's
        obstacles as the map file, its reader and options, so that the data stays small; a robot's world as
        its keys). Fields left at an empty default (a polygon's ``holes = []``) are left out."""
        if self.world is not None:
            robot: dict[str, Any] = {"name": self.name, **self.world.spec.to_dict()}
            return {**robot, "description": self.description} if self.description else robot
        out: dict[str, Any] = {"name": self.name, "bounds": list(self.bounds)}
        if self.map is not None:
            out.update({"map": self.map.file, "map_format": self.map.format})
            if self.map.options:
                out["map_options"] = _plain(dict(self.map.options))
        if self.map is not None and self.map.query is not None:
            out["query"] = self.map.query
        else:
            out.update({"start": list(self.start), "goal": list(self.goal)})
        if self.description:
            out["description"] = self.description
        if self.control_bounds is not None:
            out["control_bounds"] = list(self.control_bounds)
        own = self.obstacles[self.map.obstacles:] if self.map is not None else self.obstacles
        out["obstacles"] = [{"kind": ob.name, **_fields(ob)} for ob in own]
        return out


@dataclasses.dataclass(frozen=True)
class ScenarioEntry:
    """A named scenario a plugin provides: its ``[scenario]`` table as plain data, parsed when chosen.

    :param name: the name a config selects it by (``[scenario] name = "..."``).
    :param table: the inline scenario table (bounds, start, goal, obstacles, ...).
    :param description: one line for ``curveplan plugins``.
    :param source: where the data lives, named in error messages.
    :param base: the folder that relative file names in the table (a mesh's ``file``) are taken from.
    """

    name: str
    table: Mapping[str, Any]
    description: str = ""
    source: str = ""
    base: str = ""


def _fields(ob: Obstacle) -> dict[str, Any]:
    """The record's fields as plain data, those at an empty default left out."""
    empty = {f.name for f in dataclasses.fields(ob) if f.default == () and getattr(ob, f.name) == ()}
    return {k: _plain(v) for k, v in dataclasses.asdict(ob).items() if k not in empty}


def _map(table: Mapping[str, Any], prefix: str, base: str | os.PathLike[str] | None,
         readers: Registry[type[MapReader]] | None) -> tuple[MapSource | None, MapData | None]:
    """The table's map file read (``map``, ``map_format``, ``map_options``, ``query`` checked), or
    (None, None) when it names none."""
    if "map" not in table:
        for key in ("map_format", "map_options", "query"):
            if key in table:
                raise ConfigError(f"{prefix}.{key}", "only with a map file: give map = \"FILE\" too")
        return None, None
    from .maps import read_map

    if readers is None:
        raise ConfigError(f"{prefix}.map", "map files need the map readers (from_table(..., map_readers=...))")
    file = os.path.abspath(os.path.join(base or os.curdir, check_value(table["map"], str, f"{prefix}.map")))
    fmt = check_value(table.get("map_format", ""), str, f"{prefix}.map_format")
    options = table.get("map_options", {})
    if not isinstance(options, Mapping):
        raise ConfigError(f"{prefix}.map_options", f"expected a table of the map reader's options, got {options!r}")
    reader, data = read_map(readers, file, f"{prefix}.map", format=fmt, options=options,
                            options_key=f"{prefix}.map_options")
    query = None
    if "query" in table:
        for key in ("start", "goal"):
            if key in table:
                raise ConfigError(f"{prefix}.{key}", "give query = N or start and goal, not both")
        query = check_value(table["query"], int, f"{prefix}.query")
        if not data.queries:
            raise ConfigError(f"{prefix}.query", f"the map {file} comes with no queries (a Moving AI map's are in its "
                              ".scen file)")
        if not 0 <= query < len(data.queries):
            raise ConfigError(f"{prefix}.query", f"query {query} is out of range: the map {file} has "
                              f"{len(data.queries)} queries (0 to {len(data.queries) - 1})")
    written = tuple(sorted((k, _frozen(v)) for k, v in options.items()))
    source = MapSource(file=file, format=reader.name, options=written, query=query, obstacles=len(data.obstacles))
    return source, data


def _frozen(value: Any) -> Any:
    return tuple(_frozen(v) for v in value) if isinstance(value, list) else value


def _blocked(data: MapData, point: tuple[float, ...]) -> int | None:
    """The index of the first of the map's obstacles that holds *point* (boundary included), or None."""
    import shapely

    x, y = point
    for i, ob in enumerate(data.obstacles):
        xmin, xmax, ymin, ymax = ob.bbox()
        if xmin <= x <= xmax and ymin <= y <= ymax and shapely.intersects_xy(
                shapely.Polygon(ob.outline(0.0), ob.interiors(0.0)), x, y):
            return i
    return None


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _box(value: Any, key: str, dim: int | None = None) -> tuple[float, ...]:
    box = check_value(value, tuple[float, ...], key)
    if len(box) not in ((2 * dim,) if dim else (4, 6)):
        want = {4: "[xmin, xmax, ymin, ymax]", 6: "[xmin, xmax, ymin, ymax, zmin, zmax]"}
        raise ConfigError(key, f"expected {' or '.join(want[n] for n in ((2 * dim,) if dim else (4, 6)))}, "
                          f"got {value!r}")
    if not all(lo < hi for lo, hi in zip(box[0::2], box[1::2])):
        axes = " and ".join(f"{a}min < {a}max" for a in "xyz"[: len(box) // 2])
        raise ConfigError(key, f"empty or inverted box {list(box)}: need {axes}")
    for a, lo, hi in zip("xyz", box[0::2], box[1::2]):
        if hi - lo < MIN_WIDTH * max(1.0, abs(lo), abs(hi)):
            raise ConfigError(key, f"the box is {hi - lo:.3g} wide in {a}, too narrow to compute in: need a width "
                              f"of at least {MIN_WIDTH:g} x max(1, |{a}min|, |{a}max|) (change the units?)")
    return box


#: The narrowest a box may be in each axis, relative to the magnitude of its ends (and absolute below 1):
#: the tolerances of the tests and of verification are fractions of the bounds' diagonal, and narrower boxes
#: leave them below what floating point resolves (bounds 1e-300 wide gave a verification tolerance of 0).
MIN_WIDTH = 1e-9


def _point_in(value: Any, box: tuple[float, ...], key: str) -> tuple[float, ...]:
    point = check_point(check_value(value, tuple[float, ...], key), key, len(box) // 2)
    if not all(lo <= v <= hi for v, lo, hi in zip(point, box[0::2], box[1::2])):
        raise ConfigError(key, f"point {list(point)} lies outside the bounds {list(box)}")
    return point


def _obstacle(entry: Any, kinds: Registry[type[Obstacle]], key: str, dim: int,
              base: str | os.PathLike[str] | None) -> Obstacle:
    if not isinstance(entry, Mapping):
        raise ConfigError(key, "expected a table with a `kind`")
    if "kind" not in entry:
        raise ConfigError(f"{key}.kind", f"missing required key; known kinds: {', '.join(kinds.names())}")
    name = check_value(entry["kind"], str, f"{key}.kind")
    try:
        kind = kinds.get(name)
    except LookupError as err:
        raise ConfigError(f"{key}.kind", str(err)) from None
    if kind.dim != dim:
        same = [n for n in kinds.names() if kinds.get(n).dim == dim]
        raise ConfigError(f"{key}.kind", f"obstacle kind {name!r} is {kind.dim}-D and the scenario is {dim}-D "
                          f"(its bounds); {dim}-D kinds: {', '.join(same)}")
    fields = {k: v for k, v in entry.items() if k != "kind"}
    for field in kind.path_fields:
        if isinstance(fields.get(field), str):
            fields[field] = os.path.abspath(os.path.join(base or os.curdir, fields[field]))
    return parse_options(kind, fields, key, reserved=("kind",))
