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

:class:`PathFamily` lives in :mod:`curveplan.path_family` and the base all contracts share in
:mod:`curveplan.contract`; both are re-exported here.
"""

from __future__ import annotations

import abc
import argparse
import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .contract import Contract, as_population
from .errors import InapplicableError
from .obstacles import Solid
from .options import require_dims
from .path_family import PathFamily
from .result import OptimizeResult
from .search import Budget, Search, SearchStopped

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["PathFamily", "Checker", "CollisionModel", "Optimizer", "ConstraintHandler", "Command",
           "as_population"]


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


class Checker(Contract, abc.ABC):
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


class Optimizer(Contract, abc.ABC):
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


class ConstraintHandler(Contract, abc.ABC):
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
