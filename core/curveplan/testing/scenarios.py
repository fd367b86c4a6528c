"""The scenarios' contract: :func:`check_scenario`."""

from __future__ import annotations

import numpy as np
import shapely

from ..errors import ConfigError
from ..manager import Plugins, get_plugin_manager
from ..obstacles import Circle, Solid
from ..registry import NAME_PATTERN
from ..scenario import Scenario, ScenarioEntry
from ._common import check_name, fail, shapely_reference


def check_scenario(entry: ScenarioEntry, plugins: Plugins | None = None) -> Scenario:
    """A :class:`~curveplan.ScenarioEntry` with a valid name (parts joined by ``/``) and a one-line description
    whose table parses as a config's ``[scenario] name = ...`` parses it (bounds, start and goal inside them,
    obstacle kinds registered and their fields type-checked); neither start nor goal lies in an obstacle
    (obstacles with an outline, against shapely; solids by their exact test or their mesh).

    :param plugins: the registries to parse with; default: ``get_plugin_manager()`` (entry points included).
    :returns: the parsed scenario.
    """
    who = check_name(entry, "scenario", NAME_PATTERN.pattern)
    if not isinstance(entry, ScenarioEntry):
        fail(who, "must be a curveplan.ScenarioEntry")
    if entry.table.get("name", entry.name) != entry.name:
        fail(who, f"its table names it {entry.table['name']!r}")
    plugins = plugins or get_plugin_manager()
    try:
        scenario = Scenario.from_table({"name": entry.name, **entry.table}, plugins.obstacle_kinds,
                                       base=entry.base or None, map_readers=plugins.map_readers,
                                       robots=plugins.robots)
    except ConfigError as err:
        fail(who, f"does not parse as a config would: {err}")
    for key in ("start", "goal"):
        point = getattr(scenario, key)
        for i, ob in enumerate(scenario.obstacles):
            if isinstance(ob, Solid):
                hit = _solid_holds(ob, point)
            else:
                hit = (isinstance(ob, Circle) or ob.has_outline()) and \
                    shapely.intersects_xy(shapely_reference(ob), *point)
            if hit:
                fail(who, f"the {key} {list(point)} lies inside obstacle {i} ({ob.name})")
    return scenario


def _solid_holds(ob: Solid, point: tuple[float, ...]) -> bool:
    """Whether the solid holds the point: by its exact test, or by its mesh (trimesh's ray test)."""
    if ob.has_exact():
        return bool(ob.contains(*(np.array([v]) for v in point))[0])
    import trimesh

    vertices, faces = ob.mesh(1e-3)
    return bool(trimesh.Trimesh(vertices, faces, process=False).contains(np.array([point]))[0])
