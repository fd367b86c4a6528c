"""Moving AI grid maps (``.map``) and their scenario files (``.scen``): the format of the 2D pathfinding
benchmarks (Sturtevant, "Benchmarks for Grid-Based Pathfinding", 2012; movingai.com/benchmarks/formats.html).

A ``.map`` file is four header lines, ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W
characters: ``.``, ``G`` and ``S`` passable, ``@``, ``O``, ``T`` and ``W`` blocked (out of bounds, trees,
water). A ``.scen`` file is ``version 1`` then one query a line, tab- or space-separated: bucket, map name,
map width, map height, start x, start y, goal x, goal y, optimal length, with x the column and y the row
(row 0 at the top) and the optimal length that of the shortest 8-connected path that cuts no corner.

Cell (x, y) becomes the square ``[x, x + 1] x [H - 1 - y, H - y]`` times the resolution (y grows upwards, so
the map is drawn as the file reads); a query's points are its cells' centres and its length is the optimal
length times the resolution. That 8-connected path is a free polyline through cell centres, so the
any-angle shortest path (:func:`curveplan.shortest_path`) is never longer.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import numpy as np

from curveplan.plugin import MapData, MapFileError, MapQuery, MapReader, check_positive, grid_obstacles

#: The characters of a Moving AI map, and which of them are blocked.
_PASSABLE, _BLOCKED = ".GS", "@OTW"


@dataclasses.dataclass(frozen=True)
class MovingAiOptions:
    """:param resolution: the side of a cell in world units.
    :param scen: the scenario file of queries, relative to the map's folder; default: the map's name with
        ``.scen`` appended (``Berlin_0_256.map.scen``), if there is one."""

    resolution: float = 1.0
    scen: str = ""

    def __post_init__(self) -> None:
        check_positive(self.resolution, "resolution")


class MovingAiReader(MapReader):
    """Moving AI ``.map`` grids, blocked cells merged into polygons with holes, with their ``.scen`` queries."""

    name = "movingai"
    description = "Moving AI grid map (.map; its .scen queries): blocked cells merged into polygons with holes"
    suffixes: ClassVar[tuple[str, ...]] = (".map",)
    Options = MovingAiOptions

    def read(self, path: Path) -> MapData:
        blocked = _grid(path.read_text(encoding="ascii", errors="replace"))
        rows, cols = blocked.shape
        r = self.options.resolution
        scen = path.parent / self.options.scen if self.options.scen else path.with_name(path.name + ".scen")
        queries: tuple[MapQuery, ...] = ()
        if self.options.scen or scen.exists():
            try:
                queries = _queries(scen.read_text(encoding="ascii", errors="replace"), cols, rows, r)
            except MapFileError as err:
                raise MapFileError(f"{scen}: {err}") from None
        return MapData(bounds=(0.0, cols * r, 0.0, rows * r), obstacles=grid_obstacles(blocked, r), queries=queries)


def _grid(text: str) -> np.ndarray:
    """The blocked cells (rows, columns) of a ``.map`` file's text; MapFileError naming the line otherwise."""
    lines = text.splitlines()
    header = [line.split() for line in lines[:4]]
    want = (("type", None), ("height", int), ("width", int), ("map", None))
    sizes = {}
    for number, ((word, kind), got) in enumerate(zip(want, header + [[]] * (4 - len(header))), start=1):
        if not got or got[0] != word or len(got) != (1 if word == "map" else 2):
            shape = f"{word} N" if kind else "type NAME" if word == "type" else word
            raise MapFileError(f"line {number}: expected '{shape}', got {' '.join(got)!r} (not a Moving AI map)")
        if kind is int:
            if not got[1].isdigit() or int(got[1]) == 0:
                raise MapFileError(f"line {number}: expected a positive {word}, got {got[1]!r}")
            sizes[word] = int(got[1])
    height, width = sizes["height"], sizes["width"]
    rows = lines[4:4 + height]
    if len(rows) < height:
        raise MapFileError(f"the header says {height} rows, the file has {len(rows)}")
    for number, row in enumerate(rows, start=5):
        if len(row) != width:
            raise MapFileError(f"line {number}: expected {width} cells, got {len(row)}")
    cells = np.frombuffer("".join(rows).encode("ascii", errors="replace"), dtype=np.uint8).reshape(height, width)
    known = np.isin(cells, np.frombuffer((_PASSABLE + _BLOCKED).encode(), dtype=np.uint8))
    if not known.all():
        r, c = np.argwhere(~known)[0]
        raise MapFileError(f"line {r + 5}, column {c + 1}: unknown cell {chr(cells[r, c])!r} "
                           f"(passable {_PASSABLE}, blocked {_BLOCKED})")
    return np.isin(cells, np.frombuffer(_BLOCKED.encode(), dtype=np.uint8))


def _queries(text: str, cols: int, rows: int, resolution: float) -> tuple[MapQuery, ...]:
    """The queries of a ``.scen`` file for a map of *cols* x *rows* cells."""
    lines = text.splitlines()
    if not lines or lines[0].split()[:1] != ["version"]:
        first = lines[0] if lines else ""
        raise MapFileError(f"line 1: expected 'version 1', got {first!r} (not a Moving AI scenario)")
    out = []
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 9:
            raise MapFileError(f"line {number}: expected 9 fields (bucket, map, width, height, start x, start y, "
                               f"goal x, goal y, optimal length), got {len(fields)}")
        try:
            width, height, sx, sy, gx, gy = (int(v) for v in fields[2:8])
            length = float(fields[8])
        except ValueError:
            raise MapFileError(f"line {number}: expected integers and a length, got {line.strip()!r}") from None
        if (width, height) != (cols, rows):
            raise MapFileError(f"line {number}: the query is for a {width} x {height} map; this one is {cols} x {rows}")
        if not (0 <= sx < cols and 0 <= gx < cols and 0 <= sy < rows and 0 <= gy < rows):
            raise MapFileError(f"line {number}: a point lies outside the map's {cols} x {rows} cells")
        out.append(MapQuery(start=((sx + 0.5) * resolution, (rows - sy - 0.5) * resolution),
                            goal=((gx + 0.5) * resolution, (rows - gy - 0.5) * resolution),
                            length=length * resolution))
    return tuple(out)
