"""The route-planning problem: scenario + path family + collision model + constraint handling.

It is kept apart from the optimizer and the budget (as pymoo keeps Problem, Algorithm and Termination
apart), so any optimizer runs on any problem through :meth:`RouteProblem.evaluate`.

Two tests decide whether a route is feasible (``[checker] test``):

- ``"continuous"`` (the default): the whole curve keeps the required clearance from every obstacle and stays
  inside the scenario's bounds (:meth:`RouteProblem.violations`; the inequalities are in its docstring).
- ``"samples"``: the paper's test, no sample closer than the clearance to an obstacle; the bounds are not
  checked and the curve between two samples is not looked at.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Literal, cast

import numpy as np

from .errors import InapplicableError
from .interfaces import CollisionModel, ConstraintHandler, PathFamily, as_population
from .scenario import Scenario
from .shortest_path import ShortestPath, shortest_path

__all__ = ["RouteProblem", "RouteEvaluation", "TESTS"]

#: The feasibility tests, ``[checker] test``.
TESTS = ("continuous", "samples")

#: The largest refinement of a piece (sub-chords per chord) in the continuous test; beyond it the test stays
#: conservative but is no longer tight within its tolerance (reached only for curves whose |P''| bound is
#: about 10^6 times the scene's extent at 700 samples).
MAX_REFINEMENT = 1024

#: The most sample steps one chord of the continuous test spans (:attr:`RouteProblem.chord_stride`).
MAX_STRIDE = 8

#: How many routes of the decision box :attr:`RouteProblem.chord_stride` draws (with its own fixed seed) to
#: choose the stride, and the share of them whose chords must stay within the chord budget at it.
STRIDE_ROUTES, STRIDE_SHARE = 256, 0.9

#: The most points of a verification polyline: a curve that needs more to stay within the verification
#: tolerance (a wild curve whose |P''| bound is huge) is not verified, conservatively, instead of being
#: sampled until memory runs out.
MAX_POLYLINE = 1 << 16

#: About how many array entries one step of an evaluation may hold (64 MiB of floats): a population, a
#: refinement or a verification larger than that is done in chunks of rows, so it costs time, not memory.
CHUNK_ENTRIES = 1 << 23

#: The shortest path of a scenario and clearance, computed once per process (repeated runs of one config).
_shortest = functools.lru_cache(maxsize=64)(shortest_path)


def _chunks(rows: int, per_row: float) -> list[slice]:
    """Slices of ``range(rows)`` of at most :data:`CHUNK_ENTRIES` / *per_row* rows each (at least one)."""
    step = max(1, int(CHUNK_ENTRIES // max(per_row, 1.0)))
    return [slice(i, min(i + step, rows)) for i in range(0, rows, step)]


@dataclasses.dataclass(frozen=True)
class RouteEvaluation:
    """Everything known about a population of routes, arrays over the population P.

    :ivar length: route lengths (P,).
    :ivar fitness: the constraint handler's fitness (P,), maximized.
    :ivar feasible: the verdict of the configured test (``test``) (P,).
    :ivar per_obstacle: True where route p keeps clear of obstacle i by the configured test (P, m); for the
        samples test, the paper's F_obs.
    :ivar test: the configured test, ``"continuous"`` or ``"samples"``.
    :ivar in_bounds: True where route p stays inside the bounds by the continuous test (P,); None for the
        samples test, which does not check them. With :attr:`per_obstacle` it says why a route is infeasible.
    :ivar within_curvature: True where route p never bends more sharply than ``max_curvature`` (P,); None
        without that limit.
    :ivar samples_feasible: the samples test's verdict (P,): no sample closer than the clearance to an
        obstacle (bounds not checked); None unless computed (:meth:`RouteProblem.assess` computes both).
    :ivar continuous_feasible: the continuous test's verdict (P,): the whole curve keeps the clearance and
        stays inside the bounds; None unless computed, or where the family cannot be tested continuously.
    :ivar verified: the independent check at a finer tolerance (P,) (:meth:`RouteProblem.verify`); None
        unless asked for. In continuous mode every feasible route is verified.
    :ivar clearance: smallest distance from the continuous route to any obstacle (P,); None unless asked for.
    :ivar lower_bound: the length of the shortest collision-free polyline from start to goal with the required
        clearance (:func:`curveplan.shortest_path`; in 3-D the straight distance), below which no route can be;
        None unless asked for.
    """

    length: np.ndarray
    fitness: np.ndarray
    feasible: np.ndarray
    per_obstacle: np.ndarray
    test: str = "continuous"
    in_bounds: np.ndarray | None = None
    within_curvature: np.ndarray | None = None
    samples_feasible: np.ndarray | None = None
    continuous_feasible: np.ndarray | None = None
    verified: np.ndarray | None = None
    clearance: np.ndarray | None = None
    lower_bound: float | None = None

    def ratio(self) -> np.ndarray | None:
        """length / lower_bound (P,) of the feasible routes (NaN for the others); None without a bound."""
        if self.lower_bound is None or not 0.0 < self.lower_bound < np.inf:
            return None
        return np.where(self.feasible, self.length / self.lower_bound, np.nan)

    def row(self, p: int) -> dict[str, object]:
        """Plain values of route *p*, for JSON."""
        out: dict[str, object] = {"length": float(self.length[p]), "fitness": float(self.fitness[p]),
                                  "feasible": bool(self.feasible[p]), "test": self.test,
                                  "per_obstacle": [int(v) for v in self.per_obstacle[p]]}
        for key in ("in_bounds", "within_curvature", "samples_feasible", "continuous_feasible"):
            value = getattr(self, key)
            if value is not None:
                out[key] = bool(value[p])
        if self.verified is not None and self.clearance is not None:
            out["verified"] = bool(self.verified[p])
            out["clearance"] = float(self.clearance[p])
        if self.lower_bound is not None:
            ratio = self.ratio()
            out["lower_bound"] = float(self.lower_bound)
            out["ratio"] = None if ratio is None or np.isnan(ratio[p]) else float(ratio[p])
        return out


class RouteProblem:
    """Maximize the constraint handler's fitness of a path family's routes in a scenario.

    :param scenario: the world.
    :param family: the path family, built for *scenario*.
    :param model: the scenario's obstacles compiled by a checker.
    :param constraint: how lengths and violations become fitness.
    :param clearance: the required distance between route and obstacles (robot radius, safety margin).
    :param max_curvature: if given, a sample where the curve bends more sharply than this violates an
        extra constraint (the last row of the violations).
    :param test: ``"continuous"`` or ``"samples"`` (see the module's docstring).
    :param test_tolerance: tau, the continuous test's tolerance: it accepts every route whose true clearance
        exceeds the required one by more than tau (and that keeps more than tau from the bounds); half of tau
        is spent on the chord bound and the margin, half is left to the backend's slack. Default 1e-4 of the
        scenario's extent (:func:`~curveplan.problem_builder.build_problem` passes the checker's ``tolerance``).
    :param tolerance: epsilon, how far the polyline used by :meth:`verify` may stray from the curve; default
        tau / 100 (1e-6 of the scenario's extent for the default tau). It must be below tau / 12.
    :raises InapplicableError: the continuous test is asked for but the family gives no bound of |P''|, or
        the model can measure nothing (no ``distance`` and no ``pieces_violate``).
    """

    def __init__(self, scenario: Scenario, family: PathFamily, model: CollisionModel,
                 constraint: ConstraintHandler, *, clearance: float = 0.0, max_curvature: float | None = None,
                 test: Literal["continuous", "samples"] = "continuous", test_tolerance: float | None = None,
                 tolerance: float | None = None) -> None:
        if test not in TESTS:
            raise ValueError(f"test must be one of {TESTS}, got {test!r}")
        self.scenario = scenario
        self.family = family
        self.model = model
        self.constraint = constraint
        self.clearance = float(clearance)
        self.max_curvature = max_curvature
        self.test = test
        self.test_tolerance = float(test_tolerance if test_tolerance is not None else 1e-4 * scenario.extent)
        self.tolerance = float(tolerance if tolerance is not None else self.test_tolerance / 100.0)
        if not 12.0 * self.tolerance < self.test_tolerance:
            raise ValueError(f"the verification tolerance {self.tolerance} must be below a twelfth of the test's "
                             f"tolerance {self.test_tolerance}")
        if test == "continuous":
            issue = self.continuous_issue
            if issue:
                raise InapplicableError(issue)

    @property
    def continuous_issue(self) -> str | None:
        """Why routes of this problem cannot be tested continuously, or None when they can."""
        if not self.family.has_acceleration_bound:
            return (f"path family {self.family.name!r} gives no bound of |P''(t)|, so its curves cannot be tested "
                    "between samples; set test = \"samples\"")
        if not self.model.can_test_pieces:
            return f"{type(self.model).__name__} tests no curve pieces (no distance, no pieces_violate)"
        return self.family.chord_issue()

    @property
    def n_var(self) -> int:
        """The number k of decision variables."""
        return self.family.n_var

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the decision variables (k,)."""
        return self.family.lower

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the decision variables (k,)."""
        return self.family.upper

    @property
    def margin(self) -> float:
        """m = 3 epsilon: what the continuous test adds to the clearance (and keeps from the bounds) beyond the
        chord bound, so that :meth:`verify` confirms every route it accepts (2 epsilon) with epsilon to spare
        for rounding."""
        return 3.0 * self.tolerance

    @property
    def chord_budget(self) -> float:
        """delta_max = (tau / 2 - m) / 2: the largest chord deviation the continuous test accepts without
        refining a piece, so that 2 delta + m <= tau / 2."""
        return (self.test_tolerance / 2.0 - self.margin) / 2.0

    @functools.cached_property
    def chord_stride(self) -> int:
        """k: the continuous test's chords join every k-th sample (and the family's kinks,
        ``PathFamily.chord_breaks``), so a chord spans at most k pieces; computed once per problem.

        Each chord strays from its curve by at most (k h)^2 / 8 M (see :meth:`violations`), so k is a trade: a
        longer chord costs the routes whose bound M is large a refinement, more chords cost every route. k is
        the largest stride (at most :data:`MAX_STRIDE`) at which the chords of :data:`STRIDE_SHARE` of
        :data:`STRIDE_ROUTES` routes drawn uniformly from the decision box (a generator of its own, seed 0, so
        the same problem has the same k) need no refinement; 1 when the box is unbounded. The verdicts are
        the test's whatever k is (conservative and tight within tau); k changes what a verdict costs, and how
        finely the violated share of a route is counted (per chord of k pieces). At the paper's scenes k is
        2 or 3, and an evaluation costs 0.6x what it costs at k = 1 (docs/performance.md)."""
        family = self.family
        if not (np.isfinite(self.lower).all() and np.isfinite(self.upper).all()):
            return 1
        X = np.random.default_rng(0).uniform(self.lower, self.upper, (STRIDE_ROUTES, self.n_var))
        bound = float(np.quantile(family.acceleration_bound(X), STRIDE_SHARE))
        if not bound > 0.0:
            return MAX_STRIDE if bound == 0.0 else 1
        steps = (family.samples - 1) * np.sqrt(8.0 * self.chord_budget / bound)  # delta = budget at this step
        return int(np.clip(np.floor(steps), 1, MAX_STRIDE))

    @functools.cached_property
    def _chord_ends(self) -> np.ndarray:
        """The samples the continuous test's chords join: every :attr:`chord_stride`-th, the last one and the
        family's kinks."""
        n = self.family.samples
        return np.union1d(np.r_[np.arange(0, n - 1, self.chord_stride), n - 1], self.family.chord_breaks())

    def violations(self, params: object, test: str | None = None) -> np.ndarray:
        """Constraint violations (P, c, N) of decision variables (P, k) by *test* (default: the configured one).

        **samples**: N = n samples; rows: the m obstacles (sample j closer than or at the clearance to
        obstacle i, i.e. inside it for clearance 0), then the curvature limit if any.

        **continuous**: N chords, chord j the curve between samples s_j and s_(j+1), the samples joined being
        every k-th (k = :attr:`chord_stride`), the last one and the family's kinks; rows: the m obstacles, the
        bounds (a wall), then the curvature limit if any (at any sample from s_j to s_(j+1), a per-sample
        test). With h the longest chord's parameter step (k / (n - 1)), M_p the family's bound of |P''| over
        [0, 1] (``acceleration_bound``) and delta_p = h^2 / 8 M_p, every curve point between a chord's ends
        lies within delta_p of the chord (the error of linear interpolation). A chord is tested with radius
        r_p = c + delta_p + m (c the clearance, m :attr:`margin`) by the model's
        :meth:`~curveplan.CollisionModel.pieces_violate`; against the bounds its box grown by delta_p + m must
        lie inside them. A route whose delta_p exceeds :attr:`chord_budget` has its flagged chords refined:
        each cut into R (a power of two) sub-chords with delta_p / R^2 <= delta_max, and a chord violates only
        if it and one of its sub-chords do. The inequalities, with d the distance from an obstacle
        (the model's, exact or a lower bound of the true one) and s the backend's slack (``pieces_violate``
        may say True up to s beyond the radius):

        - conservative: a chord passes only if d(chord) > c + delta + m, so every curve point keeps
          d > c + m > c; and a curve point is within delta of the chord box, so it stays inside the bounds.
        - tight: a route whose true clearance D exceeds c + tau and that keeps more than tau from the bounds
          passes: each chord keeps D - delta, and D - delta > c + delta + m + s because
          2 delta + m <= tau / 2 and s <= tau / 2.
        - agreement with :meth:`verify`: a passed curve keeps d > c + m from the model's obstacles and m from
          the bounds; verify's polyline strays from it by at most epsilon, so it measures more than
          c + m - epsilon and verifies if that exceeds c + epsilon: m >= 2 epsilon suffices, m = 3 epsilon
          is used.
        """
        X = as_population(params, self.n_var, "violations")
        test = test or self.test
        if test == "samples":
            violated = self.model.within(self.family.points(X), self.clearance)
        else:
            violated = self._continuous(X)
        if self.max_curvature is not None:
            bent = self.family.curvature(X) > self.max_curvature
            if test != "samples":
                bent = np.logical_or.reduceat(bent[:, :-1] | bent[:, 1:], self._chord_ends[:-1], axis=1)
            violated = np.concatenate([violated, bent[:, None, :]], axis=1)
        return violated

    def _continuous(self, X: np.ndarray) -> np.ndarray:
        """The continuous test's obstacle and bounds rows (P, m + 1, N chords) (see :meth:`violations`)."""
        family = self.family
        ends = self._chord_ends
        h = self.chord_stride / (family.samples - 1)
        bound = family.acceleration_bound(X)
        delta = h * h / 8.0 * bound
        points = family.points(X)
        if len(ends) < family.samples:
            points = points[:, ends]
        violated = self._pieces(points, delta)
        need = h * np.sqrt(bound / (8.0 * self.chord_budget))
        if not (need > 1.0).any():
            return violated
        flagged = violated.any(axis=1) & (need > 1.0)[:, None]  # (P, N): chords the base pass cannot decide
        if not flagged.any():
            return violated
        # each flagged chord is refined by its own bound (at most the curve's: a B-spline's bends are in a few
        # knot spans), into R sub-chords with h^2 / 8 M_pj / R^2 <= delta_max; R = 1 tests the chord again
        # with its own, smaller, deviation
        routes = flagged.any(axis=1)
        local = family.chord_acceleration_bounds(X[routes], family.t[ends])
        whole = bound[routes, None]  # where a chord's bound is not a number (NaN variables), the curve's
        local_all = np.zeros(flagged.shape)
        local_all[routes] = h * h / 8.0 * np.where(np.isfinite(local), np.minimum(local, whole), whole)
        refine = np.exp2(np.ceil(np.log2(np.maximum(np.sqrt(local_all / self.chord_budget), 1.0))))
        refine = np.minimum(refine, MAX_REFINEMENT).astype(int)
        for r in np.unique(refine[flagged]):
            routes, pieces = np.nonzero(flagged & (refine == r))
            violated[routes, :, pieces] &= self._refined(X, routes, pieces, int(r), local_all[routes, pieces] / r**2)
        return violated

    def _refined(self, X: np.ndarray, routes: np.ndarray, pieces: np.ndarray, r: int,
                 delta: np.ndarray) -> np.ndarray:
        """Rows (K, m + 1) of K chords (route, chord index) cut into r sub-chords each, with sub-chord
        deviation *delta* (K,): True where any sub-chord of the chord violates the row."""
        t = self.family.t[self._chord_ends]
        out = np.empty((routes.size, self.model.n_obstacles + 1), dtype=bool)
        s = np.arange(r + 1) / r
        # the pieces' sub-chords are computed for every route of a chunk at every piece of the chunk (one call
        # with shared t); chunks of routes keep that cross product within CHUNK_ENTRIES
        unique_routes = np.unique(routes)
        width = np.unique(pieces).size * (r + 1) * (self.n_var / self.scenario.dim + self.model.n_obstacles + 8.0)
        for part in _chunks(unique_routes.size, width):
            keep = np.isin(routes, unique_routes[part])
            chunk_routes, local = np.unique(routes[keep], return_inverse=True)
            chunk_pieces, slot = np.unique(pieces[keep], return_inverse=True)
            grid = t[chunk_pieces, None] + (t[chunk_pieces + 1] - t[chunk_pieces])[:, None] * s  # (J, r + 1)
            fine = self.family.points(X[chunk_routes], grid.ravel()).reshape(len(chunk_routes), len(chunk_pieces),
                                                                              r + 1, -1)
            sub = fine[local, slot]  # (K, r + 1, 2): each piece as one row of r sub-chords
            out[keep] = self._pieces(sub, delta[keep]).any(axis=2)
        return out

    def _pieces(self, points: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Rows (P, m + 1, N) for the chords joining consecutive *points* (P, N + 1, d) of curves that stray
        from them by at most *delta* (P,): the obstacles grown by c + delta + m, then the bounds shrunk by
        delta + m."""
        a, b = points[:, :-1], points[:, 1:]
        P, N = a.shape[:2]
        grow = (delta + self.margin)[:, None]
        low, high = self.scenario.lower, self.scenario.upper
        piece, obstacle = self.model.pieces_violate_pairs(a, b, self.clearance + delta + self.margin)
        rows = self.model.n_obstacles + 1
        out = np.zeros((P, rows, N), dtype=bool)  # written where the pairs say: sparse among many obstacles
        out.reshape(-1)[(piece // N * rows + obstacle) * N + piece % N] = True
        # the wall, per chord only for the routes whose box (of all their points) grown by delta + m leaves the
        # bounds: for the others no chord's box can
        near = np.flatnonzero(((points.min(axis=1) - grow < low) | (points.max(axis=1) + grow > high)).any(axis=1))
        if near.size:
            a, b, grow = a[near], b[near], grow[near]
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            out[near, -1] = ((lo - grow[..., None] < low) | (hi + grow[..., None] > high)).any(axis=-1)
        return out

    def evaluate(self, params: object, *, verify: bool = False) -> RouteEvaluation:
        """Evaluate decision variables (P, k) or (k,) as one population by the configured test; with
        *verify*, also the other test's verdict where it applies and :meth:`verify`, which costs more.

        A population whose arrays would exceed :data:`CHUNK_ENTRIES` is evaluated in chunks of rows."""
        X = as_population(params, self.n_var, "evaluate")
        parts = _chunks(len(X), self._entries_per_route)
        if len(parts) == 1:
            return self._evaluate(X, verify)
        done = [self._evaluate(X[part], verify) for part in parts]
        fields = {f.name: getattr(done[0], f.name) for f in dataclasses.fields(RouteEvaluation)}
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                fields[name] = np.concatenate([getattr(d, name) for d in done])
        return RouteEvaluation(**fields)

    @property
    def _entries_per_route(self) -> float:
        """About how many array entries evaluating one route takes: its samples times the basis width, the
        obstacles and a few coordinates."""
        return self.family.samples * (self.n_var / self.scenario.dim + self.model.n_obstacles + 8.0)

    def _evaluate(self, X: np.ndarray, verify: bool) -> RouteEvaluation:
        violated = self.violations(X)
        m = self.model.n_obstacles
        # (the verdicts are arrays (P,): any() over axes of a 3-D array; numpy's stubs also allow a scalar)
        rows = cast(np.ndarray, violated.any(axis=2))  # (P, c): which constraints each route violates anywhere
        feasible = cast(np.ndarray, ~rows.any(axis=1))
        verdicts: dict[str, np.ndarray] = {self.test: feasible}
        verified = clearance = None
        if verify:
            other = "samples" if self.test == "continuous" else "continuous"
            if other == "samples" or self.continuous_issue is None:
                verdicts[other] = cast(np.ndarray, ~self.violations(X, other).any(axis=(1, 2)))
            verified, clearance = self.verify(X)
        length = self.family.length(X)
        fitness = self.constraint.fitness(length, violated)
        # a route with a NaN or infinite decision variable is no route: never feasible, below every other one
        invalid = ~np.isfinite(X).all(axis=1)
        if invalid.any():
            fitness[invalid] = -np.inf
            for verdict in (*verdicts.values(), *(() if verified is None else (verified,))):  # feasible among them
                verdict[invalid] = False
        in_bounds = ~rows[:, m] if self.test == "continuous" else None
        within_curvature = ~rows[:, -1] if self.max_curvature is not None else None
        return RouteEvaluation(length=length, fitness=fitness, feasible=feasible,
                               per_obstacle=~rows[:, :m], test=self.test, in_bounds=in_bounds,
                               within_curvature=within_curvature,
                               samples_feasible=verdicts.get("samples"),
                               continuous_feasible=verdicts.get("continuous"), verified=verified,
                               clearance=clearance)

    @property
    def can_verify(self) -> bool:
        """Whether routes can be verified: the family bounds |P''| and the model computes distances."""
        return self.family.has_acceleration_bound and self.model.has_distance

    def assess(self, params: object) -> RouteEvaluation:
        """:meth:`evaluate` with both verdicts and with verification where the family and checker support it
        (``verified`` and ``clearance`` are None where they do not, see :attr:`can_verify`): what results
        report; with the :attr:`lower_bound`."""
        return dataclasses.replace(self.evaluate(params, verify=self.can_verify), lower_bound=self.lower_bound)

    @property
    def shortest(self) -> ShortestPath:
        """The shortest collision-free polyline from start to goal that keeps the required clearance
        (:func:`curveplan.shortest_path`; in 3-D the straight segment). Computed once per scenario and
        clearance in a process (cached), so repeated runs of one config do not pay for it again."""
        return _shortest(self.scenario, self.clearance)

    @property
    def lower_bound(self) -> float:
        """The length of :attr:`shortest`: no route of any family is shorter (inf when none connects)."""
        return self.shortest.length

    def verify(self, params: object) -> tuple[np.ndarray, np.ndarray]:
        """Check the continuous routes independently of the test, at the finer tolerance epsilon:
        ``(verified (P,), clearance (P,))``.

        Each curve is replaced by a polyline that strays from it by at most epsilon (``tolerance``,
        :meth:`PathFamily.polyline`); the checker's segment distances (exact, or lower bounds) to the obstacles
        give its clearance, within epsilon of the curve's (:meth:`CollisionModel.verify_polylines`, which a
        model with a stricter test of its own, such as a robot's meshes, replaces). A route is verified only if
        that clearance, less epsilon, exceeds the required clearance and every polyline vertex keeps more than
        epsilon inside the bounds: conservative, never optimistic. (A curvature limit is checked on the samples
        only.) A curve that needs more than :data:`MAX_POLYLINE` points for that is not verified and its
        clearance is NaN.
        Routes are done in chunks of similar polyline sizes, so that one wild curve does not make every other
        one dense.
        """
        X = as_population(params, self.n_var, "verify")
        eps = self.tolerance
        size = self.family.polyline_size(X, eps)
        verified, clearance = np.zeros(len(X), dtype=bool), np.full(len(X), np.nan)
        order = np.flatnonzero(size <= MAX_POLYLINE)
        order = order[np.argsort(size[order], kind="stable")]
        low, high = self.scenario.lower + eps, self.scenario.upper - eps
        per_row = size[order[-1]] * self._entries_per_route / self.family.samples if order.size else 1.0
        for part in _chunks(order.size, per_row):
            rows = order[part]
            polyline = self.family.polyline(X[rows], eps)
            free, clearance[rows] = self.model.verify_polylines(polyline, eps, self.clearance)
            inside = ((polyline > low) & (polyline < high)).all(axis=(1, 2))
            verified[rows] = free & inside
        return verified, clearance

    def objective(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(fitness, feasible)`` of X (P, k): the objective a :class:`~curveplan.search.Search` counts."""
        ev = self.evaluate(X)
        return ev.fitness, ev.feasible
