"""Conformance checks for plugin authors: does a path family, checker, optimizer or constraint handler keep
curveplan's contracts? curveplan runs them over every registered plugin (tests/test_contracts.py); a
third-party plugin's test suite calls them on its own classes::

    from curveplan.testing import check_optimizer

    def test_my_optimizer_keeps_the_contract():
        check_optimizer(MyOptimizer)

Each function raises AssertionError with a message naming the plugin and what it broke, and returns None
when all is well. They need no test runner, only numpy and shapely (the reference for checkers).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import pickle
import re
from collections.abc import Callable
from typing import Any, NoReturn, cast

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .errors import ConfigError, InapplicableError
from .interfaces import Checker, Command, ConstraintHandler, Optimizer, PathFamily
from .manager import Plugins, get_plugin_manager
from .obstacles import Circle, Obstacle, Polygon, Rectangle, Solid
from .options import parse_options
from .registry import NAME_PATTERN
from .result import OptimizeResult
from .scenario import Scenario, ScenarioEntry
from .search import Budget, Search

__all__ = ["CONTRACT_SCENARIO", "check_path_family", "check_checker", "check_optimizer", "check_constraint",
           "check_obstacle_kind", "sample_fields", "check_scenario", "check_command", "ContractCase", "contract_cases"]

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


def _contract_scenario_3d() -> Scenario:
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


def _fail(who: str, what: str) -> NoReturn:
    raise AssertionError(f"{who}: {what}")


def _check_name(item: Any, kind: str, pattern: str = r"[a-z0-9][a-z0-9_\-]*") -> str:
    """*kind* and the item's name, for messages, once the name and the one-line description are valid."""
    who = f"{kind} {getattr(item, 'name', item)!r}"
    name, description = getattr(item, "name", None), getattr(item, "description", None)
    if not isinstance(name, str) or not re.fullmatch(pattern, name):
        _fail(who, f"name {name!r} must be lowercase letters, digits, '-' or '_'"
              + (" (parts joined by '/')" if "/" in pattern else ""))
    if not isinstance(description, str) or not description.strip() or "\n" in description.strip():
        _fail(who, "needs a one-line description")
    return who


def _check_identity(cls: type[PathFamily | Checker | Optimizer | ConstraintHandler], kind: str) -> str:
    who = _check_name(cls, kind)
    try:
        cls.Options()
    except Exception as err:  # noqa: BLE001 - any failure here is the plugin's
        _fail(who, f"Options() must build with its defaults: {err}")
    return who


def _population(lower: np.ndarray, upper: np.ndarray, size: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(lower, upper, size=(size, lower.size))


def check_path_family(cls: type[PathFamily], scenario: Scenario | None = None, samples: int = 101) -> None:
    """Shapes (P, n, d); the curve runs from start to goal; the length is at least the straight distance and
    matches the sum of chords of a fine sampling; the first and second derivatives match central differences
    of the points; the curvature is finite and non-negative; evaluation is deterministic and the same for a row
    alone as within a population; where the family has an acceleration bound (``has_acceleration_bound``),
    it is never below |P''| sampled finely on random routes; ``fit`` of one of its routes gives that route
    back.

    :param scenario: the scenario to check on; default: :data:`CONTRACT_SCENARIO`, and also
        :data:`CONTRACT_SCENARIO_3D` for a family whose ``dims`` include 3.
    """
    who = _check_identity(cls, "path family")
    if scenario is not None:
        _check_family_on(who, cls, scenario, samples)
        return
    _check_family_on(who, cls, CONTRACT_SCENARIO, samples)
    if 3 in cls.dims:
        _check_family_on(who, cls, CONTRACT_SCENARIO_3D, samples)


def _check_family_on(who: str, cls: type[PathFamily], scenario: Scenario, samples: int) -> None:
    family = cls(scenario, cls.Options(), samples=samples)
    k, d = family.n_var, scenario.dim
    if family.lower.shape != (k,) or family.upper.shape != (k,) or not np.all(family.lower <= family.upper):
        _fail(who, f"bounds must be two arrays of shape ({k},) with lower <= upper")
    X = _population(family.lower, family.upper, 7, 0)
    pts = family.points(X)
    if pts.shape != (7, samples, d):
        _fail(who, f"points of 7 routes at {samples} samples in {d}-D: expected shape (7, {samples}, {d}), got "
              f"{pts.shape}")
    if not np.allclose(pts[:, 0], scenario.start, atol=1e-9) or not np.allclose(pts[:, -1], scenario.goal, atol=1e-9):
        _fail(who, "every route must start at the scenario's start and end at its goal")
    if not np.array_equal(family.points(X), pts) or not np.allclose(family.points(X[3]), pts[3:4], rtol=1e-12):
        _fail(who, "points must be deterministic and the same for a row alone as within a population")
    length = family.length(X)
    straight = float(np.linalg.norm(np.subtract(scenario.goal, scenario.start)))
    if length.shape != (7,) or np.any(length < straight * (1 - 1e-9)):
        _fail(who, "lengths must be (P,) and at least the straight start-goal distance")
    fine = family.points(X, np.linspace(0.0, 1.0, 20001))
    chords = np.sqrt((np.diff(fine, axis=1) ** 2).sum(axis=-1)).sum(axis=1)
    if not np.allclose(length, chords, rtol=1e-3):
        _fail(who, f"length (Simpson at {samples} samples) strays from the chord length of a fine sampling "
              f"by more than 0.1%: {length} against {chords}")
    t = np.linspace(0.1, 0.9, 9)
    for order, h, differences in ((1, 1e-5, _first_differences), (2, 1e-4, _second_differences)):
        reference = differences(family.points(X, np.concatenate([t - h, t, t + h])), h)
        if not np.allclose(family.derivative(X, t, order), reference, rtol=1e-4, atol=1e-4 * straight):
            _fail(who, f"the {'first' if order == 1 else 'second'} derivative disagrees with central differences "
                  "of the points")
    kappa = family.curvature(X, t)
    if kappa.shape != (7, t.size) or np.any(kappa < 0) or np.any(np.isnan(kappa)):
        _fail(who, "curvature must be (P, n), non-negative and never NaN")
    if cls.has_acceleration_bound:
        _check_acceleration_bound(who, family, X, straight)
    _check_fit(who, family, straight)


def _check_fit(who: str, family: PathFamily, straight: float) -> None:
    """``fit`` (what ``init = "shortest-path"`` uses) gives back decision variables within the bounds whose
    curve is the family's own route it was given, sampled as a polyline: within 1e-3 of the start-goal
    distance in the (discrete, dense) Hausdorff distance. The route is a moderate one: the shortest of 64
    random routes."""
    from scipy.spatial import cKDTree

    X = _population(family.lower, family.upper, 64, 1)
    x = X[int(np.argmin(family.length(X)))]
    t = np.linspace(0.0, 1.0, 2001)
    route = family.points(x, t)[0]
    fitted = np.asarray(family.fit(route), dtype=float)
    if fitted.shape != (family.n_var,) or np.any(fitted < family.lower) or np.any(fitted > family.upper):
        _fail(who, f"fit must return ({family.n_var},) decision variables within the bounds, got {fitted.shape}")
    again = family.points(fitted, t)[0]
    gap = max(np.max(cKDTree(route).query(again)[0]), np.max(cKDTree(again).query(route)[0]))
    if gap > 1e-3 * straight:
        _fail(who, f"fit of the family's own route strays {gap:.3g} from it (Hausdorff; more than 1e-3 of the "
              "start-goal distance)")


def _first_differences(points: np.ndarray, h: float) -> np.ndarray:
    """Central first differences at the middle third of points (P, 3n, d) taken at t - h, t, t + h."""
    before, _, after = np.split(points, 3, axis=1)
    return (after - before) / (2 * h)


def _second_differences(points: np.ndarray, h: float) -> np.ndarray:
    """Central second differences at the middle third of points (P, 3n, d) taken at t - h, t, t + h."""
    before, at, after = np.split(points, 3, axis=1)
    return (after - 2 * at + before) / h**2


def _check_acceleration_bound(who: str, family: PathFamily, X: np.ndarray, straight: float) -> None:
    """The bound (P,) is at least |P''| everywhere on [0, 1]. The reference is second differences of the points
    on a fine grid: each is a weighted mean of P'' over its two steps, so it never exceeds the true maximum."""
    try:
        bound = family.acceleration_bound(X)
    except ValueError as err:  # not one number per route
        _fail(who, str(err))
    if not np.all(np.isfinite(bound)):
        _fail(who, f"_acceleration_bound must be finite, got {bound}")
    steps = 4000
    pts = family.points(X, np.linspace(0.0, 1.0, steps + 1))
    second = (pts[:, 2:] - 2 * pts[:, 1:-1] + pts[:, :-2]) * steps**2
    sampled = np.sqrt((second**2).sum(axis=-1)).max(axis=1)
    low = np.flatnonzero(bound * (1 + 1e-6) + 1e-6 * straight < sampled)
    if low.size:
        p = int(low[0])
        _fail(who, f"_acceleration_bound {bound[p]:.6g} is below |P''| = {sampled[p]:.6g} sampled on route {p} "
              "(it must bound |P''(t)| over all of [0, 1]: verification relies on it)")


def check_checker(cls: type[Checker], scenario: Scenario = CONTRACT_SCENARIO, points: int = 20000,
                  tolerance: float = 1e-3) -> None:
    """inside (P, m, n) agrees with shapely's exact answer on random points farther than *tolerance* from any
    boundary; distance (P, m, N) is 0 inside, never larger than shapely's distance and close to it;
    pieces_violate is True wherever distance <= radius, and pieces_violate_pairs names exactly its True
    entries; points on a rectangle's edge count as inside (obstacles are closed).

    A checker of 3-D scenarios (``3 in cls.dims``) is also checked (only, if it takes no 2-D scenarios)
    against a 3-D contract scenario (a rotated box, a ball, a cylinder, an L-shaped prism), with the solids'
    exact formulas as the reference (:func:`_check_checker_3d`)."""
    who = _check_identity(cls, "checker")
    if cls.compiles_worlds:  # a robot's scene: its plugin's own tests check the answers
        try:
            cls(cls.Options()).compile(scenario)
        except InapplicableError:
            return
        _fail(who, "compiles_worlds is set, but it compiled a scenario without a world (scenario.world None)")
    if scenario.dim == 3 or 3 in cls.dims:
        _check_checker_3d(who, cls, scenario if scenario.dim == 3 else _contract_scenario_3d(), points // 20,
                          tolerance)
    if scenario.dim == 3 or 2 not in cls.dims:
        return
    model = cls(cls.Options()).compile(scenario)
    m = len(scenario.obstacles)
    if model.n_obstacles != m:
        _fail(who, f"n_obstacles is {model.n_obstacles} for {m} obstacles")
    xmin, xmax, ymin, ymax = scenario.bounds
    rng = np.random.default_rng(0)
    pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(points, 2))
    inside = model.inside(pts.reshape(4, -1, 2))
    if inside.shape != (4, m, points // 4) or inside.dtype != bool:
        _fail(who, f"inside of (4, {points // 4}, 2) points must be a bool array (4, {m}, {points // 4})")
    inside = inside.transpose(1, 0, 2).reshape(m, -1)
    geoms = [_reference(ob) for ob in scenario.obstacles]
    point_geoms = shapely.points(pts)
    for i, geom in enumerate(geoms):
        ref = shapely.intersects_xy(geom, pts[:, 0], pts[:, 1])
        boundary = geom.boundary
        shapely.prepare(boundary)  # prepared, dwithin searches the circle's 16384 edges by an index
        far = ~shapely.dwithin(boundary, point_geoms, tolerance)  # distance > tolerance, some 300 times faster
        bad = np.flatnonzero((inside[i] != ref) & far)
        if bad.size:
            _fail(who, f"inside disagrees with shapely for obstacle {i} ({scenario.obstacles[i].name}) at "
                  f"{pts[bad[0]].tolist()} and {bad.size - 1} more points")
    a = pts[:500].reshape(1, -1, 2)
    b = (pts[:500] + rng.normal(scale=1.0, size=(500, 2))).reshape(1, -1, 2)
    if not model.has_distance:
        return  # a checker without distances supports neither clearance nor verification; that is allowed
    dist = model.distance(a, b)
    if dist.shape != (1, m, 500):
        _fail(who, f"distance of (1, 500) segments must be (1, {m}, 500), got {dist.shape}")
    lines = shapely.linestrings(np.stack([a[0], b[0]], axis=1))
    for i, geom in enumerate(geoms):
        true_distance = shapely.distance(lines, geom)
        if np.any(dist[0, i] > true_distance + tolerance):
            _fail(who, f"distance to obstacle {i} is larger than the true distance: never allowed "
                  "(verification relies on it)")
        if np.any(dist[0, i] < true_distance - 10 * tolerance):
            _fail(who, f"distance to obstacle {i} is far below the true distance")
    radius = np.full(1, 0.05)
    hit = model.pieces_violate(a, b, radius)
    if hit.shape != (1, m, 500) or hit.dtype != bool:
        _fail(who, f"pieces_violate of (1, 500) segments must be a bool array (1, {m}, 500)")
    if np.any((dist <= radius[0]) & ~hit):
        _fail(who, "pieces_violate must be True wherever distance <= radius (verification relies on it)")
    piece, obstacle = model.pieces_violate_pairs(a, b, radius)
    named = np.zeros_like(hit)
    named[0, obstacle, piece] = True  # P = 1: the flat piece index is the piece
    if not np.array_equal(named, hit):
        _fail(who, "pieces_violate_pairs must name exactly the True entries of pieces_violate")
    rect = next((i for i, ob in enumerate(scenario.obstacles) if isinstance(ob, Rectangle)), None)
    if rect is not None:
        ob = scenario.obstacles[rect]
        assert isinstance(ob, Rectangle)  # rect is the index of the first Rectangle
        edge = np.array([[[ob.x[0], (ob.y[0] + ob.y[1]) / 2], [(ob.x[0] + ob.x[1]) / 2, ob.y[1]]]])
        if not model.inside(edge)[0, rect].all():
            _fail(who, "points on a rectangle's edge must be inside (obstacles are closed sets)")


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
        _fail(who, f"n_obstacles is {model.n_obstacles} for {m} obstacles")
    rng = np.random.default_rng(0)
    points -= points % 4
    pts = rng.uniform(scenario.lower, scenario.upper, size=(points, 3))
    inside = model.inside(pts.reshape(4, -1, 3))
    if inside.shape != (4, m, points // 4) or inside.dtype != bool:
        _fail(who, f"inside of (4, {points // 4}, 3) points must be a bool array (4, {m}, {points // 4})")
    inside = inside.transpose(1, 0, 2).reshape(m, -1)
    for i, ob in enumerate(solids):
        sdf = np.asarray(ob.signed_distance(*pts.T))
        bad = np.flatnonzero((inside[i] != (sdf <= 0.0)) & (np.abs(sdf) > tolerance))
        if bad.size:
            _fail(who, f"inside disagrees with the exact test for obstacle {i} ({ob.name}) at {pts[bad[0]].tolist()} "
                  f"and {bad.size - 1} more points")
    if not model.has_distance:
        return
    a = pts[:60].reshape(-1, 1, 3)  # each segment a route of its own: its clearance must be tight
    b = (pts[:60] + rng.normal(scale=1.0, size=(60, 3))).reshape(-1, 1, 3)
    dist = model.distance(a, b)
    if dist.shape != (60, m, 1):
        _fail(who, f"distance of (60, 1) segments must be (60, {m}, 1), got {dist.shape}")
    s = np.linspace(0.0, 1.0, 401)
    along = a + (b - a) * s[None, :, None]  # (60, 401, 3)
    half_step = np.sqrt(((b - a) ** 2).sum(axis=-1))[:, 0] / 800.0
    sampled = np.stack([np.maximum(np.asarray(ob.signed_distance(*along.reshape(-1, 3).T)).reshape(60, -1).min(axis=1),
                                   0.0) for ob in solids], axis=1)  # (60, m)
    for i, ob in enumerate(solids):
        if np.any(dist[:, i, 0] > sampled[:, i] + tolerance):
            _fail(who, f"distance to obstacle {i} ({ob.name}) is larger than the true distance: never allowed "
                  "(verification relies on it)")
    if np.any(dist[:, :, 0].min(axis=1) < sampled.min(axis=1) - half_step - 10 * tolerance):
        _fail(who, "a segment's distance to the nearest obstacle (its clearance) is far below the true one")


def _reference(ob: Any) -> BaseGeometry:
    if isinstance(ob, Circle):
        return shapely.Point(ob.center).buffer(ob.radius, quad_segs=4096)
    return shapely.Polygon(ob.outline(1e-6))


def _sphere(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centre = np.linspace(0.3, 0.7, X.shape[1])
    return -((X - centre) ** 2).sum(axis=1), np.ones(len(X), dtype=bool)


def _solve(cls: type[Optimizer], seed: int, budget: Budget, seen: list[np.ndarray]) -> OptimizeResult:
    def objective(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        seen.append(X.copy())
        return _sphere(X)

    search = Search(objective, np.zeros(4), np.ones(4), budget)
    return cls(cls.Options()).optimize(search, np.random.default_rng(seed))


def check_optimizer(cls: type[Optimizer], population: int = 12, iterations: int = 15) -> None:
    """Every evaluated point lies in the bounds; the evaluations stay within the budget; one iteration is
    closed after the initial population and one per iteration; a seed gives the same run twice and another
    seed another run; on a smooth function the best fitness improves on the initial population's."""
    who = _check_identity(cls, "optimizer")
    population = max(population, cls.min_population)
    budget = Budget(population, iterations)
    if cls.needs_problem:
        _check_planner(who, cls, budget)
        return
    seen: list[np.ndarray] = []
    first = _solve(cls, 1, budget, seen)
    X = np.concatenate(seen)
    if np.any(X < 0.0) or np.any(X > 1.0):
        _fail(who, "evaluated a point outside the bounds")
    if first.nfev > budget.evaluations:
        _fail(who, f"spent {first.nfev} evaluations of a budget of {budget.evaluations}")
    if first.nit != iterations or len(first.history) != iterations + 1:
        _fail(who, f"must call end_iteration once after the initial population and once per iteration: "
              f"{len(first.history)} calls for {iterations} iterations")
    if first.x is None:
        _fail(who, "evaluated points, but its result has no best point (x is None)")
    again = _solve(cls, 1, budget, [])
    other = _solve(cls, 2, budget, [])
    if again.history != first.history or again.x is None or not np.array_equal(again.x, first.x):
        _fail(who, "the same seed gave a different run: draw only from the rng passed in")
    if other.x is not None and np.array_equal(other.x, first.x):
        _fail(who, "two seeds gave the same best point: is the rng used at all?")
    if not first.history[-1] > first.history[0]:
        _fail(who, "did not improve on its initial population on a smooth function")


#: The problem a planner (``Optimizer.needs_problem``) is checked on: a polyline (degree-1 B-spline) family
#: among the five obstacles of demo/five-obstacles.
_PLANNER_CONFIG = {"scenario": {"name": "demo/five-obstacles"}, "path": {"family": "bspline", "degree": 1,
                                                                        "control_points": 12, "samples": 703},
                   "optimizer": {"name": "random"}}


def _check_planner(who: str, cls: type[Optimizer], budget: Budget) -> None:
    """check_optimizer for a planner: on :data:`_PLANNER_CONFIG`, its evaluations stay in the bounds and the
    budget, it finds a route, and a seed gives the same route twice."""
    from .run import build_problem

    problem = build_problem(_PLANNER_CONFIG)
    found = []
    for seed in (1, 1):
        seen: list[np.ndarray] = []

        def objective(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            seen.append(X.copy())  # noqa: B023 - called within this iteration
            return problem.objective(X)

        search = Search(objective, problem.lower, problem.upper, budget, problem=problem)
        found.append(cls(cls.Options()).optimize(search, np.random.default_rng(seed)))
        X = np.concatenate(seen) if seen else np.empty((0, problem.n_var))
        if np.any(X < problem.lower) or np.any(X > problem.upper):
            _fail(who, "evaluated a point outside the bounds")
        if found[-1].nfev > budget.evaluations:
            _fail(who, f"spent {found[-1].nfev} evaluations of a budget of {budget.evaluations}")
    first, again = found
    if first.x is None:
        _fail(who, "found no route on demo/five-obstacles")
    if again.x is None or not np.array_equal(again.x, first.x):
        _fail(who, "the same seed gave a different route: seed the planner from the rng passed in")


def check_constraint(cls: type[ConstraintHandler], samples: int = 50) -> None:
    """Every feasible route ranks above every infeasible one, whatever the lengths; among feasible routes a
    shorter one ranks higher; fitness is (P,) and finite."""
    who = _check_identity(cls, "constraint handler")
    handler = cls(cls.Options())
    rng = np.random.default_rng(0)
    P = 64
    length = rng.uniform(1.0, 1e4, P)
    violated = rng.random((P, 3, samples)) < rng.uniform(0.0, 0.3, (P, 1, 1))
    violated[: P // 2] = False
    violated[P // 2:, 0, 0] = True  # at least one violation in every other route
    fitness = handler.fitness(length, violated)
    if fitness.shape != (P,) or not np.all(np.isfinite(fitness)):
        _fail(who, f"fitness must be a finite array of shape ({P},)")
    if not fitness[: P // 2].min() > fitness[P // 2:].max():
        _fail(who, "an infeasible route ranks at or above a feasible one")
    order = np.argsort(length[: P // 2])
    if not np.all(np.diff(fitness[: P // 2][order]) < 0):
        _fail(who, "among feasible routes a shorter one must rank higher")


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
    who = _check_name(cls, "obstacle kind")
    if not (isinstance(cls, type) and issubclass(cls, Obstacle) and dataclasses.is_dataclass(cls)):
        _fail(who, "must be a dataclass deriving from curveplan.Obstacle")
    try:
        ob = parse_options(cls, fields, cls.name)
        world: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] = (  # bounds, start, goal
            ((0.0, 1.0, 0.0, 1.0), (0.0, 0.0), (1.0, 1.0)) if cls.dim == 2 else
            ((0.0, 1.0) * 3, (0.0,) * 3, (1.0,) * 3))
        plain = Scenario("contract", *world, (ob,)).to_dict()["obstacles"][0]
        again = parse_options(cls, {k: v for k, v in plain.items() if k != "kind"}, cls.name)
    except (ConfigError, TypeError) as err:
        _fail(who, f"does not build from and read back its fields {fields} (field types must be config types): "
              f"{err}")
    if again != ob:
        _fail(who, "reads back another obstacle from what Scenario.to_dict writes")
    try:
        if pickle.loads(pickle.dumps(ob)) != ob:
            _fail(who, "a pickled copy differs from the obstacle")
    except (pickle.PicklingError, TypeError, AttributeError) as err:
        _fail(who, f"does not pickle (runs in worker processes need it): {err}")
    if isinstance(ob, Solid):
        _check_solid(who, ob)
        return ob
    box = np.asarray(ob.bbox(), dtype=float)
    if box.shape != (4,) or not np.all(np.isfinite(box)) or not (box[0] < box[1] and box[2] < box[3]):
        _fail(who, f"bbox() must be finite (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax, got {box}")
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
        _fail(who, f"bbox() must be finite (xmin, xmax, ymin, ymax, zmin, zmax), each min below its max, got {box}")
    size = float(np.linalg.norm(hi - lo))
    tol = 1e-2 * size
    vertices, faces = ob.mesh(tol)
    mesh = trimesh.Trimesh(np.asarray(vertices, dtype=float), np.asarray(faces), process=False)
    if not mesh.is_watertight or not mesh.volume > 0:
        _fail(who, f"mesh({tol:.3g}) must be watertight and outward-oriented with a volume, got "
              f"watertight={mesh.is_watertight}, volume={mesh.volume:.3g}")
    if np.any(mesh.bounds[0] > lo + 1e-9 * size) or np.any(mesh.bounds[1] < hi - 1e-9 * size) or \
            np.any(mesh.bounds[0] < lo - tol) or np.any(mesh.bounds[1] > hi + tol):
        _fail(who, f"mesh({tol:.3g}) bounds {mesh.bounds.tolist()} do not hold bbox() {box.tolist()} within the "
              "tolerance")
    if not ob.has_exact():
        return
    rng = np.random.default_rng(0)
    pts = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (400, 3))
    inside, sdf = np.asarray(ob.contains(*pts.T)), np.asarray(ob.signed_distance(*pts.T))
    if inside.shape != (400,) or inside.dtype != bool or sdf.shape != (400,):
        _fail(who, "contains(x, y, z) and signed_distance(x, y, z) of 400 points must be arrays (400,), bool and float")
    if np.any(inside != (sdf <= 0.0)):
        _fail(who, f"contains() disagrees with signed_distance() <= 0 at {pts[inside != (sdf <= 0.0)][0].tolist()}")
    if np.any(inside & ((pts < lo) | (pts > hi)).any(axis=1)):
        _fail(who, "contains() holds a point outside bbox()")
    if np.any(inside & ~mesh.contains(pts)):
        _fail(who, f"mesh({tol:.3g}) does not contain every point that contains() holds")
    reference = -trimesh.proximity.signed_distance(mesh, pts)  # trimesh: positive inside
    worst = float(np.abs(sdf - reference).max())
    if worst > tol + 1e-9 * size:
        _fail(who, f"signed_distance() differs from the distance to mesh({tol:.3g}) by {worst:.3g}")


def _check_outline(who: str, ob: Obstacle, box: np.ndarray, size: float) -> np.ndarray:
    """The outline's checks; returns the fine ring (within 1e-5 of the obstacle's size of the boundary)."""
    rings = {}
    for tolerance in (1e-3 * size, 1e-5 * size):
        ring = np.asarray(ob.outline(tolerance), dtype=float)
        if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 3 or not np.all(np.isfinite(ring)):
            _fail(who, f"outline({tolerance:.3g}) must be finite vertices (N, 2), N >= 3, got shape {ring.shape}")
        if np.array_equal(ring[0], ring[-1]):
            _fail(who, f"outline({tolerance:.3g}) repeats its first vertex at the end (the ring closes itself)")
        linear = shapely.linearrings(ring)
        if not shapely.is_simple(linear) or not shapely.area(shapely.polygons(linear)) > 0.0:
            _fail(who, f"outline({tolerance:.3g}) is not a simple ring with an area (it crosses itself or is flat)")
        rings[tolerance] = ring
    (coarse_tol, coarse), (fine_tol, fine) = rings.items()
    stray = shapely.distance(shapely.linearrings(coarse), shapely.points(fine)).max()
    if stray > coarse_tol + 2 * fine_tol:
        _fail(who, f"outline({coarse_tol:.3g}) strays {stray:.3g} from the boundary (a finer outline): more than "
              "its tolerance")
    low, high = fine.min(axis=0), fine.max(axis=0)
    slack = fine_tol + 1e-12 * size
    if np.any(box[[0, 2]] > low + slack) or np.any(box[[1, 3]] < high - slack):
        _fail(who, f"bbox() {box.tolist()} does not hold the outline (bounds {[low[0], high[0], low[1], high[1]]})")
    if np.any(box[[0, 2]] < low - coarse_tol) or np.any(box[[1, 3]] > high + coarse_tol):
        _fail(who, f"bbox() {box.tolist()} is loose: more than {coarse_tol:.3g} beyond the outline's bounds "
              f"{[low[0], high[0], low[1], high[1]]}")
    return fine


def _check_contains(who: str, ob: Any, box: np.ndarray, size: float, fine: np.ndarray | None) -> None:
    rng = np.random.default_rng(0)
    grow = 0.1 * np.array([box[0] - box[1], box[1] - box[0], box[2] - box[3], box[3] - box[2]])
    x = rng.uniform(box[0] + grow[0], box[1] + grow[1], 4000)
    y = rng.uniform(box[2] + grow[2], box[3] + grow[3], 4000)
    inside = np.asarray(ob.contains(x, y))
    if inside.shape != x.shape or inside.dtype != bool:
        _fail(who, f"contains(x, y) of 4000 points must be a bool array (4000,), got {inside.dtype} {inside.shape}")
    out = inside & ((x < box[0]) | (x > box[1]) | (y < box[2]) | (y > box[3]))
    if out.any():
        _fail(who, f"contains() holds {[x[out][0], y[out][0]]}, outside bbox() {box.tolist()}")
    if fine is None:
        return
    polygon = shapely.polygons(fine)
    far = shapely.distance(shapely.boundary(polygon), shapely.points(x, y)) > 1e-4 * size
    bad = np.flatnonzero((inside != shapely.intersects_xy(polygon, x, y)) & far)
    if bad.size:
        _fail(who, f"contains() disagrees with the polygon of its outline at {[x[bad[0]], y[bad[0]]]} and "
              f"{bad.size - 1} more points")


def check_scenario(entry: ScenarioEntry, plugins: Plugins | None = None) -> Scenario:
    """A :class:`~curveplan.ScenarioEntry` with a valid name (parts joined by ``/``) and a one-line description
    whose table parses as a config's ``[scenario] name = ...`` parses it (bounds, start and goal inside them,
    obstacle kinds registered and their fields type-checked); neither start nor goal lies in an obstacle
    (obstacles with an outline, against shapely; solids by their exact test or their mesh).

    :param plugins: the registries to parse with; default: ``get_plugin_manager()`` (entry points included).
    :returns: the parsed scenario.
    """
    who = _check_name(entry, "scenario", NAME_PATTERN.pattern)
    if not isinstance(entry, ScenarioEntry):
        _fail(who, "must be a curveplan.ScenarioEntry")
    if entry.table.get("name", entry.name) != entry.name:
        _fail(who, f"its table names it {entry.table['name']!r}")
    plugins = plugins or get_plugin_manager()
    try:
        scenario = Scenario.from_table({"name": entry.name, **entry.table}, plugins.obstacle_kinds,
                                       base=entry.base or None, map_readers=plugins.map_readers,
                                       robots=plugins.robots)
    except ConfigError as err:
        _fail(who, f"does not parse as a config would: {err}")
    for key in ("start", "goal"):
        point = getattr(scenario, key)
        for i, ob in enumerate(scenario.obstacles):
            if isinstance(ob, Solid):
                hit = _solid_holds(ob, point)
            else:
                hit = (isinstance(ob, Circle) or ob.has_outline()) and shapely.intersects_xy(_reference(ob), *point)
            if hit:
                _fail(who, f"the {key} {list(point)} lies inside obstacle {i} ({ob.name})")
    return scenario


def _solid_holds(ob: Solid, point: tuple[float, ...]) -> bool:
    """Whether the solid holds the point: by its exact test, or by its mesh (trimesh's ray test)."""
    if ob.has_exact():
        return bool(ob.contains(*(np.array([v]) for v in point))[0])
    import trimesh

    vertices, faces = ob.mesh(1e-3)
    return bool(trimesh.Trimesh(vertices, faces, process=False).contains(np.array([point]))[0])


def check_command(command: Command) -> None:
    """A :class:`~curveplan.Command` with a valid name and a one-line description, whose ``add_arguments``
    declares its arguments on a fresh argparse parser without error and whose ``run`` is callable."""
    who = _check_name(command, "command")
    if not isinstance(command, Command) or not callable(command.run):
        _fail(who, "must be a curveplan.Command with a callable run")
    try:
        command.add_arguments(argparse.ArgumentParser(prog=f"curveplan {command.name}"))
    except (argparse.ArgumentError, TypeError, ValueError) as err:
        _fail(who, f"add_arguments fails on a fresh parser: {err}")


@dataclasses.dataclass(frozen=True)
class ContractCase:
    """One contribution and the check of its kind: ``case.check()`` runs it; ``str(case)`` (e.g.
    ``"optimizer:es"``) names it, as a test id."""

    kind: str
    name: str
    check: Callable[[], object]

    def __str__(self) -> str:
        return f"{self.kind.replace(' ', '-')}:{self.name}"


def contract_cases(plugin: object | None = None) -> list[ContractCase]:
    """The contract checks of every contribution of *plugin* (a plugin module or object, registered for this
    beside the built-ins, without entry-point plugins), or of every built-in when *plugin* is None.

    Path families, checkers, optimizers and constraint handlers are checked with the defaults of their
    ``check_*`` function; an obstacle kind with the fields of each obstacle of that kind in the registered
    scenarios (with its defaults when none uses it); a scenario against the registered obstacle kinds.
    Registering *plugin* checks its hooks and its contributions (a plugin reported broken fails here with
    that report), and a name the built-ins use too fails with :class:`~curveplan.DuplicatePluginError`.
    """
    plugins = get_plugin_manager(autoload=False, extra=() if plugin is None else (plugin,))
    own = None if plugin is None else plugins.pm.get_canonical_name(plugin)
    for broken in plugins.broken:
        if broken.plugin == own:
            raise AssertionError(str(broken))
    clashes = [clash for attr in _KIND_ATTRS for clash in getattr(plugins, attr).clashes()
               if own is None or own in clash.plugins]
    if clashes:
        raise clashes[0]
    checks: dict[str, Callable[[Any], object]] = {
        "obstacle_kinds": lambda cls: _check_kind_examples(cls, plugins),
        "path_families": check_path_family,
        "checkers": check_checker,
        "optimizers": check_optimizer,
        "constraints": check_constraint,
        "scenarios": lambda entry: check_scenario(entry, plugins),
        "commands": check_command,
    }
    assert tuple(checks) == _KIND_ATTRS
    cases = []
    for attr, check in checks.items():
        registry = getattr(plugins, attr)
        for item in registry:
            if own is None or registry.provider(item.name) == own:
                cases.append(ContractCase(registry.kind, item.name, functools.partial(check, item)))
    return cases


#: The registries contract_cases checks, in its order.
_KIND_ATTRS = ("obstacle_kinds", "path_families", "checkers", "optimizers", "constraints", "scenarios", "commands")


def _check_kind_examples(cls: type[Obstacle], plugins: Plugins) -> None:
    examples = [{k: _resolved(cls, k, v, entry.base) for k, v in ob.items() if k != "kind"}
                for entry in plugins.scenarios for ob in entry.table.get("obstacles", ())
                if isinstance(ob, dict) and ob.get("kind") == cls.name]
    for fields in examples or [sample_fields(cls)]:
        check_obstacle_kind(cls, **fields)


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

    from .options import option_fields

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
    _fail(f"obstacle kind {cls.name!r}", f"the kit cannot build an example of its required fields "
          f"{[k for k, _ in required]}; check it with check_obstacle_kind(cls, **fields) and fields of your own")


def _resolved(cls: type[Obstacle], key: str, value: Any, base: str) -> Any:
    """A field of a scenario's obstacle table, a file name taken relative to the scenario's folder."""
    import os

    return os.path.join(base, value) if key in cls.path_fields and isinstance(value, str) and base else value
