"""Scenarios: the world a route is planned in (bounds, start, goal, obstacles, search box)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from .errors import ConfigError
from .obstacles import Obstacle
from .options import check_point, check_value, parse_options
from .registry import Registry

__all__ = ["Scenario", "ScenarioEntry", "SCENARIO_KEYS"]

#: The keys of an inline ``[scenario]`` table.
SCENARIO_KEYS = ("name", "description", "bounds", "start", "goal", "control_bounds", "obstacles")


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
    """

    name: str
    bounds: tuple[float, ...]
    start: tuple[float, ...]
    goal: tuple[float, ...]
    obstacles: tuple[Obstacle, ...] = ()
    control_bounds: tuple[float, ...] | None = None
    description: str = ""

    @property
    def search_box(self) -> tuple[float, ...]:
        """The control-point search box: *control_bounds*, or *bounds* when not given."""
        return self.control_bounds or self.bounds

    @property
    def dim(self) -> int:
        """Number of spatial dimensions d: 2 or 3."""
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
                   prefix: str = "scenario", base: str | os.PathLike[str] | None = None) -> Scenario:
        """Parse an inline ``[scenario]`` table; errors name the dotted key under *prefix*. Relative file
        names in obstacles (a mesh's ``file``) are taken relative to the folder *base* (default: the current
        one)."""
        for key in table:
            if key not in SCENARIO_KEYS:
                raise ConfigError(f"{prefix}.{key}", f"unknown key; valid keys here: {', '.join(SCENARIO_KEYS)}")
        for key in ("bounds", "start", "goal"):
            if key not in table:
                raise ConfigError(f"{prefix}.{key}", "missing required key")
        name = check_value(table.get("name", "inline"), str, f"{prefix}.name")
        description = check_value(table.get("description", ""), str, f"{prefix}.description")
        bounds = _box(table["bounds"], f"{prefix}.bounds")
        dim = len(bounds) // 2
        control = _box(table["control_bounds"], f"{prefix}.control_bounds", dim) if "control_bounds" in table \
            else None
        start = _point_in(table["start"], bounds, f"{prefix}.start")
        goal = _point_in(table["goal"], bounds, f"{prefix}.goal")
        if start == goal:
            raise ConfigError(f"{prefix}.goal", "the goal equals the start")
        raw = table.get("obstacles", [])
        if not isinstance(raw, list):
            raise ConfigError(f"{prefix}.obstacles", "expected an array of tables [[scenario.obstacles]]")
        obstacles = tuple(_obstacle(entry, obstacle_kinds, f"{prefix}.obstacles[{i}]", dim, base)
                          for i, entry in enumerate(raw))
        return cls(name=name, bounds=bounds, start=start, goal=goal, obstacles=obstacles,
                   control_bounds=control, description=description)

    def to_dict(self) -> dict[str, Any]:
        """Plain data that :meth:`from_table` reads back (obstacles as tables with their ``kind``)."""
        out: dict[str, Any] = {"name": self.name, "bounds": list(self.bounds), "start": list(self.start),
                               "goal": list(self.goal)}
        if self.description:
            out["description"] = self.description
        if self.control_bounds is not None:
            out["control_bounds"] = list(self.control_bounds)
        out["obstacles"] = [{"kind": ob.name, **_plain(dataclasses.asdict(ob))} for ob in self.obstacles]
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
