"""Reading and checking a run's configuration (TOML) before anything runs.

Checking happens in two phases per table, both before any optimization: the core keys against the table's
dataclass (curveplan.tables), then, once the plugin the table names is looked up, the other keys against the
plugin's ``Options`` (unknown keys are errors listing the valid ones).
Every error is a :class:`~curveplan.errors.ConfigError` naming the file and the dotted key.
The full key reference is docs/config.md.
"""

from __future__ import annotations

import dataclasses
import os
import stat
import tomllib
from collections.abc import Mapping
from typing import Any, Generic, Literal, TypeVar, cast

import numpy as np

from .errors import ConfigError, CurveplanError, InapplicableError
from .interfaces import Checker, ConstraintHandler, Optimizer, PathFamily
from .manager import Plugins, get_plugin_manager
from .options import (
    ToleranceOptions,
    check_value,
    option_fields,
    parse_options,
    require_dims,
    require_range,
    split_options,
)
from .scenario import Scenario
from .search import Budget
from .tables import (
    INITS,
    MAX_ITERATIONS,
    MAX_POPULATION,
    MAX_SAMPLES,
    TABLES,
    CheckerTable,
    ObjectiveTable,
    OptimizerTable,
    PathTable,
    PluginsTable,
)

#: The kind of plugin a :class:`PluginSpec` chooses.
P = TypeVar("P")

__all__ = ["Config", "OptimizerSpec", "PluginSpec", "load_config", "load_scenario", "TABLES", "INITS", "MAX_SAMPLES",
           "MAX_POPULATION", "MAX_ITERATIONS"]


@dataclasses.dataclass(frozen=True)
class PluginSpec(Generic[P]):
    """A plugin of the kind *P* (a :class:`~curveplan.PathFamily`, :class:`~curveplan.Checker`...) chosen by
    name with its checked options."""

    name: str
    cls: type[P]  # the plugin's class, of its kind's base
    options: Any

    def build(self, *args: Any, **kwargs: Any) -> P:
        """An instance of the plugin class with these options."""
        cls: Any = self.cls  # each kind's constructor takes its own arguments, options among them
        return cast(P, cls(*args, options=self.options, **kwargs))


@dataclasses.dataclass(frozen=True)
class OptimizerSpec(PluginSpec[Optimizer]):
    """An optimizer with its budget, seed and label (the name of its run in summaries, plots and JSON), and
    how its initial population is drawn: *init* one of :data:`INITS`, *init_share* the share of it drawn
    around the shortest paths' fits when *init* is ``"shortest-path"``; whether the best route is polished
    (``[optimizer] polish``, by default exactly when *init* is ``"shortest-path"``: the warm start's routes
    lie in the right basin, and a local refinement takes them the last way, docs/warm-start.md)."""

    budget: Budget = Budget()
    seed: int = 0
    label: str = ""
    polish: bool = False
    init: str = "random"
    init_share: float = 0.5


@dataclasses.dataclass(frozen=True)
class Config:
    """A checked configuration, ready to run.

    :ivar source: the file it came from (or ``"<dict>"``).
    :ivar resolved: the full configuration with every default filled in and seeds drawn; loading it again
        gives the same runs.
    """

    source: str
    resolved: dict[str, Any]
    plugins: Plugins
    scenario: Scenario
    path: PluginSpec[PathFamily]
    samples: int
    checker: PluginSpec[Checker]
    test: Literal["continuous", "samples"]
    constraint: PluginSpec[ConstraintHandler]
    clearance: float
    max_curvature: float | None
    test_tolerance: float
    verification_tolerance: float
    optimizers: tuple[OptimizerSpec, ...]


def load_config(config: str | os.PathLike[str] | Mapping[str, Any], *, seed: int | None = None,
                plugins: Plugins | None = None, base: str | os.PathLike[str] | None = None) -> Config:
    """Read and check a configuration: a TOML file's path, or the same content as a dict.

    :param seed: replaces the seed of every optimizer; a mistake in it is reported as the command line's
        ``--seed``, which passes it here.
    :param plugins: the plugin registries to look names up in; by default a new manager honouring
        ``[plugins] disable``.
    :param base: the folder that relative file names in the scenario (a mesh's ``file``) are taken from;
        default: the config file's folder, or the current folder for a dict. The resolved config holds
        them as absolute paths.
    :raises ConfigError: naming the source and the dotted key of the first problem found.
    """
    if seed is not None:
        seed = check_value(seed, int, "--seed")
        require_range(seed, "--seed", 0)
    if isinstance(config, Mapping):
        source, data = "<dict>", dict(config)
    else:
        source = os.fspath(config)
        data = read_toml(source)
    if base is None and source != "<dict>":
        base = os.path.dirname(os.path.abspath(source))
    try:
        return _load(data, source, seed, plugins, os.fspath(base) if base is not None else None)
    except ConfigError as err:
        raise err.within(source=source) from None
    except CurveplanError as err:  # unknown or duplicate plugin names, inapplicable plugins
        raise ConfigError("", str(err), source) from None


#: The largest config file read, in bytes: a config is a few kilobytes; /dev/zero is not one.
MAX_CONFIG_BYTES = 1 << 20

#: How deeply tables and arrays may nest in a config (a scenario's vertices are three levels down).
MAX_NESTING = 16


def read_toml(source: str) -> dict[str, Any]:
    """The parsed TOML of the regular file *source*, of at most :data:`MAX_CONFIG_BYTES` and nested at most
    :data:`MAX_NESTING` deep; ConfigError otherwise. The file's kind is checked before it is opened, so a
    FIFO or a device is refused instead of read until memory runs out or forever."""
    try:
        info = os.stat(source)
        if stat.S_ISDIR(info.st_mode):
            raise ConfigError("", "is a directory, not a config file", source)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError("", "is not a regular file", source)
        if info.st_size > MAX_CONFIG_BYTES:
            raise ConfigError("", f"is {info.st_size} bytes; a config file has at most {MAX_CONFIG_BYTES}", source)
        with open(source, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ConfigError("", f"has more than {MAX_CONFIG_BYTES} bytes", source)
        data = tomllib.loads(raw.decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError("", "no such file", source) from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("", f"TOML syntax error: {err}", source) from None
    except RecursionError:
        raise ConfigError("", f"tables or arrays nested more than {MAX_NESTING} deep", source) from None
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ConfigError("", f"cannot read: {err}", source) from None
    _check_nesting(data, source)
    return data


def _check_nesting(data: Any, source: str) -> None:
    """ConfigError naming the first key nested deeper than :data:`MAX_NESTING` (checked without recursion)."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, key, depth = stack.pop()
        if depth > MAX_NESTING:
            raise ConfigError(key, f"nested more than {MAX_NESTING} deep", source)
        if isinstance(value, dict):
            stack.extend((v, f"{key}.{k}" if key else str(k), depth + 1) for k, v in value.items())
        elif isinstance(value, list):
            stack.extend((v, f"{key}[{i}]", depth + 1) for i, v in enumerate(value))


def _load(data: dict[str, Any], source: str, seed: int | None, plugins: Plugins | None, base: str | None) -> Config:
    for key in data:
        if key == "study" and key not in TABLES:
            raise ConfigError(key, "this is a study file (a run config plus [study]): run it with `curveplan "
                              f"study FILE`; a run config's tables are {', '.join(TABLES)}")
        if key not in TABLES:
            raise ConfigError(key, f"unknown table; valid tables: {', '.join(TABLES)}")
    for key in ("scenario", "optimizer"):
        if key not in data:
            raise ConfigError(key, "missing required table")
    plugin_table = parse_options(PluginsTable, _table(data.get("plugins", {}), "plugins"), "plugins")
    if plugins is None:
        plugins = get_plugin_manager(blocked=plugin_table.disable, source=source)

    scenario, scenario_dict = _scenario(_table(data["scenario"], "scenario"), plugins, base)

    path_table, path = _selected(PathTable, data.get("path", {}), "path", "family", plugins.path_families)
    checker_table, checker = _selected(CheckerTable, data.get("checker", {}), "checker", "backend", plugins.checkers)
    for key, spec, what in (("path.family", path, "path family"), ("checker.backend", checker, "checker")):
        try:
            require_dims(what, spec.name, getattr(spec.cls, "dims", (2,)), scenario.dim)
        except InapplicableError as err:
            raise ConfigError(key, str(err)) from None
    if checker_table.test == "continuous" and not path.cls.has_acceleration_bound:
        raise ConfigError("checker.test", f"path family {path.name!r} gives no bound of |P''(t)|, so its curves "
                          "cannot be tested between samples; set test = \"samples\"")
    objective_table, constraint = _selected(ObjectiveTable, data.get("objective", {}), "objective", "constraint",
                                            plugins.constraints)
    # the continuous test's tolerance: the checker's own, or RouteProblem's default 1e-4 of the extent
    test_tolerance = (checker.options.resolve(scenario.extent) if isinstance(checker.options, ToleranceOptions)
                      else 1e-4 * scenario.extent)
    if objective_table.verification_tolerance is None:  # RouteProblem's default
        objective_table = dataclasses.replace(objective_table, verification_tolerance=test_tolerance / 100.0)
    elif not 0 < 12.0 * objective_table.verification_tolerance < test_tolerance:
        raise ConfigError("objective.verification_tolerance",
                          f"expected a number > 0 and below a twelfth of the checker's tolerance "
                          f"({test_tolerance:.3g}), got {objective_table.verification_tolerance}")

    raw_opt = data["optimizer"]
    tables = raw_opt if isinstance(raw_opt, list) else [raw_opt]
    if not tables:
        raise ConfigError("optimizer", "expected at least one [[optimizer]] table")
    optimizers: list[OptimizerSpec] = []
    resolved_optimizers: list[dict[str, Any]] = []
    labels: dict[str, str] = {}
    for i, table in enumerate(tables):
        prefix = f"optimizer[{i}]" if isinstance(raw_opt, list) else "optimizer"
        spec, resolved_table = _optimizer(table, prefix, plugins, seed)
        if spec.label in labels:
            raise ConfigError(f"{prefix}.label", f"{spec.label!r} already names {labels[spec.label]}; give each "
                              "[[optimizer]] table a unique label (default: the optimizer's name)")
        labels[spec.label] = prefix
        optimizers.append(spec)
        resolved_optimizers.append(_plain(resolved_table, spec.options))

    checker_resolved = _plain(checker_table, checker.options)
    if isinstance(checker.options, ToleranceOptions):
        checker_resolved["tolerance"] = test_tolerance
    resolved = {
        "scenario": scenario_dict,
        "path": _plain(path_table, path.options),
        "checker": checker_resolved,
        "objective": _plain(objective_table, constraint.options),
        "optimizer": resolved_optimizers,
        "plugins": _plain(plugin_table),
    }
    return Config(source=source, resolved=resolved, plugins=plugins, scenario=scenario, path=path,
                  samples=path_table.samples, checker=checker, test=checker_table.test, constraint=constraint,
                  clearance=objective_table.clearance, max_curvature=objective_table.max_curvature,
                  test_tolerance=test_tolerance,
                  verification_tolerance=cast(float, objective_table.verification_tolerance),
                  optimizers=tuple(optimizers))


def _table(value: Any, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(key, f"expected a table, got {value!r}")
    return value


T = TypeVar("T")


def _selected(table_cls: type[T], value: Any, prefix: str, name_key: str, registry: Any) -> tuple[T, PluginSpec[Any]]:
    """A core table (*table_cls*, at the dotted *prefix*) and the plugin it names by *name_key* in *registry*,
    with the table's other keys as that plugin's options."""
    table, rest = split_options(table_cls, _table(value, prefix), prefix)
    name = getattr(table, name_key)
    try:
        cls = registry.get(name)
    except LookupError as err:
        raise ConfigError(f"{prefix}.{name_key}", str(err)) from None
    options = parse_options(cls.Options, rest, prefix, tuple(option_fields(table_cls)))
    return table, PluginSpec(name=name, cls=cls, options=options)


def _plain(*tables: Any) -> dict[str, Any]:
    """The fields of these dataclass instances (a core table, then its plugin's options) as one dict of
    TOML-able plain data: tuples become lists; None values (unset options) are left out."""
    out: dict[str, Any] = {}
    for table in tables:
        for key, value in dataclasses.asdict(table).items():
            if value is not None:
                out[key] = list(value) if isinstance(value, tuple) else value
    return out


def load_scenario(name: str, *, plugins: Plugins | None = None) -> Scenario:
    """The registered scenario called *name* (``"demo/slalom"``), as a config's ``[scenario] name`` reads it.

    :raises ConfigError: no scenario has that name (the message lists the registered ones).
    """
    return _scenario({"name": name}, plugins or get_plugin_manager(), None)[0]


def _scenario(table: Mapping[str, Any], plugins: Plugins, base: str | None) -> tuple[Scenario, dict[str, Any]]:
    geometric = set(table) - {"name", "description"}
    if geometric:
        scenario = Scenario.from_table(table, plugins.obstacle_kinds, base=base, map_readers=plugins.map_readers,
                                       robots=plugins.robots)
    else:
        if "name" not in table:
            raise ConfigError("scenario.name", "missing: give a built-in scenario's name or an inline scenario "
                              f"(bounds, start, goal, obstacles); built-in scenarios: "
                              f"{', '.join(plugins.scenarios.names())}")
        name = check_value(table["name"], str, "scenario.name")
        try:
            entry = plugins.scenarios.get(name)
        except LookupError as err:
            raise ConfigError("scenario.name", str(err)) from None
        try:
            scenario = Scenario.from_table({"name": name, **entry.table}, plugins.obstacle_kinds,
                                           base=entry.base or None, map_readers=plugins.map_readers,
                                           robots=plugins.robots)
        except ConfigError as err:
            raise ConfigError(err.key, f"{err.message} (in built-in scenario {name!r}, {entry.source})") from None
    return scenario, scenario.to_dict()


def _optimizer(table: Any, prefix: str, plugins: Plugins,
               seed: int | None) -> tuple[OptimizerSpec, OptimizerTable]:
    """The optimizer of one ``[[optimizer]]`` table and the table resolved (every default filled in)."""
    core, spec = _selected(OptimizerTable, table, prefix, "name", plugins.optimizers)
    if core.population < spec.cls.min_population:
        raise ConfigError(f"{prefix}.population", f"optimizer {spec.name!r} needs a population of at least "
                          f"{spec.cls.min_population}, got {core.population}")
    run_seed = seed if seed is not None else core.seed
    if run_seed is None:
        # a fresh seed, recorded in the results (entropy drawn by SeedSequence itself is an int)
        run_seed = int(cast(int, np.random.SeedSequence().entropy) % (2**63))
    budget = Budget(core.population, core.iterations, core.evaluations)
    try:
        spec.cls.check_budget(spec.options, budget)
    except ConfigError as err:
        raise err.within(prefix) from None
    resolved = dataclasses.replace(core, seed=run_seed, label=core.label if core.label is not None else spec.name,
                                   polish=core.polish if core.polish is not None else core.init == "shortest-path",
                                   evaluations=budget.evaluations)
    return OptimizerSpec(name=spec.name, cls=spec.cls, options=spec.options, budget=budget, seed=run_seed,
                         label=cast(str, resolved.label), polish=cast(bool, resolved.polish), init=core.init,
                         init_share=core.init_share), resolved
