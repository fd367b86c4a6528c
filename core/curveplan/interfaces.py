"""The plugin contracts: path families, obstacle checkers, optimizers and constraint handling.

Each contract is an abstract base class. A plugin subclass sets the class attributes ``name`` (lowercase,
``[a-z0-9_-]``), ``description`` (one line) and ``Options`` (a frozen dataclass of its config keys, see
:mod:`curveplan.options`), and implements the underscore methods. The public methods of the base classes check
shapes and call those, as pymoo's ``evaluate`` calls ``_evaluate``.

Array layout, everywhere: rows are individuals. Decision variables are ``(P, k)`` for a population of P,
curve points ``(P, n, d)`` for n samples in d dimensions (the scenario's ``dim``: 2 or 3, or the joints of a
robot's configuration space), collision answers
``(P, m, n)`` for m obstacles.
(scipy's vectorized ``differential_evolution`` uses the transposed ``(k, P)``; wrappers convert.)
"""

from __future__ import annotations

import abc
import argparse
import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .errors import InapplicableError
from .fit import fit as fit_polyline
from .fit import least_squares_at
from .obstacles import Solid
from .options import NoOptions, require_dims
from .result import OptimizeResult
from .search import Budget, Search, SearchStopped

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["PathFamily", "Checker", "CollisionModel", "Optimizer", "ConstraintHandler", "Command",
           "as_population"]


def as_population(params: Any, k: int, who: str) -> np.ndarray:
    """*params* as a float array of shape (P, k); a single vector (k,) becomes (1, k).

    :raises ValueError: the trailing dimension is not *k*, naming *who* and the expected shape.
    """
    x = np.asarray(params, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != k:
        raise ValueError(f"{who}: expected decision variables of shape (P, {k}) or ({k},), got {np.shape(params)}")
    return x


class _Plugin:
    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    Options: ClassVar[type] = NoOptions
    #: distributions the plugin runs on beyond curveplan's own, listed in result.json's versions when used.
    dependencies: ClassVar[tuple[str, ...]] = ()

    def __init__(self, options: Any = None) -> None:
        self.options = options if options is not None else self.Options()


class PathFamily(_Plugin, abc.ABC):
    """A family of curves from a scenario's start to its goal, parametrized by k decision variables.

    Built once per problem: ``Family(scenario, options, samples=700)``. It may raise
    :class:`~curveplan.errors.InapplicableError` when the scenario does not suit it.

    A subclass implements the hooks under "to override" below: :meth:`_variables`, :meth:`_points` and
    :meth:`_derivative` always; :meth:`_control_points`, :meth:`_acceleration_bound`,
    :meth:`_chord_acceleration_bounds`, :meth:`_chord_issue`,
    :meth:`_chord_breaks` and :meth:`_fit` where it can do better than the default. Everything else calls the
    hooks through the public methods, which check shapes (as pymoo's ``evaluate`` calls ``_evaluate``). The
    curve parameter t runs over [0, 1]; ``t=None`` means the family's ``samples`` equally spaced values, for
    which subclasses should cache what they can.

    :param scenario: start, goal and the control-point search box.
    :param options: an instance of the family's ``Options``.
    :param samples: the number n of curve points checked and used for the length (the paper: 700).
    :cvar has_acceleration_bound: whether the family implements :meth:`_acceleration_bound`, which
        :meth:`polyline` and so the verification of its routes need; set by the class itself.
    :cvar dims: the scenario dimensions the family handles, ``(2,)`` by default; ``(2, 3)`` for a family
        whose points have the scenario's ``dim`` coordinates; :data:`curveplan.plugin.ANY_DIMS` for one that
        also works in an arm's configuration space (one coordinate per joint).
    """

    has_acceleration_bound: ClassVar[bool] = False
    #: the dimensions of the scenarios the family draws curves in: (2,) unless the family says (2, 3); a
    #: scenario of another dimension makes it inapplicable (checked before the family is built for a run).
    dims: ClassVar[tuple[int, ...]] = (2,)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.has_acceleration_bound = cls._acceleration_bound is not PathFamily._acceleration_bound

    def __init__(self, scenario: Scenario, options: Any = None, samples: int = 700) -> None:
        require_dims("path family", self.name, self.dims, scenario.dim)
        super().__init__(options)
        self.scenario = scenario
        self.samples = int(samples)
        self.t = np.linspace(0.0, 1.0, self.samples)
        names, lower, upper = self._variables()
        self.variables: tuple[str, ...] = tuple(names)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self._simpson_weights = simpson_weights(self.t)

    @property
    def n_var(self) -> int:
        """The number k of decision variables."""
        return len(self.variables)

    def points(self, params: Any, t: np.ndarray | None = None) -> np.ndarray:
        """Curve points, shape (P, n, d), for decision variables (P, k) or (k,) at parameters *t* (n,)."""
        return self._points(as_population(params, self.n_var, self.name), t)

    def derivative(self, params: Any, t: np.ndarray | None = None, order: int = 1) -> np.ndarray:
        """The *order*-th derivative dP/dt, shape (P, n, d), at parameters *t*."""
        return self._derivative(as_population(params, self.n_var, self.name), t, order)

    def length(self, params: Any) -> np.ndarray:
        """Arc length of each curve, shape (P,): by default Simpson's rule over |P'(t)| at the ``samples``
        points (a family with kinks between its samples gives its exact length instead: :meth:`_length`)."""
        return self._length(as_population(params, self.n_var, self.name))

    def control_points(self, params: Any) -> np.ndarray | None:
        """The control polygon of each curve, shape (P, m, d), for plots; None when the family has none."""
        return self._control_points(as_population(params, self.n_var, self.name))

    def curvature(self, params: Any, t: np.ndarray | None = None) -> np.ndarray:
        """Unsigned curvature |P' x P''| / |P'|^3 of each curve, shape (P, n), at parameters *t* (in the plane
        |x'y'' - y'x''| / |P'|^3).

        Where the speed |P'| vanishes the curvature is undefined and returned as inf.
        """
        d1, d2 = self.derivative(params, t, 1), self.derivative(params, t, 2)
        if d1.shape[-1] == 2:
            cross = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
        elif d1.shape[-1] == 3:
            cross = np.sqrt((np.cross(d1, d2) ** 2).sum(axis=-1))
        else:  # |P' x P''| in any dimension, by Lagrange's identity |a|^2 |b|^2 - (a . b)^2
            gram = (d1**2).sum(axis=-1) * (d2**2).sum(axis=-1) - (d1 * d2).sum(axis=-1) ** 2
            cross = np.sqrt(np.maximum(gram, 0.0))
        speed3 = (d1**2).sum(axis=-1) ** 1.5
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(speed3 > 0.0, cross / np.where(speed3 > 0.0, speed3, 1.0), np.inf)

    def acceleration_bound(self, params: Any) -> np.ndarray:
        """An upper bound (P,) of |P''(t)| over [0, 1] for each curve (:meth:`_acceleration_bound`).

        :raises TypeError: the family gives no bound (``has_acceleration_bound`` is False).
        :raises ValueError: the hook's answer is not one number per route.
        """
        X = as_population(params, self.n_var, self.name)
        bound = np.asarray(self._acceleration_bound(X), dtype=float)
        if bound.shape != (len(X),):
            raise ValueError(f"{self.name}: _acceleration_bound must give shape ({len(X)},), got {bound.shape}")
        return bound

    def chord_acceleration_bounds(self, params: Any, t: Any) -> np.ndarray:
        """Upper bounds (P, J - 1) of |P''| over each interval [t_j, t_(j+1)] of the sorted parameters *t* (J,)
        (:meth:`_chord_acceleration_bounds`): never above :meth:`acceleration_bound`, and below it where the
        family knows where its curves bend (a B-spline's knot spans). The continuous test refines a chord by
        its own bound (:meth:`~curveplan.RouteProblem.violations`).

        :raises ValueError: the hook's answer is not one number per route and interval.
        """
        X = as_population(params, self.n_var, self.name)
        t = np.asarray(t, dtype=float)
        bound = np.asarray(self._chord_acceleration_bounds(X, t), dtype=float)
        if bound.shape != (len(X), len(t) - 1):
            raise ValueError(f"{self.name}: _chord_acceleration_bounds must give shape ({len(X)}, {len(t) - 1}), "
                             f"got {bound.shape}")
        return bound

    def chord_issue(self) -> str | None:
        """Why the chords between the ``samples`` do not stay within h^2 / 8 x :meth:`acceleration_bound` of
        the curves (:meth:`_chord_issue`), or None; the continuous test refuses the family when there is one."""
        issue = self._chord_issue()
        if issue is not None and not isinstance(issue, str):
            raise TypeError(f"{self.name}: _chord_issue must give a str or None, got {type(issue).__name__}")
        return issue

    def chord_breaks(self) -> np.ndarray:
        """The sorted, distinct indices (b,) of the samples at which the curve may have a kink
        (:meth:`_chord_breaks`), where the continuous test's chords end.

        :raises ValueError: the hook's answer is not integers in [0, samples - 1].
        """
        breaks = np.asarray(self._chord_breaks())
        if breaks.ndim != 1 or (breaks.size and (breaks.dtype.kind not in "iu" or breaks.min() < 0
                                                 or breaks.max() >= self.samples)):
            raise ValueError(f"{self.name}: _chord_breaks must give sample indices in [0, {self.samples - 1}], got "
                             f"{breaks!r}")
        return np.unique(breaks)

    def fit_at(self, t: Any, target: Any, guess: Any = None) -> np.ndarray:
        """The decision variables (k,) whose curve's points at the parameters *t* (n,) come closest to
        *target* (n, d) in the least-squares sense (:meth:`_fit`), from *guess* (k,) where the hook iterates.
        Not clipped to the bounds. What :func:`curveplan.fit.fit` fits a polyline with.

        :raises ValueError: the shapes disagree.
        """
        t, target = np.asarray(t, dtype=float), np.asarray(target, dtype=float)
        d = self.scenario.dim
        if t.ndim != 1 or target.shape != (len(t), d):
            raise ValueError(f"{self.name}: fit_at expected parameters (n,) and targets (n, {d}), got {t.shape} and "
                             f"{target.shape}")
        if guess is not None:
            guess = as_population(guess, self.n_var, self.name)[0]
        x = np.asarray(self._fit(t, target, guess), dtype=float)
        if x.shape != (self.n_var,):
            raise ValueError(f"{self.name}: _fit must give shape ({self.n_var},), got {x.shape}")
        return x

    def fit(self, polyline: Any) -> np.ndarray:
        """The decision variables (k,) of the family's curve closest to *polyline* (V, d), within the bounds:
        :func:`curveplan.fit.fit`, where the algorithm is described."""
        return fit_polyline(self, polyline)

    def polyline_size(self, params: Any, tolerance: float) -> np.ndarray:
        """The number of points (P,) :meth:`polyline` needs for each curve to stay within *tolerance*.

        Between t0 and t0 + h a chord deviates from a C2 curve by at most h^2 / 8 max|P''| (the error of
        linear interpolation), so the count follows from :meth:`acceleration_bound`; at least ``samples``.
        """
        X = as_population(params, self.n_var, self.name)
        with np.errstate(invalid="ignore", over="ignore"):
            need = 1.0 + np.ceil(np.sqrt(self.acceleration_bound(X) / (8.0 * tolerance)))
        return np.maximum(np.nan_to_num(need, nan=np.inf), self.samples)

    def polyline(self, params: Any, tolerance: float) -> np.ndarray:
        """Points (P, N, d) at equally spaced t whose chords stay within *tolerance* of each curve (N the
        largest :meth:`polyline_size` of the population, which callers bound). A route whose polyline keeps a
        distance d from an obstacle keeps at least d - tolerance: the basis of a conservative verification.
        """
        X = as_population(params, self.n_var, self.name)
        n = int(np.max(self.polyline_size(X, tolerance)))
        return self._points(X, None if n == self.samples else np.linspace(0.0, 1.0, n))  # None: the samples' t

    # -- to override ----------------------------------------------------------------------------------------
    # Required: _variables, _points, _derivative. Optional, with the defaults below: _length, _control_points,
    # _acceleration_bound, _chord_acceleration_bounds, _chord_issue, _chord_breaks, _fit. Called only through
    # the public methods above; _combine is a helper for families linear in their control points.

    @abc.abstractmethod
    def _variables(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Names of the k decision variables, their lower and upper bounds (k,) each."""

    @abc.abstractmethod
    def _points(self, params: np.ndarray, t: np.ndarray | None) -> np.ndarray:
        """(P, k) -> (P, n, d) at *t*, or at ``self.t`` when *t* is None."""

    @abc.abstractmethod
    def _derivative(self, params: np.ndarray, t: np.ndarray | None, order: int) -> np.ndarray:
        """(P, k) -> (P, n, d), the *order*-th derivative with respect to t."""

    def _length(self, params: np.ndarray) -> np.ndarray:
        """(P, k) -> arc lengths (P,). The default is Simpson's rule over |P'(t)| at the samples.

        The rule is scipy.integrate.simpson's (Cartwright's correction for an even count), applied as a
        fixed weight vector so that a population costs one matrix product. The speed is summed per
        coordinate rather than with ``np.linalg.norm`` or ``np.hypot``, which are several times slower
        on these shapes here (benchmarks/), from one array of squares. It is exact to the rule's order only
        where |P'| is smooth; a family whose speed jumps between samples (a polyline) overrides it.
        """
        squares = np.square(self._derivative(params, None, 1))  # (P, n, d), d >= 2; each plane contiguous
        speed = squares[..., 0] + squares[..., 1]
        for j in range(2, squares.shape[-1]):
            speed += squares[..., j]
        return np.sqrt(speed, out=speed) @ self._simpson_weights

    def _control_points(self, params: np.ndarray) -> np.ndarray | None:
        """(P, k) -> the control polygons (P, m, d) for plots; None (the default) when the family has none."""
        return None

    def _acceleration_bound(self, params: np.ndarray) -> np.ndarray:
        """(P, k) -> an upper bound (P,) of |P''(t)| over [0, 1] for each curve, needed by :meth:`polyline` and
        by the continuous test (:meth:`~curveplan.RouteProblem.violations`).

        A family that cannot bound it leaves this as is (``has_acceleration_bound`` is then False), and
        routes of that family can be neither verified nor tested continuously.
        """
        raise TypeError(f"path family {self.name!r} gives no bound of |P''(t)|; its routes cannot be verified")

    def _chord_acceleration_bounds(self, params: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(P, k), t (J,) -> upper bounds (P, J - 1) of |P''| over each [t_j, t_(j+1)]; by default
        :meth:`_acceleration_bound` for every interval."""
        return np.repeat(self._acceleration_bound(params)[:, None], len(t) - 1, axis=1)

    def _chord_issue(self) -> str | None:
        """Why the chords between this family's ``samples`` do not stay within h^2 / 8 x
        :meth:`_acceleration_bound` of its curves (e.g. kinks between samples), or None (the default)."""
        return None

    def _chord_breaks(self) -> np.ndarray:
        """Indices of the samples at which the curve may have a kink (|P''| unbounded there, as at a degree-1
        B-spline's knots): the continuous test's chords, which may join samples several steps apart
        (:attr:`~curveplan.RouteProblem.chord_stride`), end at each of them. None by default."""
        return np.empty(0, dtype=np.int64)

    def _fit(self, t: np.ndarray, target: np.ndarray, guess: np.ndarray | None) -> np.ndarray:
        """The decision variables (k,) minimizing the squared distances between the curve's points at *t*
        (n,) and *target* (n, d), starting from *guess* (k,) when given (else the middle of the bounds).

        The default is scipy.optimize.least_squares within the bounds
        (:func:`curveplan.fit.least_squares_at`); a family whose points are linear in its decision variables
        overrides it with the exact linear solve (:func:`curveplan.fit.fit_control_points` for control points).
        """
        return least_squares_at(self, t, target, guess)

    @staticmethod
    def _combine(basis: np.ndarray, control: np.ndarray) -> np.ndarray:
        """Control points (P, m, d) weighted by a basis (n, m): points (P, n, d), for families that are
        linear in their control points (Bezier, B-spline).

        Computed coordinate-plane first, as one matrix product (d P, m) @ (m, n) (a third faster than the
        batched (d, P, m) @ (m, n) at the paper's sizes), and returned as a (P, n, d) view, so that each
        coordinate ``points[..., j]`` is contiguous for the checkers.
        """
        P, m, d = control.shape
        planes = control.transpose(2, 0, 1).reshape(d * P, m) @ np.ascontiguousarray(basis.T)
        return planes.reshape(d, P, -1).transpose(1, 2, 0)


def simpson_weights(t: np.ndarray) -> np.ndarray:
    """w such that ``y @ w == scipy.integrate.simpson(y, x=t)`` for every y sampled at the equally spaced t.

    Written out rather than taken from ``simpson(np.eye(n), x=t)``: importing scipy.integrate costs a third
    of a second at start-up, and the identity matrix is n x n. With spacing h: the composite rule
    h/3 (1, 4, 2, 4, ..., 4, 1) over an odd number of points; for an even number, that rule over all but the
    last point plus Cartwright's correction of the last interval, which for equal spacing weighs the last
    three points -h/12, 2h/3, 5h/12 (scipy >= 1.11). Two points: the trapezoid.
    """
    n = len(t)
    h = (t[-1] - t[0]) / (n - 1)
    w = np.zeros(n)
    if n == 2:
        w[:] = h / 2.0
        return w
    odd = n if n % 2 else n - 1
    w[:odd:2] = 2.0 * h / 3.0
    w[1:odd:2] = 4.0 * h / 3.0
    w[0] = w[odd - 1] = h / 3.0
    if odd < n:
        w[-3:] += (-h / 12.0, 2.0 * h / 3.0, 5.0 * h / 12.0)
    return w


class CollisionModel(abc.ABC):
    """A scenario's obstacles compiled by a checker; answers queries for whole populations of points.

    A backend implements :meth:`inside` and :meth:`distance`; :meth:`within` and :meth:`clearance` follow.

    :ivar n_obstacles: m, the number of obstacles, in the scenario's order.
    :cvar has_distance: whether the model implements :meth:`distance`, which clearance margins and
        verification need; set by the class itself.
    :cvar can_test_pieces: whether the model answers the continuous test's :meth:`pieces_violate` (its own,
        or the default's from :meth:`distance`); set by the class itself.
    """

    n_obstacles: int
    has_distance: ClassVar[bool] = False
    can_test_pieces: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.has_distance = cls.distance is not CollisionModel.distance
        cls.can_test_pieces = cls.has_distance or cls.pieces_violate is not CollisionModel.pieces_violate

    @abc.abstractmethod
    def inside(self, points: np.ndarray) -> np.ndarray:
        """For points (P, n, d), a bool array (P, m, n): True where point j of route p is inside obstacle i
        (boundary included). ``~inside`` is the paper's F_value per obstacle and point."""

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Euclidean distance (P, m, N) from each segment a[p, j] -> b[p, j] (a, b shaped (P, N, d)) to each
        obstacle: 0 where the segment touches, crosses or lies inside it. A segment with a == b is a point.

        Exact, or a lower bound: never larger than the true distance (verification relies on it). A model
        that leaves this as is has ``has_distance`` False.
        """
        raise TypeError(f"{type(self).__name__} computes no distances")

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """The continuous test's batched primitive: for segments a[p, j] -> b[p, j] (a, b shaped (P, N, d))
        and a radius (P,) per route, a bool array (P, m, N): True where segment j of route p comes within
        ``radius[p]`` of obstacle i (distance <= radius), False where it stays farther.

        Conservative: True wherever the true distance is <= radius, and wherever :meth:`distance` is <= radius
        (so that verification, which measures with :meth:`distance`, confirms every route the continuous test
        accepts). A backend may answer True up to its tolerance beyond the radius (a polygonized outline,
        say), never False inside it. The default
        compares :meth:`distance`, which is exact or a lower bound; backends override it with a broad phase
        (most pieces are far from most obstacles) or with swept volumes.
        """
        radius = np.asarray(radius, dtype=float).reshape(-1, 1, 1)
        return self.distance(a, b) <= radius

    def pieces_violate_pairs(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pieces_violate` as pairs ``(piece, obstacle)`` of its True entries, piece the flat index
        p * N + j, in any order (a pair may repeat). The continuous test asks for this form: among many
        obstacles its (P, m + 1, N) rows are then one sparse array, not a copy of a dense one (at 1,000
        obstacles the copy and its page faults cost about a third of an evaluation). The default takes the
        True entries of :meth:`pieces_violate`; a model that finds the pairs first overrides this one and
        scatters them for :meth:`pieces_violate` (the built-in 2-D models do)."""
        hit = self.pieces_violate(a, b, radius)
        p, i, j = np.nonzero(hit)
        return p * hit.shape[2] + j, i

    def verify_polylines(self, polylines: np.ndarray, tolerance: float, clearance: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        """The independent verification of routes given as polylines (P, N, d) that stray at most *tolerance*
        from their curves: ``(verified (P,), clearance (P,))``, verified where the route keeps more than
        *clearance* from every obstacle (:meth:`~curveplan.RouteProblem.verify` adds the bounds).

        The default measures :meth:`clearance` and verifies where it exceeds *clearance* + *tolerance*. A
        model whose world has a stricter test of its own overrides it (a robot's collision meshes through
        fcl, where the search checks spheres); its clearance is then in that test's units, which it
        documents. Conservative: a route that touches an obstacle is never verified."""
        gaps = self.clearance(polylines)
        return gaps - tolerance > clearance, gaps

    def plan_polylines(self, scenario: Scenario) -> list[np.ndarray] | None:
        """Polylines (V, d) from the scenario's start to its goal that the warm start fits
        (``[optimizer] init = "shortest-path"``), or None (the default) for the shortest paths of
        :mod:`curveplan.shortest_path`. A model of a space without a visibility graph (a robot's joint
        space) plans them itself, with a sampling planner; deterministically (its own fixed seed), since the
        warm start is computed once per problem."""
        return None

    def refine_rejected(self, polyline: np.ndarray) -> Callable[[], None] | None:
        """After :meth:`verify_polylines` rejected a route that the search's test accepted, given as its
        verification polyline (N, d): change the search's geometry where the stricter test found the
        collision, so that a search again avoids it, and return a function that undoes the change; None
        (the default) where nothing was changed. The run then searches again from that route, a bounded
        number of times (:data:`curveplan.run.REFINE_ROUNDS`), and calls every undo when it ends, so a
        problem that serves several seeds or optimizers starts each run as it was built. A robot's model
        grows its collision spheres at the meshes' witness points."""
        return None

    def describe_route(self, points: np.ndarray) -> dict[str, Any]:
        """Extra fields of a run's record for its best route, given as points (T, d) along the curve (T >=
        200): plain data (a robot's configurations, its end effector's path length). None by default."""
        return {}

    def draw_routes(self, scenario: Scenario, routes: list[tuple[str, np.ndarray, bool]]) -> Any:
        """A matplotlib Figure of the scenario with the runs' routes, each ``(label, points (T, d),
        verified)``, for a world curveplan cannot draw itself (beyond 3-D); None (the default) for
        curveplan's own figure (in more than three dimensions, each coordinate against the curve parameter)."""
        return None

    def within(self, points: np.ndarray, margin: float) -> np.ndarray:
        """Like :meth:`inside`, for the obstacles grown by *margin* >= 0: True where a point (P, n, d) lies
        closer than or at *margin* to obstacle i, shape (P, m, n)."""
        if margin == 0.0:
            return self.inside(points)
        return self.distance(points, points) <= margin

    def clearance(self, polylines: np.ndarray) -> np.ndarray:
        """Smallest distance (P,) from each polyline (P, N, d), taken as its N - 1 segments, to any obstacle.

        With no obstacles the clearance is inf.
        """
        if self.n_obstacles == 0:
            return np.full(polylines.shape[0], np.inf)
        return self.distance(polylines[:, :-1], polylines[:, 1:]).min(axis=(1, 2))

    def animate_routes(self, scenario: Scenario, routes: list[tuple[str, np.ndarray, bool]], path: str) -> bool:
        """Write an animation (a GIF) of the runs' routes, each ``(label, points (T, d), verified)`` in run
        order, into the file *path*, for ``curveplan run --animate``; return whether one was written. False (the
        default): curveplan animates no route itself; a robot's model animates its arm along a route."""
        return False


class Checker(_Plugin, abc.ABC):
    """An obstacle-checker backend. ``Checker(options).compile(scenario)`` builds the collision model once
    per run (prepared geometry, trees); queries then reuse it.

    :cvar kinds: the obstacle kinds (their ``name``) this backend handles by a special case.
    :cvar accepts_outlines: whether the backend also handles every other kind through its polygonized
        :meth:`~curveplan.Obstacle.outline`. Compiling a scenario with a kind it cannot handle raises
        :class:`~curveplan.errors.InapplicableError` naming it, before any optimization.
    """

    kinds: ClassVar[tuple[str, ...]] = ()
    accepts_outlines: ClassVar[bool] = False
    #: the dimensions of the scenarios the backend compiles: (2,), (3,) or (2, 3).
    dims: ClassVar[tuple[int, ...]] = (2,)
    #: in 3-D, whether the backend takes every :class:`~curveplan.Solid` (through its ``mesh()``), or only
    #: those with exact ``contains`` and ``signed_distance`` (``Solid.has_exact``), besides its :attr:`kinds`.
    accepts_meshes: ClassVar[bool] = False
    #: whether the backend compiles a plugin's world (``scenario.world``, a robot's scene) rather than the
    #: scenario's obstacle records; such a backend raises InapplicableError for a scenario without one, and the
    #: contract kit checks that instead of its answers among obstacle records.
    compiles_worlds: ClassVar[bool] = False

    def compile(self, scenario: Scenario) -> CollisionModel:
        """The collision model of *scenario*'s obstacles."""
        require_dims("checker", self.name, self.dims, scenario.dim)
        if self.compiles_worlds and scenario.world is None:
            raise InapplicableError(f"checker {self.name!r} compiles robot scenarios only ([scenario] robot = ...); "
                                    f"scenario {scenario.name!r} has none")
        for i, ob in enumerate(scenario.obstacles):
            if ob.name in self.kinds or self._takes(ob):
                continue
            if scenario.dim == 3:
                handles = "every solid (by its mesh)" if self.accepts_meshes else \
                    "the solids with exact contains() and signed_distance()"
            else:
                handles = ", ".join((*self.kinds, "any kind with an outline()") if self.accepts_outlines
                                    else self.kinds)
            raise InapplicableError(
                f"checker {self.name!r} cannot handle obstacle kind {ob.name!r} (scenario.obstacles[{i}]); "
                f"it handles: {handles}")
        return self._compile(scenario)

    def _takes(self, ob: Any) -> bool:
        if isinstance(ob, Solid):
            return 3 in self.dims and (self.accepts_meshes or ob.has_exact())
        return self.accepts_outlines and ob.has_outline()

    @abc.abstractmethod
    def _compile(self, scenario: Scenario) -> CollisionModel:
        """Build the model; every obstacle's kind is one the checker handles."""


class Optimizer(_Plugin, abc.ABC):
    """A maximizer of a vectorized objective inside box bounds.

    ``Optimizer(options).optimize(search, rng)`` returns the :class:`~curveplan.OptimizeResult`. A subclass
    implements :meth:`_optimize`, which draws only from *rng* and sees the problem only through *search*:
    ``search.initial_population(rng)`` gives the first population (P, k); ``search.evaluate(X)`` (X shaped
    (P, k), inside ``search.lower``/``search.upper``) returns the fitness (P,) to maximize and counts the
    evaluations; ``search.end_iteration()`` closes an iteration (call it once after evaluating the initial
    population, then once per iteration). The search records the best point, so ``_optimize`` returns
    nothing; when the budget is spent or a callback asks to stop, the search ends ``_optimize`` where it is
    (by an exception that :meth:`optimize`, the one place that handles it, turns into the result's status).

    :cvar min_population: the smallest population the method works with (checked before a run).
    :cvar needs_problem: True for a method that plans in the problem's scenario (``search.problem``, a
        :class:`RouteProblem`) instead of searching the objective as a black box, as OMPL's planners do.
    """

    min_population: ClassVar[int] = 1
    needs_problem: ClassVar[bool] = False

    @staticmethod
    def check_budget(options: Any, budget: Budget) -> None:
        """Check options that depend on the budget before a run; raise ``ConfigError(option, message)``."""

    def optimize(self, search: Search, rng: np.random.Generator) -> OptimizeResult:
        """Run the method on *search* for ``search.iterations`` iterations of ``search.population``, or until
        the budget is spent or the callback stops it; the search's result."""
        try:
            self._optimize(search, rng)
        except SearchStopped as stop:
            return search.result(stop.status)
        return search.result(0)

    @abc.abstractmethod
    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        """The method itself."""


class ConstraintHandler(_Plugin, abc.ABC):
    """Turns route lengths and constraint violations into the fitness an optimizer maximizes.

    *violated* is a bool array (P, c, N): True where sample or chord j of route p violates constraint i. With
    the continuous test (the default) j is a chord, the curve between two of the samples that are
    :attr:`~curveplan.RouteProblem.chord_stride` apart (N about (n - 1) / stride), and the rows are the m
    obstacles in the scenario's order (the curve there comes within the required clearance of obstacle i),
    then the bounds (it leaves them), then a curvature limit if any (at a sample of the chord's). With the
    samples test (the paper's) j is a sample (N = n) and the rows are the m obstacles (the sample is inside
    obstacle i, or closer to it than the clearance), then a curvature limit if any.

    The contract every handler keeps: every feasible route (no violation) has a higher fitness than every
    infeasible one, and among feasible routes a shorter one has a higher fitness.
    """

    def fitness(self, length: np.ndarray, violated: np.ndarray) -> np.ndarray:
        """Fitness (P,) from lengths (P,) and violations (P, c, N)."""
        return self._fitness(length, violated)

    @abc.abstractmethod
    def _fitness(self, length: np.ndarray, violated: np.ndarray) -> np.ndarray:
        """The rule itself."""


@dataclasses.dataclass(frozen=True)
class Command:
    """A subcommand of the ``curveplan`` command line, contributed through ``curveplan_register_commands``.

    :param name: the subcommand, e.g. ``"paper"``.
    :param description: one help line.
    :param add_arguments: declares the subcommand's arguments on its argparse parser.
    :param run: carries the command out; returns the exit status.
    """

    name: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
