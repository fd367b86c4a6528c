"""OMPL's planners as the peer of curveplan's runs, for benchmarks to import (benchmarks/ompl_peer.py).

Everything is measured in one process, with one BLAS thread, on problems built by curveplan: the same
scenario, collision model, clearance and verification for both sides.

- :func:`ompl_ladder`: an OMPL planner with a simplification, run once per time limit of a ladder (what a user
  who sets ``time_limit = T`` gets); each run's time is its planning plus simplification time, its ratio the
  path's exact length over the exact shortest path (``curveplan.shortest_path``), its verdict curveplan's
  independent verification of the path as a polyline route.
- :func:`curveplan_trace`: a curveplan optimizer run whose objective is timed at every evaluation, so the time
  at which the best feasible route first reaches a ratio is known; under the continuous test a feasible route
  is a verified one. The warm start's one-off cost (shortest paths and fits, paid once per problem) is added.
- :func:`time_to` reads the first time a trace reaches a ratio.
- :func:`field_scene`: a generated field of non-overlapping circles and convex polygons.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np
import shapely

import curveplan
from curveplan import warm_start
from curveplan.polish import polish, reserve
from curveplan_builtins.optimizers.ompl_planner import OmplPlanner, plan, polyline_variables

#: The polyline family the planners' paths are recorded in: 99 free vertices, 700 sample steps (7 per span).
POLYLINE = {"family": "bspline", "degree": 1, "control_points": 99, "samples": 701}

#: The ratios whose times are reported.
TARGETS = (1.05, 1.01, 1.005)


@dataclasses.dataclass(frozen=True)
class Point:
    """One measured route: seconds from the start of the run, its ratio (None when there is none) and whether
    it passed verification."""

    seconds: float
    ratio: float | None
    verified: bool
    clearance: float | None = None
    #: how much of the route's length lies inside the obstacles (shapely, outlines at 1e-6 of the extent)
    inside: float = 0.0


def problem_for(scenario: dict[str, Any], path: dict[str, Any] | None = None, clearance: float = 0.0,
                constraint: str = "graded") -> curveplan.RouteProblem:
    """curveplan's problem of *scenario* (a ``[scenario]`` table) with *path* (default the polyline family)."""
    return curveplan.build_problem({"scenario": scenario, "path": path or POLYLINE, "optimizer": {"name": "gwo"},
                                    "objective": {"constraint": constraint, "clearance": clearance}})


def ompl_ladder(problem: curveplan.RouteProblem, planner: str, simplify: str, limits: tuple[float, ...],
                seed: int, motion_check: str = "ompl", validity: str = "model") -> list[Point]:
    """One run of *planner* per time limit of *limits*, each followed by *simplify*; a Point per run (its time
    the planning plus the simplification), in the order of *limits*."""
    bound = problem.lower_bound
    points = []
    for limit in limits:
        options = OmplPlanner.Options(planner=planner, simplify=simplify, time_limit=limit, motion_check=motion_check,
                                      validity=validity)
        found = plan(problem, options, seed)
        seconds = found.plan_seconds + found.simplify_seconds
        if found.polyline is None:
            points.append(Point(seconds, None, False))
            continue
        try:
            x = polyline_variables(problem.family, found.polyline)
        except curveplan.InapplicableError:  # a vertex outside the control-point box: no route of the family
            points.append(Point(seconds, None, False))
            continue
        verified, clearance = problem.verify(x)
        inside = shapely.intersection(shapely.LineString(found.polyline), _obstacles(problem)).length
        points.append(Point(seconds, found.length / bound, bool(verified[0]), float(clearance[0]), float(inside)))
    return points


def _obstacles(problem: curveplan.RouteProblem) -> Any:
    """The union of the scenario's obstacles as shapely polygons (outlines within 1e-6 of the extent)."""
    tolerance = 1e-6 * problem.scenario.extent
    return shapely.union_all([shapely.Polygon(ob.outline(tolerance)) for ob in problem.scenario.obstacles])


class _Clock:
    """A timed objective: the best feasible length after every evaluation, with the time since :meth:`start`."""

    def __init__(self, problem: curveplan.RouteProblem) -> None:
        self.problem = problem
        self.began = time.perf_counter()
        self.best = math.inf
        self.trace: list[tuple[float, float]] = []

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = self.problem.evaluate(X)
        if ev.feasible.any():
            length = float(ev.length[ev.feasible].min())
            if length < self.best:
                self.best = length
                self.trace.append((time.perf_counter() - self.began, length))
        return ev.fitness, ev.feasible


def warm_start_seconds(problem: curveplan.RouteProblem) -> float:
    """The time of the problem's warm start (its shortest paths' fits), computed now if not yet."""
    began = time.perf_counter()
    warm_start.starts(problem)  # cached on the problem: computing it is the point
    return time.perf_counter() - began


def curveplan_trace(problem: curveplan.RouteProblem, optimizer: str, seed: int, population: int = 40,
                    iterations: int = 100, warm: float = 0.0) -> tuple[list[Point], Point]:
    """A run of *optimizer* with ``init = "shortest-path"`` and polishing (as a config's defaults for that
    init), its objective timed: the Points at which the best feasible route improved (each feasible under the
    continuous test, hence verified), *warm* seconds (the warm start's) added; and the run's end (its best route
    verified afresh)."""
    config = curveplan.load_config({"scenario": problem.scenario.to_dict(), "optimizer": {
        "name": optimizer, "population": population, "iterations": iterations, "seed": seed,
        "init": "shortest-path"}})
    spec = config.optimizers[0]
    budget = dataclasses.replace(spec.budget, max_evaluations=spec.budget.evaluations
                                 - reserve(spec.budget, problem.n_var))
    clock = _Clock(problem)
    search = curveplan.Search(clock, problem.lower, problem.upper, budget, starts=warm_start.starts(problem),
                              start_share=spec.init_share)
    result = spec.build().optimize(search, np.random.default_rng(spec.seed))
    if result.success and result.x is not None:
        search.budget = spec.budget
        polish(search, result.x)
        result = search.result(0)
    seconds = time.perf_counter() - clock.began + warm
    bound = problem.lower_bound
    points = [Point(t + warm, length / bound, True) for t, length in clock.trace]
    if result.x is None or not result.success:
        return points, Point(seconds, None, False)
    ev = problem.assess(result.x)
    return points, Point(seconds, float(ev.length[0]) / bound, bool(ev.verified[0]), float(ev.clearance[0]))


def time_to(points: list[Point], target: float) -> float | None:
    """The first time a verified route of *points* reaches ratio *target* (None when none does)."""
    for p in points:
        if p.verified and p.ratio is not None and p.ratio <= target:
            return p.seconds
    return None


def field_scene(seed: int, count: int = 100, size: float = 25.0) -> dict[str, Any]:
    """A ``[scenario]`` table: *count* non-overlapping obstacles, about half circles and half convex polygons
    (3-6 vertices), each in a disc of radius 0.4-1.0, the discs 0.25 apart, in a *size* x *size* box from near
    one corner to the other, drawn by rejection from ``default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    start, goal = np.array([0.5, 0.5]), np.array([size - 0.5, size - 0.5])
    discs: list[tuple[np.ndarray, float]] = []
    obstacles: list[dict[str, Any]] = []
    while len(obstacles) < count:
        radius = float(rng.uniform(0.4, 1.0))
        centre = rng.uniform(radius + 0.05, size - radius - 0.05, size=2)
        if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) < radius + 0.5:
            continue
        if any(np.linalg.norm(centre - c) < radius + r + 0.25 for c, r in discs):
            continue
        discs.append((centre, radius))
        if rng.random() < 0.5:
            obstacles.append({"kind": "circle", "center": centre.round(4).tolist(), "radius": round(radius, 4)})
        else:
            angles = np.sort(rng.uniform(0.0, 2 * np.pi, size=int(rng.integers(3, 7))))
            vertices = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
            obstacles.append({"kind": "polygon", "vertices": vertices.round(4).tolist()})
    return {"name": f"gen/field-{count}-{seed}", "bounds": [0.0, size, 0.0, size], "start": start.tolist(),
            "goal": goal.tolist(), "obstacles": obstacles}
