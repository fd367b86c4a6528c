"""GeoJSON (RFC 7946) polygons and multipolygons, holes included, as obstacles: each polygon part one
:class:`curveplan.Polygon` with its holes.

The file is a FeatureCollection, a Feature or a bare geometry; every geometry must be a Polygon or a
MultiPolygon (a GeometryCollection of them too): a point or a line blocks no area, so it is refused rather
than dropped. Coordinates are taken as planar x, y as they stand (GeoJSON's are longitude and latitude:
project them first for lengths in metres). The bounds are the polygons' box grown by ``margin`` times its
larger side on every side, unless the config gives ``bounds``. Parsed with shapely's ``from_geojson`` after
the standard library's ``json`` (whose error names the line); each polygon must be valid
(``shapely.is_valid``).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from curveplan import Polygon
from curveplan.plugin import MapData, MapFileError, MapReader, require_range

if TYPE_CHECKING:
    import shapely

_AREAS = ("Polygon", "MultiPolygon")


@dataclasses.dataclass(frozen=True)
class GeoJsonOptions:
    """:param margin: the free border around the polygons' box, as a fraction of the box's larger side."""

    margin: float = 0.05

    def __post_init__(self) -> None:
        require_range(self.margin, "margin", 0.0)


class GeoJsonReader(MapReader):
    """GeoJSON Polygon and MultiPolygon geometries (with holes) as polygon obstacles."""

    name = "geojson"
    description = "GeoJSON polygons and multipolygons, holes included (.geojson, .json)"
    suffixes: ClassVar[tuple[str, ...]] = (".geojson", ".json")
    Options = GeoJsonOptions

    def read(self, path: Path) -> MapData:
        import shapely

        text = path.read_text(encoding="utf-8", errors="replace")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise MapFileError(f"JSON syntax error: {err}") from None
        geometries = list(_geometries(data))
        if not geometries:
            raise MapFileError("no Polygon or MultiPolygon geometry")
        obstacles = []
        for where, geometry in geometries:
            try:
                shape = shapely.from_geojson(json.dumps(geometry))
            except shapely.errors.GEOSException as err:
                raise MapFileError(f"{where}: not a GeoJSON geometry: {err}") from None
            for k, part in enumerate(shapely.get_parts(shape)):
                if part.is_empty:
                    continue
                if not part.is_valid:
                    raise MapFileError(f"{where}{f' part {k}' if len(shapely.get_parts(shape)) > 1 else ''}: "
                                       f"invalid polygon: {shapely.is_valid_reason(part)}")
                holes = tuple(_ring(ring) for ring in part.interiors)
                obstacles.append(Polygon(vertices=_ring(part.exterior), holes=holes))
        if not obstacles:
            raise MapFileError("every polygon is empty")
        xmin, ymin, xmax, ymax = shapely.total_bounds([shapely.Polygon(ob.vertices) for ob in obstacles])
        pad = self.options.margin * max(xmax - xmin, ymax - ymin)
        return MapData(bounds=(float(xmin - pad), float(xmax + pad), float(ymin - pad), float(ymax + pad)),
                       obstacles=tuple(obstacles))


def _geometries(data: object, where: str = "the file") -> Iterator[tuple[str, dict[str, Any]]]:
    """(place, geometry dict) of every geometry in a GeoJSON object; MapFileError for a non-area geometry."""
    if not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise MapFileError(f"{where}: expected a GeoJSON object with a \"type\"")
    kind = data["type"]
    if kind == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise MapFileError(f"{where}: a FeatureCollection needs a \"features\" array")
        for i, feature in enumerate(features):
            yield from _geometries(feature, f"feature {i}")
    elif kind == "Feature":
        if data.get("geometry") is not None:
            yield from _geometries(data["geometry"], where)
    elif kind == "GeometryCollection":
        for i, geometry in enumerate(data.get("geometries") or []):
            yield from _geometries(geometry, f"{where} geometry {i}")
    elif kind in _AREAS:
        yield where, data
    else:
        raise MapFileError(f"{where}: a {kind} is not an area; only Polygon and MultiPolygon geometries block")


def _ring(ring: shapely.LinearRing) -> tuple[tuple[float, ...], ...]:
    import shapely

    coords = np.asarray(shapely.get_coordinates(ring))[:-1]  # the closing vertex repeats the first
    return tuple(map(tuple, coords.tolist()))
