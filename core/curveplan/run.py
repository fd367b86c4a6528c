"""Running a configuration: build the problem once, run each optimizer on it, collect the results."""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import os
import platform
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from . import warm_start
from .config import Config, OptimizerSpec, load_config
from .errors import ConfigError, InapplicableError
from .output import finite
from .polish import polish, reserve
from .problem import RouteEvaluation, RouteProblem
from .result import OptimizeResult
from .search import Search

__all__ = ["build_problem", "run", "run_optimizer", "evaluate", "RunResult", "Report", "SCHEMA_VERSION"]

#: The version of result.json's layout (its top-level ``schema_version``); raised when a key changes meaning
#: or goes away, not when one is added.
SCHEMA_VERSION = 1

#: The distributions whose versions every result records.
_BASE_DEPENDENCIES = ("curveplan", "numpy", "scipy", "shapely", "pluggy", "matplotlib")

ConfigLike = Config | str | os.PathLike[str] | Mapping[str, Any]


def _as_config(config: ConfigLike) -> Config:
    return config if isinstance(config, Config) else load_config(config)


#: Problems built for :class:`Config` objects, with the versions a report names, by identity (a Config holds
#: dicts, so it has no hash), the config kept alive beside them so that its id is not reused; the most recent
#: few.
_PROBLEMS: dict[int, tuple[Config, RouteProblem, dict[str, str]]] = {}
_MAX_PROBLEMS = 8


def _loaded(config: Config) -> tuple[RouteProblem, dict[str, str]]:
    """:func:`build_problem` and :func:`versions` once per loaded config: a Config is frozen and a RouteProblem
    is not changed by evaluating, running or verifying on it (studies share one per cell the same way), so
    repeated ``run(config)`` and ``evaluate(config, ...)`` calls on one loaded config reuse them (about 0.5 ms
    and 0.3 ms per call at the paper's scenes; a config given as a path or a dict is loaded and built anew
    each time)."""
    key = id(config)
    hit = _PROBLEMS.get(key)
    if hit is not None and hit[0] is config:
        return hit[1], hit[2]
    problem, found = build_problem(config), versions(config)
    if len(_PROBLEMS) >= _MAX_PROBLEMS:
        _PROBLEMS.pop(next(iter(_PROBLEMS)))
    _PROBLEMS[key] = (config, problem, found)
    return problem, found


def build_problem(config: ConfigLike) -> RouteProblem:
    """The configured problem: scenario, path family, compiled collision model and constraint handling.

    :raises ConfigError: the family or checker cannot serve the scenario or the configured test, or the start
        or goal lies inside an obstacle (or, for the continuous test, on the bounds); naming the key.
    """
    config = _as_config(config)
    scenario = config.scenario
    try:
        family = config.path.build(scenario, samples=config.samples)
    except InapplicableError as err:
        raise ConfigError("path.family", str(err), config.source) from None
    _check_sizes(config, family)
    checker = config.checker.build()
    try:
        model = checker.compile(scenario)
    except InapplicableError as err:
        raise ConfigError("checker.backend", str(err), config.source) from None
    except ConfigError as err:  # an obstacle's outline too large at the checker's tolerance
        raise ConfigError("checker.tolerance", err.message if not err.key else f"{err.key}: {err.message}",
                          config.source) from None
    ends = model.inside(np.array([[scenario.start, scenario.goal]], dtype=float))[0]
    for j, key in enumerate(("start", "goal")):
        hit = np.flatnonzero(ends[:, j])
        if hit.size:
            i = int(hit[0])
            raise ConfigError(f"scenario.{key}", f"the {key} {list(getattr(scenario, key))} lies inside obstacle "
                              f"scenario.obstacles[{i}] ({scenario.obstacles[i].name})", config.source)
    try:
        problem = RouteProblem(scenario, family, model, config.constraint.build(), clearance=config.clearance,
                               max_curvature=config.max_curvature, test=config.test,
                               test_tolerance=config.test_tolerance, tolerance=config.verification_tolerance)
    except InapplicableError as err:
        raise ConfigError("checker.test", str(err), config.source) from None
    if config.test == "continuous":
        for key in ("start", "goal"):
            point = np.asarray(getattr(scenario, key))
            if min((point - scenario.lower).min(), (scenario.upper - point).min()) <= problem.test_tolerance:
                raise ConfigError(f"scenario.{key}", f"the {key} {point.tolist()} lies on the bounds (within the "
                                  f"continuous test's tolerance {problem.test_tolerance:.3g}), which the continuous "
                                  "test treats as a wall: move it inside, or set checker.test = \"samples\"",
                                  config.source)
    return problem


#: The most entries (samples x basis width) of a family's basis, and (population x decision variables) of an
#: optimizer's population: each costs a few arrays of that many floats, so these keep a run's memory to about
#: a gigabyte whatever the config says (evaluations are chunked beyond this, see RouteProblem.evaluate).
MAX_BASIS_ENTRIES = 1 << 24
MAX_POPULATION_ENTRIES = 1 << 24


def _check_sizes(config: Config, family: Any) -> None:
    """ConfigError naming ``path.samples`` or ``optimizer.population`` when the basis or a population would
    not fit the limits above (checked before anything is allocated for them)."""
    k = family.n_var
    basis = config.samples * (k / config.scenario.dim + 2.0)
    if basis > MAX_BASIS_ENTRIES:
        raise ConfigError("path.samples", f"{config.samples} samples of a curve of {k} decision variables take a "
                          f"basis of {basis:.3g} entries; at most {MAX_BASIS_ENTRIES} (fewer samples or variables)",
                          config.source)
    for i, spec in enumerate(config.optimizers):
        if spec.budget.population * k > MAX_POPULATION_ENTRIES:
            key = f"optimizer[{i}].population" if len(config.optimizers) > 1 else "optimizer.population"
            raise ConfigError(key, f"a population of {spec.budget.population} routes of {k} decision variables "
                              f"is {spec.budget.population * k:.3g} numbers; at most {MAX_POPULATION_ENTRIES}",
                              config.source)


@dataclasses.dataclass(frozen=True)
class RunResult:
    """One optimizer's run on the configured problem.

    :ivar result: the optimizer's :class:`OptimizeResult` (best x, fitness, history, evaluations).
    :ivar evaluation: the best route re-evaluated and verified (length, fitness, feasible by the configured
        test, both tests' verdicts, per obstacle, verified, clearance); verified and clearance are None when
        the family or checker cannot verify.
    :ivar control_points: the best route's control polygon (m, 2), or None.
    :ivar seconds: solver time (building the problem, verification and plotting excluded).
    :ivar verified_x: in samples mode, when the best route passed the sampled check but failed verification,
        the best route among those the optimizer evaluated that passes verification (k,), or None if there is
        none. Not computed in continuous mode, where every feasible route is verified.
    :ivar verified_evaluation: that route's evaluation.
    :ivar label: the run's name in summaries, plots and JSON (``[[optimizer]] label``; default the optimizer).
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

    @property
    def display_label(self) -> str:
        """The run's label, or the optimizer's name when it has none (a RunResult built by hand)."""
        return self.label or self.optimizer

    @property
    def tunnels(self) -> bool:
        """True when the best route passed the configured test but failed verification: with the samples test,
        it crosses an obstacle between two samples, comes closer than the required clearance there or leaves
        the bounds (with the continuous test this never happens)."""
        ev = self.evaluation
        return ev is not None and ev.verified is not None and bool(ev.feasible[0]) and not bool(ev.verified[0])

    def verified_route(self) -> dict[str, Any] | None:
        """The run's best route that passes verification, as plain data: its :meth:`to_dict` row when the
        best route is verified, else (samples mode) ``best_verified``; None when there is none."""
        row = self.to_dict()
        return row if row["verified"] else row["best_verified"]

    def to_dict(self) -> dict[str, Any]:
        """Plain data: one entry of result.json's ``runs``."""
        res, ev = self.result, self.evaluation
        row = ev.row(0) if ev is not None else {"length": None, "fitness": res.fun, "feasible": False,
                                                 "per_obstacle": None}
        row.setdefault("samples_feasible", None)
        row.setdefault("continuous_feasible", None)
        row.setdefault("verified", None)
        row.setdefault("clearance", None)
        row.setdefault("lower_bound", None)
        row.setdefault("ratio", None)
        fallback = None
        if self.verified_x is not None and self.verified_evaluation is not None:
            fallback = {"params": self.verified_x.tolist(), **self.verified_evaluation.row(0)}
        return {
            "scenario": self.scenario, "family": self.family, "checker": self.checker,
            "constraint": self.constraint, "optimizer": self.optimizer, "label": self.display_label, "seed": self.seed,
            "params": None if res.x is None else res.x.tolist(),
            "control_points": None if self.control_points is None else self.control_points.tolist(),
            **row,
            "evaluations": res.nfev, "iterations": res.nit, "seconds": self.seconds,
            "first_feasible_iteration": res.first_feasible_iteration,
            "message": res.message, "history": list(res.history),
            "best_verified": fallback,
        }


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
    """Run one optimizer on *problem* with its budget and a Generator made from its seed.

    :returns: the result and the solver time in seconds.
    """
    _, result, seconds = _search(problem, spec, callback)
    return result, seconds


def _search(problem: RouteProblem, spec: OptimizerSpec, callback: Callable[[OptimizeResult], Any] | None,
            objective: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
            ) -> tuple[Search, OptimizeResult, float]:
    """One optimizer run on *problem*; *objective* (default ``problem.objective``) lets a caller watch every
    evaluation (a study records the best route by evaluations through it)."""
    budget = spec.budget
    if spec.polish:  # the optimizer gets the allowance less what polishing keeps back
        budget = dataclasses.replace(budget, max_evaluations=budget.evaluations - reserve(budget, problem.n_var))
    starts = warm_start.starts(problem) if spec.init == "shortest-path" else None
    search = Search(objective or problem.objective, problem.lower, problem.upper, budget, callback, starts=starts,
                    start_share=spec.init_share)
    start = time.perf_counter()
    result = spec.build().optimize(search, np.random.default_rng(spec.seed))
    if spec.polish and result.success:
        search.budget = spec.budget
        polish(search, result.x)
        result = search.result(1 if search.remaining <= 0 else result.status)
    return search, result, time.perf_counter() - start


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


def run(config: ConfigLike, *, callback: Callable[[OptimizeResult], Any] | None = None) -> Report:
    """Run every configured optimizer on the configured problem.

    :param config: a :class:`Config`, a TOML file's path or the same content as a dict.
    :param callback: called after each iteration of each optimizer with an intermediate
        :class:`OptimizeResult`; raising ``StopIteration`` ends that optimizer's run.
    """
    loaded = isinstance(config, Config)  # a loaded config's problem is built once (_loaded)
    config = _as_config(config)
    problem, found = _loaded(config) if loaded else (build_problem(config), versions(config))
    runs = []
    for spec in config.optimizers:
        search, result, seconds = _search(problem, spec, callback)
        evaluation = control = fallback = fallback_ev = None
        if result.x is not None:
            evaluation = problem.assess(result.x)
            cps = problem.family.control_points(result.x)
            control = None if cps is None else cps[0]
        run_result = RunResult(scenario=config.scenario.name, family=config.path.name, checker=config.checker.name,
                               constraint=config.constraint.name, optimizer=spec.name, label=spec.label,
                               seed=spec.seed,
                               result=result, evaluation=evaluation, control_points=control, seconds=seconds)
        if run_result.tunnels and problem.test == "samples":
            assert result.x is not None  # it tunnels: the best route exists and was evaluated
            fallback = _best_verified(problem, search, result.x)
            if fallback is not None:
                fallback_ev = problem.evaluate(fallback, verify=True)
            run_result = dataclasses.replace(run_result, verified_x=fallback, verified_evaluation=fallback_ev)
        runs.append(run_result)
    return Report(config=config.resolved, versions=dict(found), runs=tuple(runs), problem=problem)


def evaluate(config: ConfigLike, params: Any) -> RouteEvaluation:
    """Evaluate and verify given decision variables (k,) or (P, k) on the configured problem; arrays over P
    (P = 1 for a single vector). ``verified`` and ``clearance`` are None when the family or checker cannot
    verify routes."""
    return (_loaded(config)[0] if isinstance(config, Config) else build_problem(config)).assess(params)


def versions(config: Config) -> dict[str, str]:
    """Versions of Python, curveplan, its dependencies, every plugin distribution installed, and the
    distributions the plugins in use name in their ``dependencies`` attribute (python-fcl and trimesh for the
    ``fcl`` checker)."""
    out = {"python": platform.python_version()}
    plugins = (config.path, config.checker, config.constraint, *config.optimizers)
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
