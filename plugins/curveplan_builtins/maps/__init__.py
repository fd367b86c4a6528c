"""Plugin: the built-in map readers, Moving AI grids (``.map`` with ``.scen`` queries), ROS map_server
occupancy grids (a YAML naming a PGM or PNG image) and GeoJSON polygons."""

from __future__ import annotations

import curveplan
from curveplan.plugin import MapReader

from .geojson import GeoJsonReader
from .movingai import MovingAiReader
from .ros import RosMapReader


@curveplan.hookimpl
def curveplan_register_map_readers() -> list[type[MapReader]]:
    return [MovingAiReader, RosMapReader, GeoJsonReader]
