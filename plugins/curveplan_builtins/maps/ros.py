"""Occupancy grids as the ROS map_server writes them: a YAML file naming an image (PGM, PNG, ...) with the
grid's ``resolution`` (metres a pixel), ``origin`` ``[x, y, yaw]`` (the lower-left pixel's corner in the world),
``negate``, ``occupied_thresh`` and ``free_thresh`` (wiki.ros.org/map_server, "YAML format").

A pixel's occupancy is ``p = (255 - v) / 255`` for its value v (the mean of the colour channels, alpha left
out), ``v / 255`` with ``negate: 1``; it is occupied where ``p > occupied_thresh``, free where
``p < free_thresh`` and unknown between, as map_server's trinary mode reads it. Occupied cells, and unknown
ones unless ``[scenario.map_options] unknown = "free"``, are blocked: a route is not planned through space the
map does not know to be free. Blocked cells become polygons with holes (:func:`curveplan.maps.grid_obstacles`).
The YAML is read with PyYAML's ``safe_load``, the image with Pillow.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np

from curveplan.plugin import MapData, MapFileError, MapReader, grid_obstacles


@dataclasses.dataclass(frozen=True)
class RosMapOptions:
    """:param unknown: what the cells between the free and occupied thresholds are."""

    unknown: Literal["blocked", "free"] = "blocked"


class RosMapReader(MapReader):
    """ROS map_server occupancy grids: a YAML with image, resolution, origin and thresholds."""

    name = "ros"
    description = "ROS map_server occupancy grid (.yaml naming a PGM or PNG): blocked cells as polygons with holes"
    suffixes: ClassVar[tuple[str, ...]] = (".yaml", ".yml")
    Options = RosMapOptions

    def read(self, path: Path) -> MapData:
        import yaml

        try:
            meta = yaml.safe_load(path.read_text(encoding="utf-8"))
        except yaml.YAMLError as err:
            raise MapFileError(f"YAML syntax error: {' '.join(str(err).split())}") from None
        except UnicodeDecodeError:
            raise MapFileError("not a text file (a ROS map is a YAML file naming an image)") from None
        if not isinstance(meta, dict):
            raise MapFileError("expected a YAML mapping with image, resolution and origin (a ROS map file)")
        image = _get(meta, "image", str)
        resolution = _get(meta, "resolution", float)
        origin = meta.get("origin")
        if not isinstance(origin, list) or len(origin) != 3 or not all(_number(v) for v in origin):
            raise MapFileError(f"origin: expected [x, y, yaw], got {origin!r}")
        if origin[2] != 0:
            raise MapFileError(f"origin: a rotated map (yaw {origin[2]}) is not supported; the yaw must be 0")
        negate = meta.get("negate", 0)
        if negate not in (0, 1):
            raise MapFileError(f"negate: expected 0 or 1, got {negate!r}")
        occupied = _get(meta, "occupied_thresh", float, 0.65)
        free = _get(meta, "free_thresh", float, 0.196)
        if not resolution > 0.0 or not 0.0 <= free <= occupied <= 1.0:
            raise MapFileError("expected resolution > 0 and 0 <= free_thresh <= occupied_thresh <= 1, got "
                               f"{resolution}, {free}, {occupied}")
        value = _pixels(path.parent / image)
        p = value / 255.0 if negate else (255.0 - value) / 255.0
        blocked = p > occupied
        if self.options.unknown == "blocked":
            blocked |= p >= free
        rows, cols = blocked.shape
        x0, y0 = float(origin[0]), float(origin[1])
        return MapData(bounds=(x0, x0 + cols * resolution, y0, y0 + rows * resolution),
                       obstacles=grid_obstacles(blocked, resolution, (x0, y0)))


def _get(meta: dict[str, Any], key: str, kind: type, default: Any = None) -> Any:
    value = meta.get(key, default)
    if value is None:
        raise MapFileError(f"missing key {key!r}")
    if kind is float and _number(value):
        return float(value)
    if kind is str and isinstance(value, str) and value:
        return value
    raise MapFileError(f"{key}: expected {'a number' if kind is float else 'a file name'}, got {value!r}")


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _pixels(image: Path) -> np.ndarray:
    """The image's grey values (rows, columns) as floats, row 0 at the top."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(image) as img:
            if img.mode in ("L", "1", "I", "F", "I;16"):
                return np.asarray(img.convert("L"), dtype=float)
            if img.mode in ("LA", "La"):
                return np.asarray(img.convert("LA"), dtype=float)[..., 0]
            # colour: the mean of the colour channels; an alpha channel is left out
            return np.asarray(img.convert("RGBA"), dtype=float)[..., :3].mean(axis=2)
    except (UnidentifiedImageError, ValueError, Image.DecompressionBombError) as err:  # Pillow's "not an image"
        raise MapFileError(f"{image}: not an image Pillow can read ({' '.join(str(err).split())})") from None
