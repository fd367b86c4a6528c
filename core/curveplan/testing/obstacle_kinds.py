"""The obstacle kinds' contract (:func:`check_obstacle_kind`: the fields, the box, the outline, the exact tests,
a solid's mesh) and the example fields the kit builds a kind from (:func:`sample_fields`)."""

from __future__ import annotations

import dataclasses
import pickle
from typing import Any

import numpy as np
import shapely

from ..errors import ConfigError
from ..obstacles import Obstacle, Solid
from ..options import parse_options
from ..scenario import Scenario
from ._common import check_name, fail


def check_obstacle_kind(cls: type[Obstacle], **fields: Any) -> Obstacle:
    """A dataclass deriving from :class:`~curveplan.Obstacle` (so frozen), built from config-like *fields* with the
    type checks of a config, that reads back what ``Scenario.to_dict`` writes and pickles. Its ``bbox()`` is a
    proper box; its ``outline(tolerance)``, if it has one, is a simple ring with area, first vertex not
    repeated, within *tolerance* of a much finer outline of its own, and held by the box, which is tight around
    it; its ``contains(x, y)``, if it has one, agrees with the polygon of the fine outline on random points
    (away from the boundary) and holds no point outside the box. (An outline that ignores its tolerance
    altogether is caught only through ``contains``, the one reference independent of the outline.)

    :param fields: the keys of a ``[[scenario.obstacles]]`` table of this kind, without ``kind``.
    :returns: the obstacle built from *fields*.
    """
    who = check_name(cls, "obstacle kind")
    if not (isinstance(cls, type) and issubclass(cls, Obstacle) and dataclasses.is_dataclass(cls)):
        fail(who, "must be a dataclass deriving from curveplan.Obstacle")
    try:
        ob = parse_options(cls, fields, cls.name)
        world: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] = (  # bounds, start, goal
            ((0.0, 1.0, 0.0, 1.0), (0.0, 0.0), (1.0, 1.0)) if cls.dim == 2 else
            ((0.0, 1.0) * 3, (0.0,) * 3, (1.0,) * 3))
        plain = Scenario("contract", *world, (ob,)).to_dict()["obstacles"][0]
        again = parse_options(cls, {k: v for k, v in plain.items() if k != "kind"}, cls.name)
    except (ConfigError, TypeError) as err:
        fail(who, f"does not build from and read back its fields {fields} (field types must be config types): "
              f"{err}")
    if again != ob:
        fail(who, "reads back another obstacle from what Scenario.to_dict writes")
    try:
        if pickle.loads(pickle.dumps(ob)) != ob:
            fail(who, "a pickled copy differs from the obstacle")
    except (pickle.PicklingError, TypeError, AttributeError) as err:
        fail(who, f"does not pickle (runs in worker processes need it): {err}")
    if isinstance(ob, Solid):
        _check_solid(who, ob)
        return ob
    box = np.asarray(ob.bbox(), dtype=float)
    if box.shape != (4,) or not np.all(np.isfinite(box)) or not (box[0] < box[1] and box[2] < box[3]):
        fail(who, f"bbox() must be finite (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax, got {box}")
    size = float(np.hypot(box[1] - box[0], box[3] - box[2]))
    fine = _check_outline(who, ob, box, size) if cls.has_outline() else None
    if callable(getattr(ob, "contains", None)):
        _check_contains(who, ob, box, size, fine)
    return ob


def _check_solid(who: str, ob: Solid) -> None:
    """A solid's checks: a proper 3-D box; a watertight mesh with volume that holds the box within its
    tolerance and lies in the box grown by it; if the kind has exact tests, ``contains`` is ``signed_distance
    <= 0``, holds no point outside the box or outside the mesh, and the signed distance agrees with
    trimesh's distance to the mesh within the mesh's tolerance."""
    import trimesh

    box = np.asarray(ob.bbox(), dtype=float)
    lo, hi = box[0::2], box[1::2]
    if box.shape != (6,) or not np.all(np.isfinite(box)) or not np.all(lo < hi):
        fail(who, f"bbox() must be finite (xmin, xmax, ymin, ymax, zmin, zmax), each min below its max, got {box}")
    size = float(np.linalg.norm(hi - lo))
    tol = 1e-2 * size
    vertices, faces = ob.mesh(tol)
    mesh = trimesh.Trimesh(np.asarray(vertices, dtype=float), np.asarray(faces), process=False)
    if not mesh.is_watertight or not mesh.volume > 0:
        fail(who, f"mesh({tol:.3g}) must be watertight and outward-oriented with a volume, got "
              f"watertight={mesh.is_watertight}, volume={mesh.volume:.3g}")
    if np.any(mesh.bounds[0] > lo + 1e-9 * size) or np.any(mesh.bounds[1] < hi - 1e-9 * size) or \
            np.any(mesh.bounds[0] < lo - tol) or np.any(mesh.bounds[1] > hi + tol):
        fail(who, f"mesh({tol:.3g}) bounds {mesh.bounds.tolist()} do not hold bbox() {box.tolist()} within the "
              "tolerance")
    if not ob.has_exact():
        return
    rng = np.random.default_rng(0)
    pts = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (400, 3))
    inside, sdf = np.asarray(ob.contains(*pts.T)), np.asarray(ob.signed_distance(*pts.T))
    if inside.shape != (400,) or inside.dtype != bool or sdf.shape != (400,):
        fail(who, "contains(x, y, z) and signed_distance(x, y, z) of 400 points must be arrays (400,), bool and float")
    if np.any(inside != (sdf <= 0.0)):
        fail(who, f"contains() disagrees with signed_distance() <= 0 at {pts[inside != (sdf <= 0.0)][0].tolist()}")
    if np.any(inside & ((pts < lo) | (pts > hi)).any(axis=1)):
        fail(who, "contains() holds a point outside bbox()")
    if np.any(inside & ~mesh.contains(pts)):
        fail(who, f"mesh({tol:.3g}) does not contain every point that contains() holds")
    reference = -trimesh.proximity.signed_distance(mesh, pts)  # trimesh: positive inside
    worst = float(np.abs(sdf - reference).max())
    if worst > tol + 1e-9 * size:
        fail(who, f"signed_distance() differs from the distance to mesh({tol:.3g}) by {worst:.3g}")


def _check_outline(who: str, ob: Obstacle, box: np.ndarray, size: float) -> np.ndarray:
    """The outline's checks; returns the fine ring (within 1e-5 of the obstacle's size of the boundary)."""
    rings = {}
    for tolerance in (1e-3 * size, 1e-5 * size):
        ring = np.asarray(ob.outline(tolerance), dtype=float)
        if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 3 or not np.all(np.isfinite(ring)):
            fail(who, f"outline({tolerance:.3g}) must be finite vertices (N, 2), N >= 3, got shape {ring.shape}")
        if np.array_equal(ring[0], ring[-1]):
            fail(who, f"outline({tolerance:.3g}) repeats its first vertex at the end (the ring closes itself)")
        linear = shapely.linearrings(ring)
        if not shapely.is_simple(linear) or not shapely.area(shapely.polygons(linear)) > 0.0:
            fail(who, f"outline({tolerance:.3g}) is not a simple ring with an area (it crosses itself or is flat)")
        rings[tolerance] = ring
    (coarse_tol, coarse), (fine_tol, fine) = rings.items()
    stray = shapely.distance(shapely.linearrings(coarse), shapely.points(fine)).max()
    if stray > coarse_tol + 2 * fine_tol:
        fail(who, f"outline({coarse_tol:.3g}) strays {stray:.3g} from the boundary (a finer outline): more than "
              "its tolerance")
    low, high = fine.min(axis=0), fine.max(axis=0)
    slack = fine_tol + 1e-12 * size
    if np.any(box[[0, 2]] > low + slack) or np.any(box[[1, 3]] < high - slack):
        fail(who, f"bbox() {box.tolist()} does not hold the outline (bounds {[low[0], high[0], low[1], high[1]]})")
    if np.any(box[[0, 2]] < low - coarse_tol) or np.any(box[[1, 3]] > high + coarse_tol):
        fail(who, f"bbox() {box.tolist()} is loose: more than {coarse_tol:.3g} beyond the outline's bounds "
              f"{[low[0], high[0], low[1], high[1]]}")
    return fine


def _check_contains(who: str, ob: Any, box: np.ndarray, size: float, fine: np.ndarray | None) -> None:
    rng = np.random.default_rng(0)
    grow = 0.1 * np.array([box[0] - box[1], box[1] - box[0], box[2] - box[3], box[3] - box[2]])
    x = rng.uniform(box[0] + grow[0], box[1] + grow[1], 4000)
    y = rng.uniform(box[2] + grow[2], box[3] + grow[3], 4000)
    inside = np.asarray(ob.contains(x, y))
    if inside.shape != x.shape or inside.dtype != bool:
        fail(who, f"contains(x, y) of 4000 points must be a bool array (4000,), got {inside.dtype} {inside.shape}")
    out = inside & ((x < box[0]) | (x > box[1]) | (y < box[2]) | (y > box[3]))
    if out.any():
        fail(who, f"contains() holds {[x[out][0], y[out][0]]}, outside bbox() {box.tolist()}")
    if fine is None:
        return
    polygon = shapely.polygons(fine)
    far = shapely.distance(shapely.boundary(polygon), shapely.points(x, y)) > 1e-4 * size
    bad = np.flatnonzero((inside != shapely.intersects_xy(polygon, x, y)) & far)
    if bad.size:
        fail(who, f"contains() disagrees with the polygon of its outline at {[x[bad[0]], y[bad[0]]]} and "
              f"{bad.size - 1} more points")


#: Candidate values the kit tries for a required field of an obstacle kind, by its type, in the unit square
#: (or cube) the kit's scenario spans: small positive numbers, points, intervals, a triangle.
_SAMPLES: dict[str, tuple[Any, ...]] = {
    "float": (0.25, 0.1, 1.0),
    "int": (3, 1),
    "bool": (False, True),
    "str": ("a",),
    "floats": ("point", (0.25, 0.75), (0.25, 0.25, 0.75, 0.75)),
    "points": (((0.25, 0.25), (0.75, 0.25), (0.5, 0.75)),),
}


def sample_fields(cls: type[Obstacle]) -> dict[str, Any]:
    """Config-like fields that build an obstacle of kind *cls*, for its contract check when no registered
    scenario uses the kind: its defaults, and for each required field the first of a few candidates of the
    field's type (small numbers, a point, an interval, a triangle: :data:`_SAMPLES`) with which the kind
    builds, field by field in declaration order. A kind whose fields none of them fit (a file name, say) is
    checked with ``check_obstacle_kind(cls, **fields)`` by its author.

    :raises AssertionError: no combination of candidates builds the kind; the message says which fields.
    """
    import itertools
    import typing

    from ..options import option_fields

    required = [(key, tp) for key, (tp, default) in option_fields(cls).items() if default is dataclasses.MISSING]
    point = (0.5,) * cls.dim
    choices = []
    for _, tp in required:
        args = [a for a in typing.get_args(tp) if a is not type(None) and a is not Ellipsis]
        if typing.get_origin(tp) is tuple and args and typing.get_origin(args[0]) is tuple:
            kind = "points"
        elif typing.get_origin(tp) is tuple:
            kind = "floats" if args and args[0] in (float, int) else "str"
        elif typing.get_origin(tp) is typing.Literal:
            choices.append(typing.get_args(tp))
            continue
        else:
            kind = getattr(tp, "__name__", "str")
        choices.append(tuple(point if v == "point" else v for v in _SAMPLES.get(kind, _SAMPLES["str"])))
    for combination in itertools.islice(itertools.product(*choices), 4096):
        fields = {key: value for (key, _), value in zip(required, combination)}
        try:
            parse_options(cls, fields, cls.name)
        except (ConfigError, TypeError, ValueError):
            continue
        return fields
    fail(f"obstacle kind {cls.name!r}", f"the kit cannot build an example of its required fields "
          f"{[k for k, _ in required]}; check it with check_obstacle_kind(cls, **fields) and fields of your own")
