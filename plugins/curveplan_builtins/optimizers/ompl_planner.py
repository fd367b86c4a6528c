"""Plugin: OMPL's sampling planners (RRTConnect, RRT*, BIT*, PRM*, ... any ``ompl.geometric`` planner by name)
as the baseline a user would pick instead of a curve family and a meta-heuristic.

The planner plans in the scenario's free space with the problem's own collision model: a state is valid when it
keeps more than the clearance (plus the continuous test's margin) from every obstacle and the margin inside the
bounds. How a motion between two states is checked is an option:

- ``motion_check = "ompl"`` (the default, what an OMPL user has): OMPL's discrete motion validator, which
  tests states at ``resolution`` (a share of the space's extent, OMPL's default 0.01) along each edge, so an
  edge can clip an obstacle's corner between two tested states;
- ``"curveplan"``: the model's continuous segment test (:meth:`~curveplan.CollisionModel.pieces_violate` with
  the clearance plus the margin, as the continuous test tests a chord), so every edge the planner keeps passes
  the test a curveplan route passes.

``validity = "shapely"`` (2-D) asks both questions of the obstacles' outlines in one prepared shapely geometry
instead of the model: about a tenth of the cost per query, since the model's tests are made for whole
populations and a planner asks one point or one segment at a time (see ``_Checks``).

The found path is simplified (``simplify``: ``"none"``, ``"shortcut"``, OMPL's ``reduceVertices``, or
``"max"``, ``PathSimplifier.simplifyMax``), then becomes the decision variables of the polyline family, the
degree-1 B-spline (``[path] family = "bspline"``, ``degree = 1``: its free control points are the polyline's
inner vertices), and is evaluated once through ``search.evaluate``: the run's budget, history, continuous test
and independent verification are every run's, and a path that clips a corner is reported infeasible and not
verified. When the path has fewer inner vertices than the family's ``control_points``, vertices are inserted
on its segments (never elsewhere, so no corner is cut); when it has more, the run stops with a ConfigError
naming ``path.control_points``.

Seeds: the run's Generator draws the seed given to ``ompl.util.RNG.setSeed`` before the planner's objects are
built. OMPL's generator is global to the process: a run is reproducible from its seed when it is the only OMPL
run going on in its process (runs one after another in one process repeat too, tests/test_ompl.py); two runs
in threads of one process share the generator. ``time_limit`` is a wall-clock budget, so a planner that
improves its path until the time is up (RRT*, BIT*, PRM*) returns a path that depends on the machine's speed:
the same seed gives the same path only for planners that stop at their first solution (RRTConnect, RRT).

OMPL is an optional dependency (``pip install curveplan[ompl]``); without it, naming this optimizer in a
config is a ConfigError saying so. The optimizer sees the scenario through the problem it searches, which the
runner hands to the search only where ``Search`` takes a ``problem`` (:func:`serves_planners`); it is
registered there, and elsewhere :func:`plan` runs it on a :class:`~curveplan.RouteProblem` directly.

Known limit of the ``ompl`` 2.0.1 bindings: a motion validator written in
Python cannot report the last valid state of a motion, so the planners that ask for it (LBKPIECE1, BKPIECE1)
keep less of each motion with ``motion_check = "curveplan"``.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import time
from typing import Any, ClassVar, Literal

import numpy as np

import curveplan
from curveplan import ConfigError, InapplicableError, Optimizer, RouteProblem, Search
from curveplan.plugin import check_positive, require_range

__all__ = ["OmplPlanner", "PlannedPath", "plan", "planner_names", "polyline_variables",
           "INSTALL_HINT"]

_log = logging.getLogger(__name__)

#: What a user without OMPL is told.
INSTALL_HINT = "needs the optional dependency ompl (PyPI `ompl`): pip install curveplan[ompl]"


def _ompl() -> tuple[Any, Any, Any]:
    """``(ompl.base, ompl.geometric, ompl.util)``; ConfigError naming ``name`` when OMPL is not installed."""
    try:
        import ompl.base as ob
        import ompl.geometric as og
        import ompl.util as ou
    except ImportError:
        raise ConfigError("name", f"optimizer 'ompl' {INSTALL_HINT}") from None
    return ob, og, ou


@functools.cache
def planner_names() -> tuple[str, ...]:
    """The names of the planners ``ompl.geometric`` offers (the classes deriving from ``ompl.base.Planner``)."""
    ob, og, _ = _ompl()
    return tuple(sorted(n for n in dir(og) if isinstance(getattr(og, n), type) and issubclass(getattr(og, n),
                                                                                              ob.Planner)))


@dataclasses.dataclass(frozen=True)
class PlannedPath:
    """What a planner returned.

    :ivar polyline: the (simplified) path's vertices (V, d), from the start to the goal; None unless the planner
        found an exact solution.
    :ivar status: OMPL's planner status, e.g. ``"Exact solution"`` or ``"Timeout"``.
    :ivar plan_seconds: wall time of ``Planner.solve``.
    :ivar simplify_seconds: wall time of the simplification.
    :ivar raw_vertices: the number of vertices of the path before simplification (0 when none was found).
    :ivar seed: the seed OMPL's generator was given.
    """

    polyline: np.ndarray | None
    status: str
    plan_seconds: float
    simplify_seconds: float
    raw_vertices: int
    seed: int

    @property
    def length(self) -> float:
        """The polyline's length (inf when there is none)."""
        if self.polyline is None:
            return float("inf")
        return float(np.sqrt((np.diff(self.polyline, axis=0) ** 2).sum(axis=1)).sum())


def plan(problem: RouteProblem, options: OmplPlanner.Options, seed: int) -> PlannedPath:
    """Plan a path from *problem*'s start to its goal with OMPL, as configured by *options*, OMPL's generator
    seeded with *seed* (a positive integer below 2^32); then simplify it as configured."""
    ob, og, ou = _ompl()
    scenario = problem.scenario
    d = scenario.dim
    level = ou.getLogLevel()
    try:
        # reseeding a started generator is logged as an error ("will not lead to deterministic sampling"), yet
        # the same seed repeats the run in the same process (tests/test_ompl.py): silenced
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(seed))
        ou.setLogLevel(ou.LOG_WARN)  # OMPL informs about every improvement; keep its warnings
        space = ob.RealVectorStateSpace(d)
        bounds = ob.RealVectorBounds(d)
        checks = _Checks(problem, d, options.validity == "shapely")
        # the space: the world within the control-point box (where the route's inner vertices must lie), and the
        # start and goal, which may lie outside that box (paper/triangle's start)
        ends = np.array([scenario.start, scenario.goal], dtype=float)
        low = np.minimum(np.maximum(checks.box_low, scenario.lower), ends.min(axis=0))
        high = np.maximum(np.minimum(checks.box_high, scenario.upper), ends.max(axis=0))
        for j in range(d):
            bounds.setLow(j, float(low[j]))
            bounds.setHigh(j, float(high[j]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(checks.state_valid)
        if options.resolution is not None:
            si.setStateValidityCheckingResolution(options.resolution)
        validator = None
        if options.motion_check == "curveplan":
            validator = _motion_validator(ob, si, checks)
            si.setMotionValidator(validator)
        si.setup()
        pdef = ob.ProblemDefinition(si)
        start, goal = si.allocState(), si.allocState()
        for j in range(d):
            start[j], goal[j] = float(scenario.start[j]), float(scenario.goal[j])
        pdef.setStartAndGoalStates(start, goal)
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        began = time.perf_counter()
        planner = getattr(og, options.planner)(si)
        if options.range is not None:
            planner.setRange(options.range)
        planner.setProblemDefinition(pdef)
        planner.setup()
        status = planner.solve(options.time_limit)
        plan_seconds = time.perf_counter() - began
        path = pdef.getSolutionPath() if pdef.hasExactSolution() else None
        raw = 0 if path is None else path.getStateCount()
        began = time.perf_counter()
        if path is not None and options.simplify != "none":
            simplifier = og.PathSimplifier(si, pdef.getGoal(), pdef.getOptimizationObjective())
            if options.simplify == "max":
                simplifier.simplifyMax(path)
            else:
                simplifier.reduceVertices(path)
        simplify_seconds = time.perf_counter() - began
        polyline = None
        if path is not None:
            polyline = np.array([[path.getState(i)[j] for j in range(d)] for i in range(path.getStateCount())])
        del validator  # kept alive until here: OMPL holds the Python object only through the SpaceInformation
        return PlannedPath(polyline=polyline, status=str(status), plan_seconds=plan_seconds,
                           simplify_seconds=simplify_seconds, raw_vertices=raw, seed=int(seed))
    finally:
        ou.setLogLevel(level)


class _Checks:
    """The problem's collision model as OMPL's validity tests: one state (a point) or one motion (a segment),
    each against every obstacle grown by the clearance plus the continuous test's margin, and the bounds
    shrunk by the margin (what :meth:`~curveplan.RouteProblem.violations` asks of a chord of a polyline).

    With *shapely*, the obstacles are instead their outlines at a quarter of the test's tolerance, as one
    prepared shapely geometry, grown by that tolerance too (an outline's vertices lie on the boundary, so it can
    lie inside a curved obstacle by that much): a query then costs a shapely call, a tenth of the model's on
    one segment (the model's tests are made for populations); the route is verified by the model all the same.
    """

    def __init__(self, problem: RouteProblem, d: int, shapely_geometry: bool = False) -> None:
        self.model = problem.model
        self.d = d
        self.radius = np.array([problem.clearance + problem.margin])
        self.low = problem.scenario.lower + problem.margin
        self.high = problem.scenario.upper - problem.margin
        box = np.asarray(problem.scenario.search_box, dtype=float)
        self.box_low, self.box_high = box[0::2], box[1::2]  # the inner vertices' box (the family's bounds)
        self.union: Any = None
        if shapely_geometry and problem.scenario.obstacles:
            import shapely

            if d != 2:
                raise InapplicableError("optimizer 'ompl': validity = \"shapely\" is for 2-D scenarios")
            tolerance = problem.test_tolerance / 4.0
            self.union = shapely.union_all([shapely.Polygon(ob.outline(tolerance))
                                            for ob in problem.scenario.obstacles])
            shapely.prepare(self.union)
            self.grown = float(self.radius[0]) + tolerance

    def _point(self, state: Any) -> np.ndarray:
        return np.array([state[j] for j in range(self.d)])

    def _clear(self, a: np.ndarray, b: np.ndarray) -> bool:
        if self.model.n_obstacles == 0:
            return True
        if self.union is not None:
            import shapely

            piece = shapely.Point(a) if np.array_equal(a, b) else shapely.LineString([a, b])
            return not bool(shapely.dwithin(self.union, piece, self.grown))
        return not bool(self.model.pieces_violate(a[None, None], b[None, None], self.radius).any())

    def _placed(self, p: np.ndarray) -> bool:
        """*p* lies inside the bounds shrunk by the margin. (The space is the control-point box, grown to take
        the start and goal where they lie outside it: a state is also a point of a motion, so the box itself
        cannot be asked of states, and a path whose vertex lies outside it is not a route of the family.)"""
        return bool(((p >= self.low) & (p <= self.high)).all())

    def state_valid(self, state: Any) -> bool:
        p = self._point(state)
        return self._placed(p) and self._clear(p, p)

    def motion_valid(self, a: Any, b: Any) -> bool:
        """The segment a -> b; *a* is valid (OMPL's contract), *b* is checked here."""
        q = self._point(b)
        return self._placed(q) and self._clear(self._point(a), q)


def _motion_validator(ob: Any, si: Any, checks: _Checks) -> Any:
    """An ``ompl.base.MotionValidator`` answering by :meth:`_Checks.motion_valid` (the class is made here, where
    ``ompl.base`` is imported)."""

    class SegmentValidator(ob.MotionValidator):
        def checkMotion(self, a: Any, b: Any) -> bool:  # noqa: N802 - OMPL's name
            return checks.motion_valid(a, b)

    return SegmentValidator(si)


def _check_family(family: Any) -> None:
    if family.name != "bspline" or getattr(family.options, "degree", None) != 1:
        raise InapplicableError("optimizer 'ompl' returns polylines: set [path] family = \"bspline\" with "
                                "degree = 1 (its control points are the polyline's vertices)")


def polyline_variables(family: Any, polyline: np.ndarray) -> np.ndarray:
    """The decision variables (k,) of the polyline family (degree-1 B-spline) whose curve is *polyline* (V, d),
    a path from the family's start to its goal.

    The family's m free control points are the inner vertices; when the path has fewer (V - 2 < m), the missing
    m - (V - 2) are inserted on its segments that lie in the control-point box, in proportion to their lengths
    (largest remainders), at equal steps along each: the curve stays the path, point for point.

    :raises InapplicableError: *family* is not a degree-1 B-spline.
    :raises ConfigError: the path has more inner vertices than the family holds (key ``path.control_points``).
    """
    _check_family(family)
    m = family.options.control_points
    line = np.asarray(polyline, dtype=float)
    inner = len(line) - 2
    if inner > m:
        raise ConfigError("path.control_points", f"the planner's path has {inner} inner vertices; the polyline "
                          f"family holds {m}: set control_points to at least {inner} (or simplify the path)")
    seg = np.sqrt((np.diff(line, axis=0) ** 2).sum(axis=1))
    # only a segment whose ends lie in the control-point box has all its points there (the box is convex); the
    # first or last may start outside it, at a start or goal outside the box
    d = line.shape[1]
    low, high = family.lower[:d] - 1e-9, family.upper[:d] + 1e-9
    inside = ((line >= low) & (line <= high)).all(axis=1)
    if not inside[1:-1].all():
        raise InapplicableError("optimizer 'ompl': a vertex of the planner's path lies outside the control-point "
                                "box, so it cannot be a control point of the polyline family")
    eligible = inside[:-1] & inside[1:]
    if m > inner and not eligible.any():
        raise InapplicableError("optimizer 'ompl': the planner's path has no segment inside the control-point box "
                                "to place the polyline family's further vertices on")
    seg = np.where(eligible, seg, 0.0)
    share = seg / seg.sum() if seg.sum() > 0 else eligible / eligible.sum()
    want = (m - inner) * share
    extra = np.floor(want).astype(int)
    extra[np.argsort(-(want - extra), kind="stable")[: (m - inner) - int(extra.sum())]] += 1
    # segment j contributes its start vertex and extra[j] points at steps 1 / (extra[j] + 1) along it
    pieces = extra + 1
    owner = np.repeat(np.arange(len(seg)), pieces)
    step = np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    frac = step / pieces[owner]
    points = line[owner] + frac[:, None] * (line[owner + 1] - line[owner])
    return points[1:].ravel()  # the start is fixed; the last point of the last segment is the goal, excluded


class OmplPlanner(Optimizer):
    """An OMPL planner's path, simplified, as one polyline route (see the module's docstring)."""

    name = "ompl"
    description = "OMPL's sampling planners (RRTConnect, RRTstar, BITstar, PRMstar, ...) as a baseline"
    dependencies = ("ompl",)
    #: it plans in the problem's scenario (``search.problem``), not in the decision box of a bare objective
    needs_problem: ClassVar[bool] = True

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: the ``ompl.geometric`` planner's class name, e.g. RRTConnect, RRTstar, BITstar, PRMstar.
        planner: str = "RRTConnect"
        #: the planner's wall-clock budget, seconds (anytime planners use all of it; the simplification comes
        #: after it, and the run's reported seconds include both).
        time_limit: float = 1.0
        #: the path's simplification: none, shortcut (OMPL's reduceVertices) or max (simplifyMax).
        simplify: Literal["none", "shortcut", "max"] = "max"
        #: how motions are checked: OMPL's discrete check (ompl) or the model's segment test (curveplan).
        motion_check: Literal["ompl", "curveplan"] = "ompl"
        #: what the validity tests ask: the problem's collision model, or the obstacles' outlines in shapely
        #: (2-D; a tenth of the cost per query, see _Checks).
        validity: Literal["model", "shapely"] = "model"
        #: OMPL's state validity checking resolution, a share of the space's extent; None: OMPL's (0.01).
        resolution: float | None = None
        #: the planner's range (longest motion); None: the planner's default. Only for planners with one.
        range: float | None = None

        def __post_init__(self) -> None:
            known = planner_names()
            if self.planner not in known:
                raise ConfigError("planner", f"unknown OMPL planner {self.planner!r}; ompl.geometric has: "
                                  f"{', '.join(known)}")
            check_positive(self.time_limit, "time_limit")
            if self.resolution is not None:
                require_range(self.resolution, "resolution", 0.0, 1.0, low_open=True)
            if self.range is not None:
                check_positive(self.range, "range")
                _, og, _ = _ompl()
                if not hasattr(getattr(og, self.planner), "setRange"):
                    raise ConfigError("range", f"OMPL's {self.planner} has no range")

    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        problem = search.problem
        if not isinstance(problem, RouteProblem):
            raise InapplicableError("optimizer 'ompl' plans in the scenario's free space and needs the problem "
                                    "(Search.problem); a bare objective has none")
        _check_family(problem.family)
        found = plan(problem, self.options, int(rng.integers(1, 2**32)))
        if found.polyline is not None:
            try:
                x = polyline_variables(problem.family, found.polyline)
            except InapplicableError as err:  # a vertex outside the control-point box: no route of the family
                _log.warning("%s; the run records no route", err)
            else:
                search.evaluate(x[None])
        search.end_iteration()


@curveplan.hookimpl
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    return [OmplPlanner]
