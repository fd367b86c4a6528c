"""The checkers' contract, in 2-D against shapely and in 3-D against the solids' exact formulas:
:func:`check_checker`."""

from __future__ import annotations

from typing import cast

import numpy as np
import shapely

from ..errors import InapplicableError
from ..interfaces import Checker
from ..obstacles import Rectangle, Solid
from ..scenario import Scenario
from ._common import CONTRACT_SCENARIO, check_identity, contract_scenario_3d, fail, shapely_reference


def check_checker(cls: type[Checker], scenario: Scenario = CONTRACT_SCENARIO, points: int = 20000,
                  tolerance: float = 1e-3) -> None:
    """inside (P, m, n) agrees with shapely's exact answer on random points farther than *tolerance* from any
    boundary; distance (P, m, N) is 0 inside, never larger than shapely's distance and close to it;
    pieces_violate is True wherever distance <= radius, and pieces_violate_pairs names exactly its True
    entries; points on a rectangle's edge count as inside (obstacles are closed).

    A checker of 3-D scenarios (``3 in cls.dims``) is also checked (only, if it takes no 2-D scenarios)
    against a 3-D contract scenario (a rotated box, a ball, a cylinder, an L-shaped prism), with the solids'
    exact formulas as the reference (:func:`_check_checker_3d`)."""
    who = check_identity(cls, "checker")
    if cls.compiles_worlds:  # a robot's scene: its plugin's own tests check the answers
        try:
            cls(cls.Options()).compile(scenario)
        except InapplicableError:
            return
        fail(who, "compiles_worlds is set, but it compiled a scenario without a world (scenario.world None)")
    if scenario.dim == 3 or 3 in cls.dims:
        _check_checker_3d(who, cls, scenario if scenario.dim == 3 else contract_scenario_3d(), points // 20,
                          tolerance)
    if scenario.dim == 3 or 2 not in cls.dims:
        return
    model = cls(cls.Options()).compile(scenario)
    m = len(scenario.obstacles)
    if model.n_obstacles != m:
        fail(who, f"n_obstacles is {model.n_obstacles} for {m} obstacles")
    xmin, xmax, ymin, ymax = scenario.bounds
    rng = np.random.default_rng(0)
    pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(points, 2))
    inside = model.inside(pts.reshape(4, -1, 2))
    if inside.shape != (4, m, points // 4) or inside.dtype != bool:
        fail(who, f"inside of (4, {points // 4}, 2) points must be a bool array (4, {m}, {points // 4})")
    inside = inside.transpose(1, 0, 2).reshape(m, -1)
    geoms = [shapely_reference(ob) for ob in scenario.obstacles]
    point_geoms = shapely.points(pts)
    for i, geom in enumerate(geoms):
        ref = shapely.intersects_xy(geom, pts[:, 0], pts[:, 1])
        boundary = geom.boundary
        shapely.prepare(boundary)  # prepared, dwithin searches the circle's 16384 edges by an index
        far = ~shapely.dwithin(boundary, point_geoms, tolerance)  # distance > tolerance, some 300 times faster
        bad = np.flatnonzero((inside[i] != ref) & far)
        if bad.size:
            fail(who, f"inside disagrees with shapely for obstacle {i} ({scenario.obstacles[i].name}) at "
                  f"{pts[bad[0]].tolist()} and {bad.size - 1} more points")
    a = pts[:500].reshape(1, -1, 2)
    b = (pts[:500] + rng.normal(scale=1.0, size=(500, 2))).reshape(1, -1, 2)
    if not model.has_distance:
        return  # a checker without distances supports neither clearance nor verification; that is allowed
    dist = model.distance(a, b)
    if dist.shape != (1, m, 500):
        fail(who, f"distance of (1, 500) segments must be (1, {m}, 500), got {dist.shape}")
    lines = shapely.linestrings(np.stack([a[0], b[0]], axis=1))
    for i, geom in enumerate(geoms):
        true_distance = shapely.distance(lines, geom)
        if np.any(dist[0, i] > true_distance + tolerance):
            fail(who, f"distance to obstacle {i} is larger than the true distance: never allowed "
                  "(verification relies on it)")
        if np.any(dist[0, i] < true_distance - 10 * tolerance):
            fail(who, f"distance to obstacle {i} is far below the true distance")
    radius = np.full(1, 0.05)
    hit = model.pieces_violate(a, b, radius)
    if hit.shape != (1, m, 500) or hit.dtype != bool:
        fail(who, f"pieces_violate of (1, 500) segments must be a bool array (1, {m}, 500)")
    if np.any((dist <= radius[0]) & ~hit):
        fail(who, "pieces_violate must be True wherever distance <= radius (verification relies on it)")
    piece, obstacle = model.pieces_violate_pairs(a, b, radius)
    named = np.zeros_like(hit)
    named[0, obstacle, piece] = True  # P = 1: the flat piece index is the piece
    if not np.array_equal(named, hit):
        fail(who, "pieces_violate_pairs must name exactly the True entries of pieces_violate")
    rect = next((i for i, ob in enumerate(scenario.obstacles) if isinstance(ob, Rectangle)), None)
    if rect is not None:
        ob = scenario.obstacles[rect]
        assert isinstance(ob, Rectangle)  # rect is the index of the first Rectangle
        edge = np.array([[[ob.x[0], (ob.y[0] + ob.y[1]) / 2], [(ob.x[0] + ob.x[1]) / 2, ob.y[1]]]])
        if not model.inside(edge)[0, rect].all():
            fail(who, "points on a rectangle's edge must be inside (obstacles are closed sets)")


def _check_checker_3d(who: str, cls: type[Checker], scenario: Scenario, points: int, tolerance: float) -> None:
    """:func:`check_checker` in 3-D: inside agrees with the solids' ``contains`` away from their surfaces
    (|signed distance| > *tolerance*); a segment's distance is never above the smallest signed distance of
    points along it (the true distance is at most that), and its distance to the nearest obstacle (the
    clearance, which a backend must give within its tolerance; farther obstacles may get lower bounds) is
    not far below the smallest possible one."""
    model = cls(cls.Options()).compile(scenario)
    solids = cast(tuple[Solid, ...], scenario.obstacles)  # the kinds of 3-D scenarios derive from Solid
    m = len(solids)
    if model.n_obstacles != m:
        fail(who, f"n_obstacles is {model.n_obstacles} for {m} obstacles")
    rng = np.random.default_rng(0)
    points -= points % 4
    pts = rng.uniform(scenario.lower, scenario.upper, size=(points, 3))
    inside = model.inside(pts.reshape(4, -1, 3))
    if inside.shape != (4, m, points // 4) or inside.dtype != bool:
        fail(who, f"inside of (4, {points // 4}, 3) points must be a bool array (4, {m}, {points // 4})")
    inside = inside.transpose(1, 0, 2).reshape(m, -1)
    for i, ob in enumerate(solids):
        sdf = np.asarray(ob.signed_distance(*pts.T))
        bad = np.flatnonzero((inside[i] != (sdf <= 0.0)) & (np.abs(sdf) > tolerance))
        if bad.size:
            fail(who, f"inside disagrees with the exact test for obstacle {i} ({ob.name}) at {pts[bad[0]].tolist()} "
                  f"and {bad.size - 1} more points")
    if not model.has_distance:
        return
    a = pts[:60].reshape(-1, 1, 3)  # each segment a route of its own: its clearance must be tight
    b = (pts[:60] + rng.normal(scale=1.0, size=(60, 3))).reshape(-1, 1, 3)
    dist = model.distance(a, b)
    if dist.shape != (60, m, 1):
        fail(who, f"distance of (60, 1) segments must be (60, {m}, 1), got {dist.shape}")
    s = np.linspace(0.0, 1.0, 401)
    along = a + (b - a) * s[None, :, None]  # (60, 401, 3)
    half_step = np.sqrt(((b - a) ** 2).sum(axis=-1))[:, 0] / 800.0
    sampled = np.stack([np.maximum(np.asarray(ob.signed_distance(*along.reshape(-1, 3).T)).reshape(60, -1).min(axis=1),
                                   0.0) for ob in solids], axis=1)  # (60, m)
    for i, ob in enumerate(solids):
        if np.any(dist[:, i, 0] > sampled[:, i] + tolerance):
            fail(who, f"distance to obstacle {i} ({ob.name}) is larger than the true distance: never allowed "
                  "(verification relies on it)")
    if np.any(dist[:, :, 0].min(axis=1) < sampled.min(axis=1) - half_step - 10 * tolerance):
        fail(who, "a segment's distance to the nearest obstacle (its clearance) is far below the true one")
