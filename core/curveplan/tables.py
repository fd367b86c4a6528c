"""The core tables of a config file, declared as plugin ``Options`` are: one frozen dataclass per table.

Each field is one key: its type, its default (with its range, by :func:`~curveplan.options.ranged`) and the
``#:`` comment above it are all the loader (:func:`curveplan.load_config`) and ``curveplan schema`` know of it;
``__post_init__`` checks the ranges (:func:`~curveplan.options.check_ranges`, which calls
:func:`~curveplan.options.require_range`) and what depends on two keys. A table that selects a plugin
(``[path] family``, ``[checker] backend``, ``[objective] constraint``, ``[[optimizer]] name``) takes its own
fields and leaves the rest of its keys to the plugin's ``Options`` (:func:`~curveplan.options.split_options`).
A new core key is one field here.

:class:`StudyTable` is a study file's ``[study]``; :func:`parse_study` checks it and the run config around it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Literal

from .errors import ConfigError
from .options import check_ranges, check_value, ranged, require_range
from .search import Budget

__all__ = ["PathTable", "CheckerTable", "ObjectiveTable", "OptimizerTable", "PluginsTable", "StudyTable",
           "parse_study", "TABLES", "INITS", "MAX_SAMPLES", "MAX_POPULATION", "MAX_ITERATIONS", "MAX_SEEDS",
           "MAX_CELLS", "MAX_RUNS", "POSTHOCS"]

#: The top-level tables of a run config.
TABLES = ("scenario", "path", "checker", "optimizer", "objective", "plugins")

#: Limits of the keys that size a run: each keeps the arrays of one evaluation or the run's length bounded
#: (a run's memory is checked against the machine when its problem is built, curveplan.problem_builder.build_problem).
MAX_SAMPLES = 100_000
MAX_POPULATION = 1_000_000
MAX_ITERATIONS = 1_000_000

#: The most seeds, cells and runs a study may hold (each run is a line of runs.jsonl).
MAX_SEEDS = 100_000
MAX_CELLS = 10_000
MAX_RUNS = 1_000_000

Init = Literal["random", "shortest-path"]

#: The values of ``[optimizer] init``: how the initial population is drawn (see :class:`~curveplan.Search`).
INITS: tuple[str, ...] = Init.__args__  # type: ignore[attr-defined]

Posthoc = Literal["all", "control"]

#: The values of ``[study] posthoc``: the comparisons after the Friedman test across scenes.
POSTHOCS: tuple[str, ...] = Posthoc.__args__  # type: ignore[attr-defined]


@dataclasses.dataclass(frozen=True)
class PathTable:
    """``[path]``: the curve family and its sampling; the other keys are the family's options."""

    #: the path family (``curveplan plugins`` lists them).
    family: str = "bezier"
    #: the number n of curve points checked and used for the length by Simpson's rule (the paper: 700).
    samples: int = ranged(700, 3, MAX_SAMPLES)

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclasses.dataclass(frozen=True)
class CheckerTable:
    """``[checker]``: the obstacle checker and how routes are tested; the other keys are the checker's."""

    #: the checker backend (``curveplan plugins`` lists them).
    backend: str = "analytic"
    #: "continuous": every point of the curve is tested, between samples by the family's bound of |P''(t)|;
    #: "samples": only the samples are (the paper's test).
    test: Literal["continuous", "samples"] = "continuous"


@dataclasses.dataclass(frozen=True)
class ObjectiveTable:
    """``[objective]``: the constraint handler and the route's constraints; the other keys are the handler's."""

    #: the constraint handler, which turns length and violations into the fitness.
    constraint: str = "death"
    #: the distance a route keeps from every obstacle (0: it may touch them).
    clearance: float = ranged(0.0, 0)
    #: the largest curvature a route may have (none if unset).
    max_curvature: float | None = ranged(None, 0, low_open=True)
    #: the tolerance of the independent verification of the reported route, below a twelfth of the
    #: checker's tolerance (default: a hundredth of it).
    verification_tolerance: float | None = None

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclasses.dataclass(frozen=True)
class OptimizerTable:
    """``[[optimizer]]``: one optimizer run with its budget and seed; the other keys are the optimizer's."""

    #: the optimizer (``curveplan plugins`` lists them).
    name: str
    #: the name of its run in summaries, plots and JSON (default: the optimizer's name).
    label: str | None = None
    #: individuals per iteration (P); at least the optimizer's minimum.
    population: int = ranged(Budget.population, high=MAX_POPULATION)
    #: iterations after the initial population.
    iterations: int = ranged(Budget.iterations, 1, MAX_ITERATIONS)
    #: the seed of the run's random numbers (default: a fresh one, recorded in the results).
    seed: int | None = ranged(None, 0)
    #: the evaluation allowance (default: population x (iterations + 1)).
    evaluations: int | None = None
    #: whether the best route is refined by Nelder-Mead at the end (default: when init is "shortest-path").
    polish: bool | None = None
    #: how the initial population is drawn: uniformly, or partly around the shortest paths' fits.
    init: Init = "random"
    #: the share of the initial population drawn around the shortest paths' fits (init = "shortest-path").
    init_share: float = ranged(0.5, 0, 1, low_open=True)

    def __post_init__(self) -> None:
        if self.label is not None and not self.label.strip():
            raise ConfigError("label", "expected a non-empty label")
        check_ranges(self)
        if self.evaluations is not None and self.evaluations < self.population:
            raise ConfigError("evaluations", "expected at least one population's worth of evaluations, got "
                              f"{self.evaluations}")


@dataclasses.dataclass(frozen=True)
class PluginsTable:
    """``[plugins]``: which registered plugins this config leaves out."""

    #: plugins (by their registered name, ``curveplan plugins``) not to load.
    disable: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class StudyTable:
    """A study file's ``[study]``: the cells (scenarios x variants x grid points) and the seeds each runs.

    Build it with :func:`parse_study`, which checks the shapes of its keys with the messages of a study file.
    """

    #: the number of seeds (n: 0 .. n - 1), or a list of distinct seeds >= 0; every cell runs each.
    seeds: int | tuple[int, ...] = 30
    #: dotted config keys ("optimizer.name") and the values each takes; the cells are their product.
    grid: dict[str, tuple[Any, ...]] = dataclasses.field(default_factory=dict)
    #: [[study.variants]]: each a unique label and dotted-key overrides, crossed with the grid.
    variants: tuple[dict[str, Any], ...] = ()
    #: [[study.scenarios]]: the scenario tables the cells run on, instead of the file's [scenario].
    scenarios: tuple[dict[str, Any], ...] = ()
    #: the ratios (each > 1, length / lower bound) a run counts as reached when its best verified route is
    #: at most that long: the fixed-target ECDFs and the time to each target (targets.csv).
    targets: tuple[float, ...] = (1.05, 1.01)
    #: the post-hoc test after the Friedman test across scenes: every pair of cells, or each against control.
    posthoc: Posthoc = "all"
    #: the label of the control cell (posthoc = "control"): a cell's label, without its scenario.
    control: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.seeds, int):  # a list of seeds is checked by parse_study
            require_range(self.seeds, "seeds", 1, MAX_SEEDS, what="a number of seeds")
        check_ranges(self)
        if self.posthoc == "control" and (self.control is None or not self.control.strip()):
            raise ConfigError("control", 'missing: posthoc = "control" compares every cell with the cell this '
                              "key labels")
        if self.posthoc != "control" and self.control is not None:
            raise ConfigError("control", f'is read only with posthoc = "control", not {self.posthoc!r}')
        if not self.targets:
            raise ConfigError("targets", "expected at least one target ratio")
        for i, target in enumerate(self.targets):
            require_range(target, f"targets[{i}]", 1, low_open=True)
        if len(set(self.targets)) != len(self.targets):
            raise ConfigError("targets", f"a target appears twice in {list(self.targets)}")
        count, seeds = self.cell_count, len(self.seed_values)
        if count > MAX_CELLS or count * seeds > MAX_RUNS:
            raise ConfigError("", f"{count} cells x {seeds} seeds; at most {MAX_CELLS} cells and {MAX_RUNS} runs")

    @property
    def seed_values(self) -> tuple[int, ...]:
        """The seeds every cell runs."""
        return tuple(range(self.seeds)) if isinstance(self.seeds, int) else self.seeds

    @property
    def cell_count(self) -> int:
        """The number of cells, given the scenarios the study runs on (at least one: the file's)."""
        points = math.prod(len(values) for values in self.grid.values())
        return max(len(self.scenarios), 1) * max(len(self.variants), 1) * points


def parse_study(data: Mapping[str, Any]) -> tuple[StudyTable, dict[str, Any]]:
    """Check a study file's content: its ``[study]`` table, its other tables' names and its single
    ``[optimizer]`` (without a seed: the seeds come from ``[study] seeds``).

    :returns: the study table (its ``scenarios`` the file's ``[scenario]`` alone when it has no
        ``[[study.scenarios]]``) and the run config every cell starts from: *data* without ``[study]``, the
        optimizer as one table. *data* is not changed.
    :raises ConfigError: naming the dotted key of the first problem (not yet the file: the caller adds it).
    """
    if "study" not in data:
        raise ConfigError("study", "missing required table: a study file is a run config plus a [study] table "
                          "(docs/studies.md)")
    table = data["study"]
    if not isinstance(table, Mapping):
        raise ConfigError("study", f"expected a table, got {table!r}")
    keys = tuple(f.name for f in dataclasses.fields(StudyTable))
    for key in table:
        if key not in keys:
            raise ConfigError(f"study.{key}", f"unknown key; valid keys here: {', '.join(keys)}")
    base = {k: v for k, v in data.items() if k != "study"}
    for key in base:
        if key not in TABLES:
            raise ConfigError(key, f"unknown table; valid tables: study, {', '.join(TABLES)}")
    targets = check_value(table.get("targets", [1.05, 1.01]), tuple[float, ...], "study.targets")
    posthoc = {"posthoc": check_value(table.get("posthoc", "all"), Posthoc, "study.posthoc"),
               "control": check_value(table.get("control"), str | None, "study.control")}
    study = _study_table(seeds=_seeds(table.get("seeds", 30)), targets=targets, **posthoc)

    optimizer = base.get("optimizer")
    if isinstance(optimizer, list):
        if len(optimizer) != 1:
            raise ConfigError("optimizer", "a study file has a single [optimizer] table; vary the optimizer with "
                              "[study.grid] (\"optimizer.name\" = [...]) or [[study.variants]]")
        base["optimizer"] = optimizer = optimizer[0]
    if optimizer is None:
        raise ConfigError("optimizer", "missing required table")
    if not isinstance(optimizer, Mapping):
        raise ConfigError("optimizer", f"expected a table, got {optimizer!r}")
    if "seed" in optimizer:
        raise ConfigError("optimizer.seed", "a study sets the seed of every run from [study] seeds; remove it")

    grid = _grid(table.get("grid", {}))
    variants = _variants(table.get("variants", []), grid)
    scenarios = _scenarios(table, base)
    return _study_table(seeds=study.seeds, grid=grid, variants=variants, scenarios=scenarios,
                        targets=targets, **posthoc), base


def _study_table(**fields: Any) -> StudyTable:
    """A StudyTable of these fields; its own checks' keys nested under ``study``."""
    try:
        return StudyTable(**fields)
    except ConfigError as err:
        raise err.within("study") from None


def _seeds(value: Any) -> int | tuple[int, ...]:
    if isinstance(value, bool) or not isinstance(value, (int, list)):
        raise ConfigError("study.seeds", f"expected a number of seeds or a list of seeds, got {value!r}")
    if isinstance(value, int):
        return value
    if not value or len(value) > MAX_SEEDS:
        raise ConfigError("study.seeds", f"expected a list of 1 to {MAX_SEEDS} seeds, got {len(value)}")
    for i, seed in enumerate(value):
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ConfigError(f"study.seeds[{i}]", f"expected an integer >= 0, got {seed!r}")
    if len(set(value)) != len(value):
        raise ConfigError("study.seeds", "a seed appears twice")
    return tuple(value)


def _check_dotted(key: Any, where: str) -> None:
    if not isinstance(key, str) or "." not in key or any(not part for part in key.split(".")):
        raise ConfigError(where, f"expected a dotted config key such as \"optimizer.name\", got {key!r}")
    table = key.split(".")[0]
    if table not in TABLES or table == "scenario":
        tables = ", ".join(t for t in TABLES if t != "scenario")
        raise ConfigError(where, f"{key!r}: the first part must name a table of the config ({tables}); vary "
                          "scenarios with [[study.scenarios]]")
    if key == "optimizer.seed":
        raise ConfigError(where, "the seed of every run comes from [study] seeds")


def _grid(value: Any) -> dict[str, tuple[Any, ...]]:
    if not isinstance(value, Mapping):
        raise ConfigError("study.grid", f"expected a table of dotted keys and lists of values, got {value!r}")
    grid: dict[str, tuple[Any, ...]] = {}
    for key, values in value.items():
        where = f'study.grid."{key}"'
        _check_dotted(key, where)
        if not isinstance(values, list) or not values:
            raise ConfigError(where, f"expected a non-empty list of values, got {values!r}")
        grid[key] = tuple(values)
    return grid


def _variants(value: Any, grid: Mapping[str, Any]) -> tuple[dict[str, Any], ...]:
    if not isinstance(value, list):
        raise ConfigError("study.variants", "expected an array of tables [[study.variants]]")
    out: list[dict[str, Any]] = []
    labels: set[str] = set()
    for i, variant in enumerate(value):
        prefix = f"study.variants[{i}]"
        if not isinstance(variant, Mapping):
            raise ConfigError(prefix, f"expected a table, got {variant!r}")
        label = variant.get("label")
        if not isinstance(label, str) or not label.strip():
            raise ConfigError(f"{prefix}.label", "missing: every variant needs a non-empty label")
        if label in labels:
            raise ConfigError(f"{prefix}.label", f"{label!r} labels two variants")
        labels.add(label)
        for key in variant:
            if key == "label":
                continue
            if isinstance(variant[key], Mapping):
                raise ConfigError(f"{prefix}.{key}", 'write overrides as quoted dotted keys: "path.family" = "bspline"')
            _check_dotted(key, f'{prefix}."{key}"')
            if key in grid:
                raise ConfigError(f'{prefix}."{key}"', "is also a key of [study.grid]; set it in one place")
        out.append(dict(variant))
    return tuple(out)


def _scenarios(table: Mapping[str, Any], data: Mapping[str, Any]) -> tuple[dict[str, Any], ...]:
    if "scenarios" not in table:
        if "scenario" not in data:
            raise ConfigError("scenario", "missing required table (or give [[study.scenarios]])")
        return (data["scenario"],)
    value = table["scenarios"]
    if "scenario" in data:
        raise ConfigError("study.scenarios", "the file has a [scenario] table too; give one or the other")
    if not isinstance(value, list) or not value:
        raise ConfigError("study.scenarios", "expected a non-empty array of tables [[study.scenarios]]")
    for i, entry in enumerate(value):
        if not isinstance(entry, Mapping):
            raise ConfigError(f"study.scenarios[{i}]", f"expected a scenario table, got {entry!r}")
    return tuple(value)
