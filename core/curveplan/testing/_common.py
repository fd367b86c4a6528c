"""What the contract checks share: the contract scenarios, the failure message, the checks of a contribution's
name and description, a seeded random population and the shapely reference of a 2-D obstacle."""

from __future__ import annotations

import re
from typing import Any, NoReturn

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from ..interfaces import Checker, ConstraintHandler, Optimizer, PathFamily
from ..manager import get_plugin_manager
from ..obstacles import Circle, Polygon, Rectangle
from ..scenario import Scenario

#: The scenario the checks use unless given another: one obstacle of each basic kind.
CONTRACT_SCENARIO = Scenario(
    name="contract", bounds=(0.0, 10.0, 0.0, 10.0), start=(0.5, 1.0), goal=(9.0, 8.5),
    obstacles=(Rectangle(x=(2.0, 3.5), y=(1.5, 4.0)), Circle(center=(5.0, 5.0), radius=1.2),
               Polygon(vertices=((6.0, 1.0), (8.5, 2.0), (7.0, 4.0))),
               Polygon(vertices=((1.0, 6.0), (3.0, 6.0), (3.0, 7.0), (2.0, 7.0), (2.0, 9.0), (1.0, 9.0)))),
)


#: The 3-D scenario the path families' contract also runs on (families that take 3-D scenes).
CONTRACT_SCENARIO_3D = Scenario(
    name="contract-3d", bounds=(0.0, 10.0, 0.0, 10.0, 0.0, 5.0), start=(0.5, 1.0, 0.5), goal=(9.0, 8.5, 4.0))


def contract_scenario_3d() -> Scenario:
    """The 3-D scenario of the checkers' contract: one solid of each primitive kind (a rotated box, a ball, a
    cylinder, an L-shaped prism), built through the registered kinds (they are a built-in plugin's, not core's)."""
    kinds = get_plugin_manager(autoload=False).obstacle_kinds
    table = {"name": "contract-3d", "bounds": [0.0, 10.0, 0.0, 10.0, 0.0, 10.0], "start": [0.5, 0.5, 0.5],
             "goal": [9.5, 9.5, 9.5], "obstacles": [
                 {"kind": "box", "min": [2.0, 1.5, 1.0], "max": [3.5, 4.0, 5.0], "rotation": [10.0, 20.0, 30.0]},
                 {"kind": "sphere", "center": [5.0, 5.0, 5.0], "radius": 1.2},
                 {"kind": "cylinder", "center": [7.5, 2.5], "radius": 1.0, "zmin": 2.0, "zmax": 7.0},
                 {"kind": "prism", "vertices": [[1.0, 6.0], [3.0, 6.0], [3.0, 7.0], [2.0, 7.0], [2.0, 9.0],
                                                [1.0, 9.0]], "zmin": 3.0, "zmax": 8.0}]}
    return Scenario.from_table(table, kinds)


def fail(who: str, what: str) -> NoReturn:
    raise AssertionError(f"{who}: {what}")


def check_name(item: Any, kind: str, pattern: str = r"[a-z0-9][a-z0-9_\-]*") -> str:
    """*kind* and the item's name, for messages, once the name and the one-line description are valid."""
    who = f"{kind} {getattr(item, 'name', item)!r}"
    name, description = getattr(item, "name", None), getattr(item, "description", None)
    if not isinstance(name, str) or not re.fullmatch(pattern, name):
        fail(who, f"name {name!r} must be lowercase letters, digits, '-' or '_'"
              + (" (parts joined by '/')" if "/" in pattern else ""))
    if not isinstance(description, str) or not description.strip() or "\n" in description.strip():
        fail(who, "needs a one-line description")
    return who


def check_identity(cls: type[PathFamily | Checker | Optimizer | ConstraintHandler], kind: str) -> str:
    who = check_name(cls, kind)
    try:
        cls.Options()
    except Exception as err:  # noqa: BLE001 - any failure here is the plugin's
        fail(who, f"Options() must build with its defaults: {err}")
    return who


def random_population(lower: np.ndarray, upper: np.ndarray, size: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(lower, upper, size=(size, lower.size))


def shapely_reference(ob: Any) -> BaseGeometry:
    if isinstance(ob, Circle):
        return shapely.Point(ob.center).buffer(ob.radius, quad_segs=4096)
    return shapely.Polygon(ob.outline(1e-6))
