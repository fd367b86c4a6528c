"""The warm start ``[optimizer] init = "shortest-path"``: starts fitted to shortest paths (docs/warm-start.md).

:func:`starts` gives what :class:`~curveplan.search.Search` draws the initial population around, computed
once per problem from its public methods: the shortest polylines of a few homotopy classes
(:func:`~curveplan.shortest_path.shortest_paths`, :func:`start_paths`), the family's fit of each
(:func:`curveplan.fit.fit`) and its wrap (:func:`curveplan.wrap.wrap`), each moved out of the obstacles when it
collides (:func:`repair`).
"""

from __future__ import annotations

import functools
import weakref
from typing import TYPE_CHECKING

import numpy as np

from .fit import fit, fit_all, fit_at_all
from .nelder_mead import nelder_mead
from .polish import initial_simplex
from .scenario import Scenario
from .shortest_path import ShortestPath, scenario_visibility, shortest_paths
from .wrap import bends, wrap

if TYPE_CHECKING:
    from .problem import RouteProblem

__all__ = ["starts", "start_paths", "homotopy_paths", "repair", "HOMOTOPY_CLASSES", "START_MARGINS",
           "REPAIR_EVALUATIONS", "REPAIR_BUDGET", "WRAP_GAIN", "WRAP_TURNS", "turn_changes",
           "FIT_EVALUATIONS", "PLANNED_FIT_EVALUATIONS", "MARGIN_NODES"]

#: How many homotopy classes' shortest paths :func:`starts` fits (per margin).
HOMOTOPY_CLASSES = 4

#: The extra clearances, relative to the extent, of the sets of shortest paths fitted for a warm start (then
#: one set at the clearance alone), largest first.
START_MARGINS = (0.01, 0.005, 0.0025)

#: A scene whose visibility graph at the required clearance has more nodes than this gets no margins' sets of
#: shortest paths (:func:`start_paths`): among thousands of obstacles the margins grow them into one another
#: and close the gaps (2,000 pentagons: the 0.5% and 1% margins' paths 1.35 times the bound, the 0.25%
#: margin's 1.048 times, where the classes at the clearance are within 0.1% of it), while each margin's graph
#: costs several times the clearance's (27,155 nodes at 0.25%, against 10,002: 12 s against 1.4 s). The 14
#: scenes of docs/warm-start.md have at most 1,020 (gen/field-8), a field of 100 circles 3,102.
MARGIN_NODES = 4_000

#: The most evaluations spent on moving one warm-start fit out of the obstacles (:func:`repair`).
REPAIR_EVALUATIONS = 100

#: The most evaluations :func:`starts` spends on repairs in all (the shortest colliding starts first): each
#: evaluation is one route's continuous test, a few milliseconds among 100 obstacles.
REPAIR_BUDGET = 400

#: The most evaluations of each joint refinement of a warm-start fit (:func:`curveplan.fit.fit`'s own
#: default: a shorter refinement, or none, left the searches in worse basins; docs/warm-start.md, "At scale").
FIT_EVALUATIONS = 300

#: The same for the polylines a collision model plans itself (a robot's joint-space planner): on the 14
#: MotionBenchMaker problems x 3 seeds, 30 evaluations verified the same runs as 300 (38/42 with the 8-point
#: B-spline, 36/42 with the degree-5 Bezier), the B-spline's fits 0.25 s where they took 0.93 s (medians) and
#: its median joint length 4.52 where it was 4.72 (docs/manipulator.md, "A cheaper fit").
PLANNED_FIT_EVALUATIONS = 30

#: A fit that violates nothing and is at most this much longer than its polyline (relative) is not wrapped.
WRAP_GAIN = 0.005

#: A polyline is not wrapped (:func:`_wraps`) when it changes its turning direction more than this many times
#: per free control point of the family (its free variables over the dimension): a curve passing every bend
#: on its outer side must turn that way at each, and a family with few control points cannot turn back and
#: forth that often. On the 14 scenes of docs/warm-start.md and among 100 obstacles no wrap came out free
#: with more changes than that: the cubic Bezier (2 free points) wrapped none with one change or more into a
#: free curve, the 6-point B-spline did with up to 4 changes (gen/field-8) and none of the 12 with 6-13 among
#: 100 circles (4.7-6.9 s of SLSQP); the polylines among 100 circles change 6-15 times and 12 of their 16
#: cubic wraps came back within 1e-8 of their fits (docs/performance.md, "Issue 22, fifth pass"). No polyline
#: wrapped on the 14 scenes exceeds it (the most: 6 changes, a 6-point B-spline's on gen/field-8), so their
#: starts are the same.
WRAP_TURNS = 1

#: :func:`starts` of each problem alive, computed once per problem (a run cache's problem serves many seeds).
_STARTS: weakref.WeakKeyDictionary[RouteProblem, np.ndarray] = weakref.WeakKeyDictionary()


@functools.lru_cache(maxsize=64)
def homotopy_paths(scenario: Scenario, clearance: float) -> tuple[ShortestPath, ...]:
    """:data:`HOMOTOPY_CLASSES` classes' shortest paths of a scenario and clearance, computed once per process
    (the warm start of every problem built on the scenario asks for them: among 42 obstacles they cost some 20
    s per clearance, the state cap being reached)."""
    return tuple(shortest_paths(scenario, HOMOTOPY_CLASSES, clearance))


def start_paths(problem: RouteProblem) -> list[ShortestPath]:
    """The shortest polylines :func:`starts` fits: :func:`homotopy_paths` at the problem's clearance plus each
    of :data:`START_MARGINS` of the extent, then at the clearance alone, in that order; the clearance alone
    where its visibility graph has more than :data:`MARGIN_NODES` nodes."""
    scenario, clearance = problem.scenario, problem.clearance
    margins: tuple[float, ...] = START_MARGINS
    if scenario.dim == 2 and len(scenario_visibility(scenario, clearance).nodes) > MARGIN_NODES:
        margins = ()
    return [path for margin in (*margins, 0.0)
            for path in homotopy_paths(scenario, clearance + margin * scenario.extent)]


def starts(problem: RouteProblem) -> np.ndarray:
    """What ``[optimizer] init = "shortest-path"`` draws around (M, k), computed once per problem: for each
    shortest polyline of :func:`start_paths` (up to :data:`HOMOTOPY_CLASSES` distinct homotopy classes for the
    required clearance plus each of :data:`START_MARGINS` of the extent, then for the clearance alone) the
    family's fit (:func:`curveplan.fit.fit`: linear least squares at fixed parameters, a few
    re-parameterizations, then at most :data:`FIT_EVALUATIONS` evaluations of the joint refinement; all the
    polylines fitted together, :func:`curveplan.fit.fit_all`; a symmetric polyline's fit with its mirror
    image's, :func:`_mirrors`), and its
    wrap (:func:`~curveplan.wrap.wrap`, the shortest curve that passes the polyline's bends on their outer
    side) where the wrap pays (:func:`_wraps`); the colliding ones repaired, shortest first, within
    :data:`REPAIR_BUDGET` evaluations in all. Ordered collision-free first, shortest first; a start equal to
    an earlier one is left out.

    The wraps are there because the closest curve is not the shortest one of its class where the family
    cannot follow the polyline: round the tip of paper/curve-two-lines the cubic fits of the shortest class
    overshoot the goal, 25% above the bound, and every optimizer ended in the other class 6.2% above it; from
    the wraps they end 4.2% above it (docs/warm-start.md).

    A collision model that plans its own polylines (:meth:`~curveplan.CollisionModel.plan_polylines`, a
    robot's sampling planner) replaces the shortest paths; its polylines are fitted (with
    :data:`PLANNED_FIT_EVALUATIONS`) and repaired, not wrapped.

    The margins are there because a fitted curve cuts the corners its polyline bends at: the fits of the
    polylines that hug the obstacles collide at their corners, and under the death penalty a colliding start
    is no better than a uniform one. Several margins, because one margin wide enough to keep every fit clear
    closes the narrow passages the shortest classes run through (a single 2% margin left GWO's routes among
    demo/circles 20% above the bound; margins of 1%, 0.5% and 0.25% bring them within 0.5%:
    docs/warm-start.md). The fits without a margin keep the way through passages too narrow for any of them.
    A start that still violates a constraint is moved out of the obstacles (:func:`repair`, at most
    :data:`REPAIR_EVALUATIONS` evaluations each and :data:`REPAIR_BUDGET` in all, not counted in any run's
    budget: like the shortest paths and the fits they are paid once per problem, in its warm-start time).

    Issue 22 made the wraps conditional and the repairs budgeted: among 100 obstacles they had cost 50 s per
    problem and more against a search of 1-8 s at 20 x 25 (docs/warm-start.md, "At scale"). Where the
    family's straight curve is feasible it is the one start, and nothing else is computed (the optimum: no
    route is shorter than the straight segment)."""
    if problem in _STARTS:
        return _STARTS[problem]
    family = problem.family
    planned = problem.model.plan_polylines(problem.scenario)  # a model's own planner (a robot's joint space)
    if planned is None and (straight := _straight_start(problem)) is not None:
        _STARTS[problem] = straight
        return straight
    if planned is None:
        paths = start_paths(problem)
        fits = fit_all(family, [p.polyline for p in paths], FIT_EVALUATIONS)
        out = np.concatenate([fits, _mirrors(problem, paths, fits)[1], _wraps(problem, paths, fits)])
    else:  # no wraps: they pass a plane's obstacles on their outer side
        out = fit_all(family, list(planned), PLANNED_FIT_EVALUATIONS)
    out = out[np.sort(np.unique(out, axis=0, return_index=True)[1])]
    ev = problem.evaluate(out)
    # the colliding ones moved out of the obstacles, shortest first, while the repairs' budget lasts
    colliding = np.flatnonzero(~ev.feasible)[np.argsort(ev.length[~ev.feasible], kind="stable")]
    out[colliding] = _repairs(problem, out[colliding], REPAIR_EVALUATIONS, REPAIR_BUDGET)[0]
    out = out[np.sort(np.unique(out, axis=0, return_index=True)[1])]
    ev = problem.evaluate(out)
    _STARTS[problem] = out = out[np.lexsort((ev.length, ~ev.feasible))]
    return out


def _straight_start(problem: RouteProblem) -> np.ndarray | None:
    """The family's straight curve from start to goal (1, k) when it is feasible (and verified), else None. No
    curve is shorter than the straight segment, so where it is free it is the optimum and the one start: the
    classes, fits, wraps and repairs are skipped (on a street map's open queries they cost 3-78 s of CPU against a
    search of a second: docs/real-maps.md)."""
    ends = np.array([problem.scenario.start, problem.scenario.goal], dtype=float)
    # the linear start alone: a straight polyline is the curve of equally spaced control points (the joint
    # refinement moved it by 1e-15 on the paper's scenes, for 4-6 ms), and a curve that is not straight is
    # refused below
    x = fit(problem.family, ends, 0)[None]
    ev = problem.evaluate(x)
    straight = float(np.linalg.norm(ends[1] - ends[0]))
    if not (ev.feasible[0] and ev.length[0] <= straight * (1.0 + 1e-9)):
        return None
    # the samples test may pass a segment through a thin obstacle between two samples: the curve must also
    # pass the independent verification where there is one
    return x if not problem.can_verify or bool(problem.verify(x)[0][0]) else None


def _mirrors(problem: RouteProblem, paths: list[ShortestPath], fits: np.ndarray) -> tuple[list[int], np.ndarray]:
    """The polylines of *paths* that are their own mirror image (reflected across the perpendicular bisector
    of the start and the goal and run backwards, to 1e-9 of the extent) whose *fits* are not (their curves'
    mirror images more than 1e-6 of the extent away from them), and the fits (W, k) of those fits' mirror
    images: the other of two minima of the same sum of squares, which rounding alone decided against.

    demo/slalom's four polylines are symmetric, and which mirror minimum each fit took, and the wraps and
    repairs from it, moved its searches' medians at 20 x 25 between 1.0168 and 1.0212 as the order of a few
    floating-point operations went (docs/warm-start.md, "Fifth pass"); with both, 1.0168 whichever the fits
    took (the fits' damping divided by 3 or by 1.5 after a step). The wraps are not mirrored: wrapping the
    mirror images too gave the same medians for 0.3 s more of CPU. The mirror image's decision variables are
    those whose curve matches it at 201 parameters (one linear solve for all, :func:`curveplan.fit.fit_at_all`:
    exact for a family whose mirror images are its curves, the Bezier and the clamped B-spline; 2 ms on
    demo/slalom), else the fit of that curve (as dear as the fits themselves). Of the 14 scenes of
    docs/warm-start.md only demo/slalom's four polylines get one (paper/circle's eight and one of
    paper/rectangle's are symmetric too, and so are their fits)."""
    scenario, family = problem.scenario, problem.family
    start, goal = np.asarray(scenario.start, dtype=float), np.asarray(scenario.goal, dtype=float)
    axis = (goal - start) / np.linalg.norm(goal - start)
    middle = (start + goal) / 2.0

    def mirrored(points: np.ndarray) -> np.ndarray:  # reflected across the bisector, backwards
        return (points - 2.0 * ((points - middle) @ axis)[..., None] * axis)[..., ::-1, :]

    chosen = [i for i, path in enumerate(paths)
              if np.abs(mirrored(np.asarray(path.polyline, dtype=float)) - path.polyline).max()
              <= 1e-9 * scenario.extent]
    t = np.linspace(0.0, 1.0, 201)
    curves = family.points(fits[chosen], t) if chosen else np.empty((0, len(t), scenario.dim))
    images = mirrored(curves)
    asymmetric = [j for j in range(len(chosen)) if np.abs(images[j] - curves[j]).max() > 1e-6 * scenario.extent]
    kept, images = [chosen[j] for j in asymmetric], images[asymmetric]
    if not kept:
        return [], np.empty((0, problem.n_var))
    # the image is a curve of the family (a Bezier's or a clamped B-spline's control points reversed and
    # reflected): matched at the same t, exactly; a family whose images are not its curves fits them
    mirrors = fit_at_all(family, np.tile(t, (len(kept), 1)), images)
    off = np.abs(family.points(mirrors, t) - images).max(axis=(1, 2), initial=0.0) > 1e-6 * scenario.extent
    mirrors[off] = fit_all(family, list(images[off]), FIT_EVALUATIONS)
    return kept, mirrors.reshape(len(kept), problem.n_var)


def _wraps(problem: RouteProblem, paths: list[ShortestPath], fits: np.ndarray) -> np.ndarray:
    """The wraps (W, k) of the polylines *paths* where they pay, from their *fits* (one a polyline, shortest
    polyline first): not where the fit violates nothing and is within :data:`WRAP_GAIN` of its polyline's
    length, nor where the polyline is longer than the shortest collision-free start so far (the fits, and the
    wraps before it), nor where the polyline turns back and forth more often than the family can follow
    (:func:`turn_changes` above :data:`WRAP_TURNS` per free control point). A wrap passes the polyline's
    bends on their outer side, so it is no shorter than the polyline (the taut string round those bends): it
    would be neither much shorter than its fit nor shorter than that start."""
    family = problem.family
    ev = problem.evaluate(fits)
    best = float(ev.length[ev.feasible].min()) if ev.feasible.any() else np.inf
    turns = WRAP_TURNS * np.count_nonzero(family.lower < family.upper) / problem.scenario.dim
    out = []
    for i in np.argsort([p.length for p in paths], kind="stable"):
        path = paths[i]
        if (ev.feasible[i] and ev.length[i] <= (1.0 + WRAP_GAIN) * path.length) or path.length >= best:
            continue
        if turn_changes(path.polyline, problem.scenario.extent) > turns:
            continue
        out.append(wrap(family, path.polyline, fits[i]))
        wrapped = problem.evaluate(out[-1][None])
        if wrapped.feasible[0]:
            best = min(best, float(wrapped.length[0]))
    return np.array(out).reshape(len(out), problem.n_var)


def turn_changes(polyline: np.ndarray, extent: float) -> int:
    """How often a planar polyline (V, 2) changes its turning direction (left to right or back) over the bends
    :func:`curveplan.wrap.wrap` constrains (:func:`curveplan.wrap.bends`); 0 outside the plane, where a turn has
    no side."""
    line = np.asarray(polyline, dtype=float)
    if line.ndim != 2 or line.shape[1] != 2:
        return 0
    _, outer, along, _ = bends(line, extent)
    side = np.sign(along[:, 0] * outer[:, 1] - along[:, 1] * outer[:, 0])  # +1: the bend turns right
    return int(np.count_nonzero(side[1:] != side[:-1]))


def repair(problem: RouteProblem, x0: np.ndarray, evaluations: int = REPAIR_EVALUATIONS) -> np.ndarray:
    """A warm-start fit *x0* (k,) moved out of the obstacles: unchanged when it violates no constraint of
    *problem*; else Nelder-Mead (scipy.optimize's bounded method, :func:`curveplan.nelder_mead.nelder_mead`)
    from it on the share of violating pieces (or samples) plus the share of violated constraints, stopped at
    the first point that violates none, within *evaluations* evaluations; the least-violating point when
    none is found.

    A least-squares fit cuts the corners its polyline bends at, and a family with few control points (a cubic
    Bezier) may not follow the polyline at all: among the paper's combination-1 obstacles every fit collides,
    and a population drawn around them ends where a uniform one does, 3.3% above the bound instead of 2.1%
    (docs/warm-start.md). The measure is the graded rule's, whatever the configured constraint handler, so
    that the repair has a slope to follow under the death penalty too."""
    return _repairs(problem, np.asarray(x0, dtype=float)[None], evaluations, evaluations)[0][0]


def _repairs(problem: RouteProblem, X: np.ndarray, evaluations: int, budget: int) -> tuple[np.ndarray, int]:
    """:func:`repair` of each fit of *X* (R, k) in turn, each within *evaluations* evaluations and all within
    *budget* (a fit gets min(evaluations, what the earlier ones left); none once the budget is spent), and
    the evaluations spent: what the fits' repairs one after the other give and spend, evaluation for
    evaluation, with the fits' Nelder-Mead searches advanced together, their next points evaluated in one
    ``violations`` call (a route's test costs several times its share of a batch's: 0.2 ms alone, 0.04 ms in
    a batch of 40 among the paper's obstacles).

    A fit's search goes on while its allowance is sure to allow it: its evaluations (its start's and those
    Nelder-Mead asks for, a point equal to the start not evaluated again) stay below min(evaluations, budget
    less what the earlier fits may still spend), which is exact once those are done; so nothing is
    evaluated that the repairs one by one would not evaluate."""
    lower, upper = problem.lower, problem.upper
    out = np.array(X, dtype=float)
    count = len(out)
    steps = [nelder_mead(initial_simplex(x, lower, upper), lower, upper) for x in out]
    pending = list(out)  # each search's next point: first the fit itself, evaluated once
    begun = np.zeros(count, dtype=bool)  # whether the fit's own share is known (its search begun)
    first, best = np.full(count, np.inf), np.full(count, np.inf)
    spent, calls, done = np.zeros(count, dtype=int), np.zeros(count, dtype=int), np.zeros(count, dtype=bool)

    def shares(points: np.ndarray) -> np.ndarray:
        violated = problem.violations(points)  # (P, c, N)
        if violated.size == 0:
            return np.zeros(len(points))
        return violated.any(axis=1).mean(axis=1) + violated.any(axis=2).mean(axis=1)

    while not done.all():
        asking, owed, exact = [], 0, True  # owed: what the earlier fits spend at most
        for i in range(count):
            allowance = min(evaluations, budget - owed)
            if not done[i]:
                if calls[i] < allowance - 1 if begun[i] else allowance >= 1:
                    asking.append(i)
                elif exact:
                    done[i] = True  # its allowance is spent (or there is none: the fit is left as it is)
                if not done[i]:
                    exact = False
            owed += spent[i] if done[i] else evaluations
        if not asking:
            continue
        points = np.clip(np.array([pending[i] for i in asking]), lower, upper)
        again = np.array([begun[i] and np.array_equal(pending[i], X[i]) for i in asking])
        values = np.empty(len(asking))
        values[again] = first[np.array(asking)[again]]  # the start's own share, which Nelder-Mead asks for again
        if (~again).any():
            values[~again] = shares(points[~again])
        for i, point, value, cached in zip(asking, points, values, again):
            if begun[i]:
                calls[i] += 1
            else:
                first[i] = value
            if not cached:
                spent[i] += 1
                if value < best[i]:
                    best[i], out[i] = value, point
            if value == 0.0:
                done[i] = True
                continue
            try:
                pending[i] = steps[i].send(float(value)) if begun[i] else next(steps[i])
            except StopIteration:
                done[i] = True
            begun[i] = True
    return out, int(spent.sum())
