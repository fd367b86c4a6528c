"""Running a configuration: one function runs one optimizer on a config's problem and records it
(:func:`run_one`); :func:`run` calls it for each configured optimizer, a study (:mod:`curveplan.studies`) for
each cell and seed, so result.json's runs and a study's runs.jsonl are the same records
(:meth:`RunResult.to_dict`). The problem a run is made on comes from :mod:`curveplan.problem_builder`
(built once per process and config).

Each run's time is the whole run's (``seconds``), with its parts: ``setup_seconds`` (what this run paid to
load its config, build its problem, the lower bound and the warm start; a problem this process built
before, for an earlier optimizer or seed of the same config, is reused and not paid again),
``search_seconds`` (the optimizer), ``polish_seconds`` (the local refinement) and ``verify_seconds`` (the
best route's assessment and verification, its control points and, when that route fails verification, the
search for a verified route). Where verification rejects the best route and the collision model refines its
search geometry there (:meth:`~curveplan.CollisionModel.refine_rejected`), the run searches again from that
route, up to :data:`REFINE_ROUNDS` times (those searches and polishes counted in ``search_seconds`` and
``polish_seconds``, their verifications in ``verify_seconds``), and undoes the refinements when it ends.
The BLAS libraries run single-threaded inside a run (``threadpoolctl``), so that a result
does not depend on the environment's thread count (a history value differed in its 16th digit between
thread counts) and a busy machine is not oversubscribed.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import math
import platform
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from . import warm_start
from .config import Config, OptimizerSpec, PluginSpec
from .errors import ConfigError
from .options import MAX_MAGNITUDE
from .output import finite
from .polish import polish, reserve
from .problem import RouteEvaluation, RouteProblem
from .problem_builder import ConfigLike, as_config, build_problem, loaded_config, problem_for
from .result import OptimizeResult
from .search import Search

__all__ = ["build_problem", "problem_for", "loaded_config", "run", "run_one", "run_optimizer", "evaluate",
           "decision_variables", "versions", "timeless", "RunResult", "Report", "SCHEMA_VERSION",
           "TIME_FIELDS", "REFINE_ROUNDS"]

#: The version of result.json's layout (its top-level ``schema_version``); raised when a key changes meaning
#: or goes away, not when one is added. 2: ``history`` became ``iteration_history`` (and
#: ``evaluation_history`` was added), the records a study writes. 3: each ``evaluation_history`` row gained a
#: fourth entry, the seconds since the run started.
SCHEMA_VERSION = 3

#: A run record's time fields (result.json, runs.jsonl, runs.csv): what differs between two runs of the same
#: config and seed, with the seconds in ``evaluation_history`` (:func:`timeless` drops both).
TIME_FIELDS = ("seconds", "setup_seconds", "search_seconds", "polish_seconds", "verify_seconds")



def timeless(record: Mapping[str, Any]) -> dict[str, Any]:
    """A run record (:meth:`RunResult.to_dict`, a line of runs.jsonl) without what depends on the clock: the
    :data:`TIME_FIELDS` and the seconds of each ``evaluation_history`` row; two runs of the same config and
    seed give the same timeless records."""
    out = {k: v for k, v in record.items() if k not in TIME_FIELDS}
    if "evaluation_history" in out:
        out["evaluation_history"] = [list(row[:3]) for row in out["evaluation_history"]]
    return out


#: The distributions whose versions every result records.
_BASE_DEPENDENCIES = ("curveplan", "numpy", "scipy", "shapely", "pluggy", "matplotlib")

#: How many times a run searches again after its collision model refined itself where verification rejected
#: the best route (:meth:`~curveplan.CollisionModel.refine_rejected`; a robot's spheres grown at the meshes'
#: witness points): each time with the optimizer's whole budget, from that route moved out of the refined
#: model's obstacles (:func:`curveplan.warm_start.repair`: like the warm start's repairs, its evaluations are
#: not counted in the budget; its time is in ``search_seconds``) and from the route itself.
REFINE_ROUNDS = 2

#: How many points along the best route :meth:`~curveplan.CollisionModel.describe_route` is given (a robot's
#: ``joint_path``), equally spaced in the curve parameter.
ROUTE_POINTS = 200
ROUTE_T = np.linspace(0.0, 1.0, ROUTE_POINTS)

@dataclasses.dataclass(frozen=True)
class RunResult:
    """One optimizer's run on the configured problem.

    :ivar result: the optimizer's :class:`OptimizeResult` (best x, fitness, history, evaluations).
    :ivar evaluation: the best route re-evaluated and verified (length, fitness, feasible by the configured
        test, both tests' verdicts, per obstacle, verified, clearance); verified and clearance are None when
        the family or checker cannot verify.
    :ivar control_points: the best route's control polygon (m, 2), or None.
    :ivar seconds: the whole run's time: the sum of the four parts below (module docstring).
    :ivar verified_x: when the best route passed the configured test but failed verification (the samples
        test between two samples; a collision model whose search geometry does not cover the verification's,
        as a robot's spheres and its meshes), the best route among those the optimizer evaluated that passes
        verification (k,), or None if there is none.
    :ivar verified_evaluation: that route's evaluation.
    :ivar label: the run's name in summaries, plots and JSON (``[[optimizer]] label``, a study's cell label;
        default the optimizer).
    :ivar evaluation_history: ``(evaluations, best fitness, best ratio, seconds)`` after every batch of
        evaluations where either improved, and after the last one (the ratio None before a feasible route or
        without a bound); seconds since the run started, on the clock of :attr:`seconds` (setup included), when
        that batch's evaluation ended, so non-decreasing and at most :attr:`seconds`. The ratio is the search's
        best route feasible by the configured test, not verified: with the samples test a route of the history
        may cross an obstacle between samples (a study's anytime curves count no ratio for a run whose final
        route failed verification, :mod:`curveplan.studies.anytime`).
    :ivar first_feasible_evaluation: the evaluation (counted from 1) that first found a feasible route, or
        None.
    :ivar length_history: the length of the shortest feasible route seen after the initial population and
        after each iteration (aligned with ``result.history``; None before the first feasible route): a
        length whatever the constraint handler's fitness is (the convergence figure plots it).
    :ivar setup_seconds: the rest: what this run paid to load its config, build its problem, the lower bound
        and the warm start (nothing for what an earlier run in this process built), and to set up its search.
    :ivar search_seconds: the optimizer's time (with its searches again after a refinement, module docstring).
    :ivar polish_seconds: the local refinement's (``[optimizer] polish``).
    :ivar verify_seconds: assessing and verifying the best route, its control points and the search for a
        verified route where it fails verification.
    :ivar route: the collision model's extra fields for the best route
        (:meth:`~curveplan.CollisionModel.describe_route` of :data:`ROUTE_POINTS` points along it; a robot's
        ``joint_path``), written into the record beside ``control_points``; empty by default.
    """

    scenario: str
    family: str
    checker: str
    constraint: str
    optimizer: str
    seed: int
    result: OptimizeResult
    evaluation: RouteEvaluation | None
    control_points: np.ndarray | None
    seconds: float
    verified_x: np.ndarray | None = None
    verified_evaluation: RouteEvaluation | None = None
    label: str = ""
    evaluation_history: tuple[tuple[int, float, float | None, float], ...] = ()
    first_feasible_evaluation: int | None = None
    length_history: tuple[float | None, ...] = ()
    setup_seconds: float = 0.0
    search_seconds: float = 0.0
    polish_seconds: float = 0.0
    verify_seconds: float = 0.0
    route: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def display_label(self) -> str:
        """The run's label, or the optimizer's name when it has none (a RunResult built by hand)."""
        return self.label or self.optimizer

    @property
    def tunnels(self) -> bool:
        """True when the best route passed the configured test but failed verification: with the samples test,
        it crosses an obstacle between two samples, comes closer than the required clearance there or leaves
        the bounds (with the continuous test this never happens)."""
        return _tunnels(self.evaluation)

    def verified_route(self) -> dict[str, Any] | None:
        """The run's best route that passes verification, as plain data: its :meth:`to_dict` row when the
        best route is verified, else ``best_verified``; None when there is none."""
        row = self.to_dict()
        return row if row["verified"] else row["best_verified"]

    def to_dict(self) -> dict[str, Any]:
        """Plain data: one entry of result.json's ``runs``, and (with the study's ``key``) one line of a
        study's runs.jsonl. ``fitness`` is the best route's, assessed afresh; ``fun`` the optimizer's own view
        of it (equal but for the last digit); ``iteration_history`` its best fitness after the initial
        population and after each iteration."""
        res, ev = self.result, self.evaluation
        row = ev.row(0) if ev is not None else {"length": None, "fitness": res.fun, "feasible": False,
                                                 "per_obstacle": None}
        for key in ("test", "samples_feasible", "continuous_feasible", "verified", "clearance", "lower_bound",
                    "ratio"):
            row.setdefault(key, None)
        fallback = None
        if self.verified_x is not None and self.verified_evaluation is not None:
            fallback = {"params": self.verified_x.tolist(), **self.verified_evaluation.row(0)}
        return {
            "scenario": self.scenario, "family": self.family, "checker": self.checker,
            "constraint": self.constraint, "optimizer": self.optimizer, "label": self.display_label, "seed": self.seed,
            "params": None if res.x is None else res.x.tolist(),
            "control_points": None if self.control_points is None else self.control_points.tolist(),
            **self.route,
            **row,
            "evaluations": res.nfev, "iterations": res.nit, "fun": res.fun,
            "first_feasible_iteration": res.first_feasible_iteration,
            "first_feasible_evaluation": self.first_feasible_evaluation,
            "message": res.message, "iteration_history": list(res.history),
            "evaluation_history": [list(step) for step in self.evaluation_history],
            "best_verified": fallback,
            "seconds": self.seconds, "setup_seconds": self.setup_seconds, "search_seconds": self.search_seconds,
            "polish_seconds": self.polish_seconds, "verify_seconds": self.verify_seconds,
        }


def _tunnels(ev: RouteEvaluation | None) -> bool:
    return ev is not None and ev.verified is not None and bool(ev.feasible[0]) and not bool(ev.verified[0])


@dataclasses.dataclass(frozen=True)
class Report:
    """All runs of a configuration; ``to_dict()`` is exactly what result.json holds.

    :ivar problem: the problem the runs solved (not serialized), e.g. for plotting.
    """

    config: dict[str, Any]
    versions: dict[str, str]
    runs: tuple[RunResult, ...]
    problem: RouteProblem = dataclasses.field(repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain data: the schema version, the resolved config, the versions and one entry per optimizer run;
        strict JSON (non-finite numbers as None, see :func:`curveplan.output.finite`)."""
        return finite({"schema_version": SCHEMA_VERSION, "config": self.config, "versions": self.versions,
                       "runs": [r.to_dict() for r in self.runs]})


def run_optimizer(problem: RouteProblem, spec: OptimizerSpec,
                  callback: Callable[[OptimizeResult], Any] | None = None) -> tuple[OptimizeResult, float]:
    """Only the search of one optimizer on *problem* (its budget, polishing and a Generator made from its
    seed), without assessing or recording it (:func:`run_one` does both).

    :returns: the result and the time of the search and polish in seconds.
    """
    _, result, search_seconds, polish_seconds = _search(problem, spec, callback)
    return result, search_seconds + polish_seconds


def _search(problem: RouteProblem, spec: OptimizerSpec, callback: Callable[[OptimizeResult], Any] | None,
            objective: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
            again: tuple[np.ndarray, int] | None = None) -> tuple[Search, OptimizeResult, float, float]:
    """One optimizer run on *problem*, then its polish; *objective* (default ``problem.objective``) lets a
    caller watch every evaluation. Returns the search, its result and the seconds of each part.

    *again* ``(X (M, k), round r >= 1)``: a search again after a refinement (:func:`run_one`), from the
    starts *X* first (then the warm start's, if configured), with the Generator of the entropy ``[seed, r]``."""
    budget = spec.budget
    if spec.polish:  # the optimizer gets the allowance less what polishing keeps back
        budget = dataclasses.replace(budget, max_evaluations=budget.evaluations - reserve(budget, problem.n_var))
    starts = warm_start.starts(problem) if spec.init == "shortest-path" else None
    rng = np.random.default_rng(spec.seed)
    if again is not None:
        starts = again[0] if starts is None else np.vstack([again[0], starts])
        rng = np.random.default_rng([spec.seed, again[1]])
    search = Search(objective or problem.objective, problem.lower, problem.upper, budget, callback, starts=starts,
                    start_share=spec.init_share, problem=problem)
    start = time.perf_counter()
    result = spec.build().optimize(search, rng)
    searched = time.perf_counter()
    if not (spec.polish and result.success) or result.x is None:
        return search, result, searched - start, 0.0
    search.budget = spec.budget
    polish(search, result.x)
    result = search.result(1 if search.remaining <= 0 else result.status)
    return search, result, searched - start, time.perf_counter() - searched


class _Tracker:
    """The problem's objective, watched: the evaluation at which a feasible route first appeared, and the
    best fitness and best feasible ratio after each batch where either improved, with the seconds since
    *origin* (a :func:`time.perf_counter` reading: the run's start) when the batch was evaluated."""

    def __init__(self, problem: RouteProblem, origin: float) -> None:
        self.problem = problem
        self.origin = origin
        self.seconds = 0.0
        bound = problem.lower_bound
        self.bound = bound if 0.0 < bound < math.inf else None
        self.nfev = 0
        self.first_feasible: int | None = None
        self.best_fitness = -math.inf
        self.best_length = math.inf
        self.history: list[tuple[int, float, float | None, float]] = []
        self.lengths: list[float | None] = []

    def watch(self, callback: Callable[[OptimizeResult], Any] | None) -> Callable[[OptimizeResult], Any]:
        """*callback* (called by the search after each iteration) that first records the shortest feasible
        length so far in :attr:`lengths`."""
        def watched(result: OptimizeResult) -> Any:
            self.lengths.append(None if self.best_length == math.inf else self.best_length)
            return None if callback is None else callback(result)
        return watched

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = self.problem.evaluate(X)
        improved = False
        if ev.feasible.any():
            if self.first_feasible is None:
                self.first_feasible = self.nfev + int(np.argmax(ev.feasible)) + 1
            shortest = float(ev.length[ev.feasible].min())
            if shortest < self.best_length:
                self.best_length, improved = shortest, True
        if ev.fitness.size and float(ev.fitness.max()) > self.best_fitness:
            self.best_fitness, improved = float(ev.fitness.max()), True
        self.nfev += X.shape[0]
        self.seconds = time.perf_counter() - self.origin
        if improved or not self.history:
            self.history.append((self.nfev, self.best_fitness, self._ratio(), self.seconds))
        return ev.fitness, ev.feasible

    def _ratio(self) -> float | None:
        if self.bound is None or self.best_length == math.inf:
            return None
        return self.best_length / self.bound

    def close(self) -> tuple[tuple[int, float, float | None, float], ...]:
        """The history, ending at the last evaluation (at the time it ended)."""
        if self.history and self.history[-1][0] != self.nfev:
            self.history.append((self.nfev, self.best_fitness, self._ratio(), self.seconds))
        return tuple(self.history)


def _best_verified(problem: RouteProblem, search: Search, failed: np.ndarray, batch: int = 32) -> np.ndarray | None:
    """The fittest feasible point the search evaluated whose route passes verification, or None; *failed*
    (k,) is a point known to fail it (the best one), not verified again.

    Candidates are verified best first in batches of 1, 2, 4, ... up to *batch*, so the usual case (one of
    the first few passes) costs a few verifications, not one per evaluation nor a whole batch.
    """
    X, _ = search.feasible_seen()
    X = X[~(X == failed).all(axis=1)]
    start, size = 0, 1
    while start < len(X):
        verified, _ = problem.verify(X[start:start + size])
        hit = np.flatnonzero(verified)
        if hit.size:
            return X[start + int(hit[0])]
        start, size = start + size, min(2 * size, batch)
    return None


def _fallback(problem: RouteProblem, searches: list[Search], repairs: list[np.ndarray], failed: np.ndarray
              ) -> np.ndarray | None:
    """The route a run reports beside its best one *failed* when verification rejects that: the best verified
    one each search saw (:func:`_best_verified`, the last search's first), else the fittest of the routes the
    searches again were started from (*repairs*) that is feasible for the problem as built (its model's
    refinements undone: a refinement only makes the search's test stricter, so a refined model may reject
    what verification accepts) and verified; None if there is none."""
    for seen in reversed(searches):
        found = _best_verified(problem, seen, failed)
        if found is not None:
            return found
    if not repairs:
        return None
    X = np.stack(repairs)
    ev = problem.evaluate(X, verify=True)
    ok = np.flatnonzero(ev.feasible & (ev.verified if ev.verified is not None else False))
    return X[ok[int(np.argmax(ev.fitness[ok]))]] if ok.size else None


def run_one(config: Config, spec: OptimizerSpec | None = None, *,
            callback: Callable[[OptimizeResult], Any] | None = None, setup_seconds: float = 0.0) -> RunResult:
    """Run one optimizer on *config*'s problem and record it: the search (with polishing), the best route
    assessed and verified, its control points and, when that route fails verification, the best verified
    route the search saw; timed in parts (module docstring), BLAS single-threaded.

    :param spec: one of ``config.optimizers`` or one made from it (another seed or label); default the first.
    :param callback: called after each iteration with an intermediate :class:`OptimizeResult`; raising
        ``StopIteration`` ends the run.
    :param setup_seconds: time the caller already spent on this run (loading its config), counted in its
        setup.
    """
    spec = config.optimizers[0] if spec is None else spec
    start = time.perf_counter()
    with threadpool_limits(1):  # the BLAS libraries loaded so far
        problem = problem_for(config)
        tracker = _Tracker(problem, start - setup_seconds)  # the lower bound, computed once per problem
        if spec.init == "shortest-path":
            warm_start.starts(problem)  # the warm start, computed once per problem, is setup
    undo: list[Callable[[], None]] = []
    with threadpool_limits(1):  # and the ones the setup loaded (scipy's, for the warm start's fits)
        try:
            search, result, search_seconds, polish_seconds = _search(problem, spec, tracker.watch(callback), tracker)
            verify_start = time.perf_counter()
            evaluation = problem.assess(result.x) if result.x is not None else None
            searches, repairs = [search], []
            again = [0.0, 0.0]  # the searches again: their seconds of search (and repair) and of polish
            for r in range(1, REFINE_ROUNDS + 1):  # the model refined where verification rejected the route
                if result.x is None or not _tunnels(evaluation):
                    break
                changed = problem.model.refine_rejected(problem.family.polyline(result.x[None], problem.tolerance)[0])
                if changed is None:
                    break
                undo.append(changed)
                repair_start = time.perf_counter()  # the route moved out of the refined model's obstacles
                repairs.append(warm_start.repair(problem, result.x))
                again[0] += time.perf_counter() - repair_start
                found = _search(problem, spec, tracker.watch(callback), tracker,
                                again=(np.stack([repairs[-1], result.x]), r))
                again[0], again[1] = again[0] + found[2], again[1] + found[3]
                better = found[1].success and found[1].x is not None
                result = _joined(result, found[1], better)
                if not better:  # no route feasible for the refined model: the first search's stays
                    break
                searches.append(found[0])
                evaluation = problem.assess(result.x)
        finally:
            for changed in reversed(undo):  # the problem as built, for the next run (a study's next seed)
                changed()
        search_seconds, polish_seconds = search_seconds + again[0], polish_seconds + again[1]
        control = fallback = fallback_ev = None
        route: dict[str, Any] = {}
        if result.x is not None:
            cps = problem.family.control_points(result.x)
            control = None if cps is None else cps[0]
            route = problem.model.describe_route(problem.family.points(result.x, ROUTE_T)[0])
            if _tunnels(evaluation):
                fallback = _fallback(problem, searches, repairs, result.x)
                if fallback is not None:
                    fallback_ev = problem.evaluate(fallback, verify=True)
        verify_seconds = time.perf_counter() - verify_start - again[0] - again[1]
    seconds = time.perf_counter() - start + setup_seconds
    return RunResult(scenario=config.scenario.name, family=config.path.name, checker=config.checker.name,
                     constraint=config.constraint.name, optimizer=spec.name, label=spec.label, seed=spec.seed,
                     result=result, evaluation=evaluation, control_points=control,
                     seconds=seconds, verified_x=fallback,
                     verified_evaluation=fallback_ev, evaluation_history=tracker.close(),
                     first_feasible_evaluation=tracker.first_feasible, length_history=tuple(tracker.lengths),
                     setup_seconds=seconds - search_seconds - polish_seconds - verify_seconds,
                     search_seconds=search_seconds, polish_seconds=polish_seconds, verify_seconds=verify_seconds,
                     route=route)


def _joined(first: OptimizeResult, again: OptimizeResult, better: bool) -> OptimizeResult:
    """A search and the search again after it as one result: *again*'s best point when *better*, else
    *first*'s; evaluations and iterations summed (the second search's initial population counts as an
    iteration, so the histories concatenated keep ``nit + 1`` values)."""
    best = again if better else first
    feasible = first.first_feasible_iteration
    if feasible is None and again.first_feasible_iteration is not None:
        feasible = first.nit + 1 + again.first_feasible_iteration
    return dataclasses.replace(best, nit=first.nit + again.nit + 1, nfev=first.nfev + again.nfev,
                               history=first.history + again.history, first_feasible_iteration=feasible)


def run(config: ConfigLike, *, callback: Callable[[OptimizeResult], Any] | None = None) -> Report:
    """Run every configured optimizer on the configured problem (:func:`run_one` each).

    :param config: a :class:`Config`, a TOML file's path or the same content as a dict.
    :param callback: called after each iteration of each optimizer with an intermediate
        :class:`OptimizeResult`; raising ``StopIteration`` ends that optimizer's run.
    """
    start = time.perf_counter()
    config = as_config(config)
    loading = time.perf_counter() - start  # paid by the first run
    runs = tuple(run_one(config, spec, callback=callback, setup_seconds=loading if i == 0 else 0.0)
                 for i, spec in enumerate(config.optimizers))
    return Report(config=config.resolved, versions=versions(config), runs=runs, problem=problem_for(config))


def evaluate(config: ConfigLike, params: Any) -> RouteEvaluation:
    """Evaluate and verify given decision variables (k,) or (P, k) on the configured problem; arrays over P
    (P = 1 for a single vector). ``verified`` and ``clearance`` are None when the family or checker cannot
    verify routes."""
    with threadpool_limits(1):
        problem = problem_for(as_config(config))
        return problem.assess(decision_variables(problem, params))


def decision_variables(problem: RouteProblem, params: Any, key: str = "params") -> np.ndarray:
    """*params* as the float array (k,) or (P, k) of *problem*'s k decision variables, or ConfigError naming
    *key* unless every entry is a finite number of magnitude at most MAX_MAGNITUDE (numpy would read None as
    nan and an empty list as a route of no variables)."""
    names = problem.family.variables
    want = f"{len(names)} numbers ({', '.join(names)}) or rows of them"
    try:
        x = np.array(params, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(key, f"expected {want}, got {_short(params)}") from None
    if x.ndim not in (1, 2) or x.shape[-1] != len(names) or x.size == 0:
        raise ConfigError(key, f"expected {want}, got {_short(params)}")
    if not np.all(np.isfinite(x)) or not np.all(np.abs(x) <= MAX_MAGNITUDE):
        raise ConfigError(key, f"expected finite numbers of magnitude at most {MAX_MAGNITUDE:g}, got "
                          f"{_short(params)}")
    return x


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:100] + "..."


def versions(config: Config) -> dict[str, str]:
    """Versions of Python, curveplan, its dependencies, every plugin distribution installed, and the
    distributions the plugins in use name in their ``dependencies`` attribute (python-fcl and trimesh for the
    ``fcl`` checker)."""
    out = {"python": platform.python_version()}
    plugins: tuple[PluginSpec[Any], ...] = (config.path, config.checker, config.constraint, *config.optimizers)
    used = [d for spec in plugins for d in spec.cls.dependencies]
    for dist in (*_BASE_DEPENDENCIES, *used):
        out.setdefault(dist, _version(dist))
    for info in config.plugins.describe():
        out.setdefault(info.distribution, info.version)
    return out


@functools.cache
def _version(distribution: str) -> str:
    """The installed version of *distribution*, looked up once per process (each look-up reads and parses
    its METADATA file, about a millisecond)."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "(not installed)"
