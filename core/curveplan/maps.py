"""Map files as scenarios: what a map reader plugin implements and returns, and the grid-to-polygons step the
grid formats share.

A map reader (:class:`MapReader`, contributed through the ``curveplan_register_map_readers`` hook) turns one
file format into a :class:`MapData`: the world's bounds, the blocked region as obstacle records, and the
file's own start/goal queries if it has any. A config names the file with ``[scenario] map = "FILE"``
(relative to the config's folder); the reader is chosen by the file's suffix (:attr:`MapReader.suffixes`) or by
``map_format``, and ``map_options`` is parsed against its ``Options`` like any plugin's. Reads are cached per
process by the file's path, size and modification time and the options, so the cells of a study that share a
map read it once.

Grid formats merge their blocked cells with :func:`grid_obstacles`: one polygon per connected component, its
courtyards as holes, so that a map of thousands of cells is a few dozen obstacles, not thousands.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .errors import ConfigError, CurveplanError, UnknownPluginError
from .obstacles import Obstacle, Polygon
from .options import NoOptions, check_value, parse_options
from .registry import Registry

__all__ = ["MapReader", "MapData", "MapQuery", "MapFileError", "grid_obstacles", "read_map", "parse_queries",
           "expand_queries"]


class MapFileError(CurveplanError):
    """A map file (or a file it names) is not what its format requires; the message says what and where
    (a line number, a key). Readers raise it; curveplan prefixes the file's path and the config key."""


@dataclasses.dataclass(frozen=True)
class MapQuery:
    """A start/goal pair a map file comes with (a Moving AI ``.scen`` line).

    :param start: the start point (world coordinates: a cell's centre for grid formats).
    :param goal: the goal point.
    :param length: the file's reference length for the query in world units, if it gives one (Moving AI's
        optimal 8-connected grid length times the resolution); None otherwise.
    """

    start: tuple[float, float]
    goal: tuple[float, float]
    length: float | None = None


@dataclasses.dataclass(frozen=True)
class MapData:
    """What a map reader returns.

    :param bounds: ``(xmin, xmax, ymin, ymax)`` of the world the map covers.
    :param obstacles: the blocked region as 2-D obstacle records (typically :class:`~curveplan.Polygon` with
        holes).
    :param queries: the file's own start/goal queries, in file order (``[scenario] query = N`` picks one).
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...]
    queries: tuple[MapQuery, ...] = ()


class MapReader:
    """Base class of map readers: one file format each.

    Subclasses set ``name`` (what ``[scenario] map_format`` selects), ``description`` (one line),
    ``suffixes`` (the file-name endings it reads, lower case with the dot, e.g. ``(".map",)``; the longest
    match wins) and ``Options`` (a frozen dataclass of its ``[scenario.map_options]`` keys), and implement
    :meth:`read`.

    :param options: an instance of ``Options``.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    suffixes: ClassVar[tuple[str, ...]] = ()
    Options: ClassVar[type] = NoOptions

    def __init__(self, options: Any = None) -> None:
        self.options = options if options is not None else self.Options()

    def read(self, path: Path) -> MapData:
        """Read the map at *path* (absolute).

        :raises MapFileError: the file is not of the format (wrong header, bad value, a query out of the map).
        :raises OSError: the file (or an image it names) cannot be opened; reported like MapFileError.
        """
        raise NotImplementedError


def grid_obstacles(blocked: np.ndarray, resolution: float = 1.0,
                   origin: tuple[float, float] = (0.0, 0.0)) -> tuple[Polygon, ...]:
    """The blocked cells of an occupancy grid as polygons with holes, one per connected component.

    *blocked* is a bool array (rows, columns) in image order: row 0 is the top of the map. Cell (r, c) covers
    ``x in origin_x + resolution * [c, c + 1]`` and ``y in origin_y + resolution * [rows - 1 - r, rows - r]``
    (y grows upwards, so the map is drawn as the image looks). Cells that touch at a corner only are separate
    components (shapely keeps them apart); a free region enclosed by blocked cells is a hole.

    How: each row's runs of blocked cells, runs of equal columns in consecutive rows merged into one
    rectangle (numpy); the components labelled by ``scipy.ndimage.label`` (4-connected, as shapely joins
    cells); a component of one rectangle is that rectangle, the others the ``shapely.union_all`` of their
    rectangles, ``shapely.simplify(0)`` dropping the collinear vertices the cells' corners leave. A union of
    the cells' own boxes costs 5 to 25 times as much on the street maps measured, and one union of all the
    rectangles at once 5 times as much on a map of 12,000 components (docs/maps.md).
    """
    import shapely  # here, not at the top: `import curveplan` should not load it
    from scipy import ndimage

    blocked = np.asarray(blocked, dtype=bool)
    if blocked.ndim != 2 or not blocked.any():
        return ()
    rows = blocked.shape[0]
    padded = np.zeros((rows, blocked.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = blocked
    step = np.diff(padded, axis=1)
    row, first = np.nonzero(step == 1)
    _, stop = np.nonzero(step == -1)  # row-major order: the k-th run's start and stop
    order = np.lexsort((row, stop, first))  # runs of equal columns together, by row
    row, first, stop = row[order], first[order], stop[order]
    new = np.ones(len(row), dtype=bool)
    new[1:] = (first[1:] != first[:-1]) | (stop[1:] != stop[:-1]) | (row[1:] != row[:-1] + 1)
    head = np.flatnonzero(new)
    top, bottom, left, right = row[head], np.maximum.reduceat(row, head) + 1, first[head], stop[head]
    component = ndimage.label(blocked)[0][top, left]
    order = np.argsort(component, kind="stable")
    top, bottom, left, right, component = top[order], bottom[order], left[order], right[order], component[order]
    (ox, oy), r = origin, float(resolution)
    x0, x1, y0, y1 = ox + r * left, ox + r * right, oy + r * (rows - bottom), oy + r * (rows - top)
    starts = np.flatnonzero(np.r_[True, component[1:] != component[:-1]])
    sizes = np.diff(np.r_[starts, len(component)])
    shapes = np.empty(len(starts), dtype=object)
    alone = starts[sizes == 1]
    shapes[sizes == 1] = shapely.box(x0[alone], y0[alone], x1[alone], y1[alone])
    for k in np.flatnonzero(sizes > 1).tolist():
        span = slice(starts[k], starts[k] + sizes[k])
        shapes[k] = shapely.union_all(shapely.box(x0[span], y0[span], x1[span], y1[span]))
    out = []
    for part in shapely.get_parts(shapely.simplify(shapes, 0.0)):
        exterior = shapely.get_coordinates(part.exterior)[:-1]
        holes = tuple(_ring(shapely.get_coordinates(h)[:-1]) for h in part.interiors)
        out.append(Polygon(vertices=_ring(exterior), holes=holes))
    return tuple(out)


def _ring(coords: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(map(tuple, coords.tolist()))


def parse_queries(text: str, count: int) -> range:
    """The query indices a study writes as ``"start:stop:step"`` (Python's slice, ``"5"`` alone is one
    query) among *count* queries.

    :raises ValueError: not of that form, or an index outside ``[0, count)``.
    """
    parts = text.split(":")
    if len(parts) > 3 or not all(p.strip().lstrip("-").isdigit() or p.strip() == "" for p in parts):
        raise ValueError(f"expected \"start:stop:step\" (or one index), got {text!r}")
    if len(parts) == 1:
        index = int(parts[0])
        if not 0 <= index < count:
            raise ValueError(f"query {index} is out of range: the map has {count} queries (0 to {count - 1})")
        return range(index, index + 1)
    values = [int(p) if p.strip() else None for p in parts]
    picked = range(count)[slice(*values)]
    if len(picked) == 0:
        raise ValueError(f"{text!r} picks no query of the map's {count}")
    return picked


def expand_queries(scenarios: Sequence[Any], readers: Registry[type[MapReader]], base: str | None = None,
                   prefix: str = "study.scenarios") -> list[Any]:
    """A study's ``[[study.scenarios]]`` with each ``{map = "FILE", queries = "0:100:10"}`` entry replaced by
    one scenario table per query it picks (:func:`parse_queries`): the entry's keys, the map file made
    absolute (relative to *base*, the study file's folder), ``query = N`` and the name ``"NAME/query-N"``
    (NAME: the entry's ``name``, default the map file's stem). Other entries are kept as they are.

    :raises ConfigError: ``queries`` without ``map``, with ``query``, ``start`` or ``goal``, not of the form, or
        picking no query of the map; the map cannot be read.
    """
    out: list[Any] = []
    for i, entry in enumerate(scenarios):
        if not isinstance(entry, Mapping) or "queries" not in entry:
            out.append(entry)
            continue
        key = f"{prefix}[{i}]"
        if "map" not in entry:
            raise ConfigError(f"{key}.queries", "only with a map file: give map = \"FILE\" too")
        for other in ("query", "start", "goal"):
            if other in entry:
                raise ConfigError(f"{key}.{other}", "give queries = \"start:stop:step\" or this, not both")
        text = check_value(entry["queries"], str, f"{key}.queries")
        file = os.path.abspath(os.path.join(base or os.curdir, check_value(entry["map"], str, f"{key}.map")))
        options = entry.get("map_options", {})
        if not isinstance(options, Mapping):
            raise ConfigError(f"{key}.map_options", f"expected a table of the map reader's options, got {options!r}")
        _, data = read_map(readers, file, f"{key}.map", format=check_value(entry.get("map_format", ""), str,
                                                                            f"{key}.map_format"),
                           options=options, options_key=f"{key}.map_options")
        try:
            picked = parse_queries(text, len(data.queries))
        except ValueError as err:
            raise ConfigError(f"{key}.queries", f"{file}: {err}") from None
        name = check_value(entry.get("name", Path(file).stem), str, f"{key}.name")
        rest = {k: v for k, v in entry.items() if k != "queries"}
        out.extend({**rest, "map": file, "query": q, "name": f"{name}/query-{q}"} for q in picked)
    return out


def read_map(readers: Registry[type[MapReader]], file: str | os.PathLike[str], key: str, *, format: str = "",
             options: Mapping[str, Any] | None = None, options_key: str = "") -> tuple[MapReader, MapData]:
    """Read a map file with the reader its suffix (or *format*) names, options checked against its
    ``Options``; cached per process.

    :param key: the config key naming the file, for errors.
    :raises ConfigError: no reader for the file, a bad option, or the file cannot be read (the message names
        the file).
    """
    path = Path(file)
    if format:
        try:
            cls = readers.get(format)
        except UnknownPluginError as err:
            raise ConfigError(key.rsplit(".", 1)[0] + ".map_format", str(err)) from None
    else:
        cls = _by_suffix(readers, path, key)
    reader = cls(parse_options(cls.Options, dict(options or {}), options_key))
    try:
        stat = path.stat()
        return reader, _read(reader, path, stat.st_size, stat.st_mtime_ns)
    except MapFileError as err:
        raise ConfigError(key, f"{path}: {err}") from None
    except OSError as err:
        raise ConfigError(key, f"cannot read {err.filename or path}: {err.strerror or err}") from None


def _by_suffix(readers: Registry[type[MapReader]], path: Path, key: str) -> type[MapReader]:
    name = path.name.lower()
    matches = [(len(s), cls) for cls in readers for s in cls.suffixes if name.endswith(s)]
    if not matches:
        known = ", ".join(f"{cls.name} ({' '.join(cls.suffixes)})" for cls in readers) or "none"
        raise ConfigError(key, f"{path}: no map reader takes this file's suffix; readers: {known} "
                          "(or name one with map_format)")
    return max(matches, key=lambda m: m[0])[1]


@functools.lru_cache(maxsize=16)
def _cached(cls: type[MapReader], options: Any, path: Path, size: int, mtime: int) -> MapData:
    return cls(options).read(path)


def _read(reader: MapReader, path: Path, size: int, mtime: int) -> MapData:
    cls: Any = type(reader)  # (a class hashes; the stubs' type[MapReader] does not say so)
    return _cached(cls, reader.options, path, size, mtime)  # options are frozen dataclasses: they hash
