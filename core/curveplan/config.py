"""Reading and checking a run's configuration (TOML) before anything runs.

Checking happens in two phases, both before any optimization: the core tables and keys (unknown ones are
errors listing the valid ones), then, once the plugins are looked up by name, each plugin's own keys against
its ``Options``. Every error is a :class:`~curveplan.errors.ConfigError` naming the file and the dotted key.
The full key reference is docs/config.md.
"""

from __future__ import annotations

import dataclasses
import os
import stat
import tomllib
from collections.abc import Mapping
from typing import Any, Literal, cast

import numpy as np

from .errors import ConfigError, CurveplanError
from .manager import Plugins, get_plugin_manager
from .options import ToleranceOptions, check_value, option_fields, parse_options
from .scenario import Scenario
from .search import Budget

__all__ = ["Config", "OptimizerSpec", "PluginSpec", "load_config", "TABLES", "INITS"]

#: The values of ``[optimizer] init``: how the initial population is drawn (see :class:`~curveplan.Search`).
INITS = ("random", "shortest-path")

#: The top-level tables of a config file.
TABLES = ("scenario", "path", "checker", "optimizer", "objective", "plugins")

#: Core keys per table, with their types and defaults; every other key goes to the selected plugin.
_CORE_KEYS: dict[str, dict[str, tuple[Any, Any]]] = {
    "path": {"family": (str, "bezier"), "samples": (int, 700)},
    "checker": {"backend": (str, "analytic"), "test": (Literal["continuous", "samples"], "continuous")},
    "optimizer": {"name": (str, dataclasses.MISSING), "label": (str | None, None), "population": (int, 20),
                  "iterations": (int, 25), "seed": (int | None, None), "evaluations": (int | None, None),
                  "polish": (bool | None, None), "init": (str, "random"), "init_share": (float, 0.5)},
    "objective": {"constraint": (str, "death"), "clearance": (float, 0.0), "max_curvature": (float | None, None),
                  "verification_tolerance": (float | None, None)},
    "plugins": {"disable": (tuple[str, ...], ())},
}


@dataclasses.dataclass(frozen=True)
class PluginSpec:
    """A plugin chosen by name with its checked options."""

    name: str
    cls: type[Any]  # the plugin's class, of its kind's base (the registries hold every kind: Registry[Any])
    options: Any

    def build(self, *args: Any, **kwargs: Any) -> Any:
        """An instance of the plugin class with these options."""
        return self.cls(*args, options=self.options, **kwargs)


@dataclasses.dataclass(frozen=True)
class OptimizerSpec(PluginSpec):
    """An optimizer with its budget, seed and label (the name of its run in summaries, plots and JSON), and
    how its initial population is drawn: *init* one of :data:`INITS`, *init_share* the share of it drawn
    around the shortest paths' fits when *init* is ``"shortest-path"``; whether the best route is polished
    (``[optimizer] polish``, by default exactly when *init* is ``"shortest-path"``: the warm start's routes
    lie in the right basin, and a local refinement takes them the last way, docs/warm-start.md)."""

    budget: Budget = Budget(20, 25)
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
    path: PluginSpec
    samples: int
    checker: PluginSpec
    test: Literal["continuous", "samples"]
    constraint: PluginSpec
    clearance: float
    max_curvature: float | None
    test_tolerance: float
    verification_tolerance: float
    optimizers: tuple[OptimizerSpec, ...]


def load_config(config: str | os.PathLike[str] | Mapping[str, Any], *, seed: int | None = None,
                plugins: Plugins | None = None, base: str | os.PathLike[str] | None = None) -> Config:
    """Read and check a configuration: a TOML file's path, or the same content as a dict.

    :param seed: replaces the seed of every optimizer.
    :param plugins: the plugin registries to look names up in; by default a new manager honouring
        ``[plugins] disable``.
    :param base: the folder that relative file names in the scenario (a mesh's ``file``) are taken from;
        default: the config file's folder, or the current folder for a dict. The resolved config holds
        them as absolute paths.
    :raises ConfigError: naming the source and the dotted key of the first problem found.
    """
    if isinstance(config, Mapping):
        source, data = "<dict>", dict(config)
    else:
        source = os.fspath(config)
        data = _read_toml(source)
    if base is None and source != "<dict>":
        base = os.path.dirname(os.path.abspath(source))
    try:
        return _load(data, source, seed, plugins, os.fspath(base) if base is not None else None)
    except ConfigError as err:
        raise err.within(source=source) from None
    except CurveplanError as err:  # unknown or duplicate plugin names, inapplicable plugins
        raise ConfigError("", str(err), source) from None


#: Limits of the keys that size a run: each keeps the arrays of one evaluation or the run's length bounded
#: (a run's memory is checked against the machine when its problem is built, curveplan.run.build_problem).
MAX_SAMPLES = 100_000
MAX_POPULATION = 1_000_000
MAX_ITERATIONS = 1_000_000

#: The largest config file read, in bytes: a config is a few kilobytes; /dev/zero is not one.
MAX_CONFIG_BYTES = 1 << 20

#: How deeply tables and arrays may nest in a config (a scenario's vertices are three levels down).
MAX_NESTING = 16


def _read_toml(source: str) -> dict[str, Any]:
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
        if key not in TABLES:
            raise ConfigError(key, f"unknown table; valid tables: {', '.join(TABLES)}")
    for key in ("scenario", "optimizer"):
        if key not in data:
            raise ConfigError(key, "missing required table")
    plugin_table, _ = _core("plugins", _table(data.get("plugins", {}), "plugins"))
    if plugins is None:
        plugins = get_plugin_manager(blocked=plugin_table["disable"])

    scenario, scenario_dict = _scenario(_table(data["scenario"], "scenario"), plugins, base)

    path_core, path_rest = _core("path", _table(data.get("path", {}), "path"))
    if not 3 <= path_core["samples"] <= MAX_SAMPLES:
        raise ConfigError("path.samples", f"expected an integer in [3, {MAX_SAMPLES}], got {path_core['samples']}")
    path = _plugin(plugins.path_families, path_core["family"], "path.family", path_rest, "path",
                   tuple(_CORE_KEYS["path"]))
    checker_core, checker_rest = _core("checker", _table(data.get("checker", {}), "checker"))
    checker = _plugin(plugins.checkers, checker_core["backend"], "checker.backend", checker_rest, "checker",
                      tuple(_CORE_KEYS["checker"]))
    for key, spec, what in (("path.family", path, "path family"), ("checker.backend", checker, "checker")):
        dims = getattr(spec.cls, "dims", (2,))
        if scenario.dim not in dims:
            raise ConfigError(key, f"{what} {spec.name!r} handles {' and '.join(f'{d}-D' for d in dims)} scenarios "
                              f"only; this one is {scenario.dim}-D")
    if checker_core["test"] == "continuous" and not path.cls.has_acceleration_bound:
        raise ConfigError("checker.test", f"path family {path.name!r} gives no bound of |P''(t)|, so its curves "
                          "cannot be tested between samples; set test = \"samples\"")
    objective_core, objective_rest = _core("objective", _table(data.get("objective", {}), "objective"))
    if objective_core["clearance"] < 0:
        raise ConfigError("objective.clearance", f"expected a number >= 0, got {objective_core['clearance']}")
    if objective_core["max_curvature"] is not None and objective_core["max_curvature"] <= 0:
        raise ConfigError("objective.max_curvature",
                          f"expected a number > 0, got {objective_core['max_curvature']}")
    # the continuous test's tolerance: the checker's own, or RouteProblem's default 1e-4 of the extent
    test_tolerance = (checker.options.resolve(scenario.extent) if isinstance(checker.options, ToleranceOptions)
                      else 1e-4 * scenario.extent)
    if objective_core["verification_tolerance"] is None:
        objective_core["verification_tolerance"] = test_tolerance / 100.0  # RouteProblem's default
    elif not 0 < 12.0 * objective_core["verification_tolerance"] < test_tolerance:
        raise ConfigError("objective.verification_tolerance",
                          f"expected a number > 0 and below a twelfth of the checker's tolerance "
                          f"({test_tolerance:.3g}), got {objective_core['verification_tolerance']}")
    constraint = _plugin(plugins.constraints, objective_core["constraint"], "objective.constraint",
                         objective_rest, "objective", tuple(_CORE_KEYS["objective"]))

    raw_opt = data["optimizer"]
    tables = raw_opt if isinstance(raw_opt, list) else [raw_opt]
    if not tables:
        raise ConfigError("optimizer", "expected at least one [[optimizer]] table")
    optimizers: list[OptimizerSpec] = []
    labels: dict[str, str] = {}
    for i, table in enumerate(tables):
        prefix = f"optimizer[{i}]" if isinstance(raw_opt, list) else "optimizer"
        spec = _optimizer(_table(table, prefix), prefix, plugins, seed)
        if spec.label in labels:
            raise ConfigError(f"{prefix}.label", f"{spec.label!r} already names {labels[spec.label]}; give each "
                              "[[optimizer]] table a unique label (default: the optimizer's name)")
        labels[spec.label] = prefix
        optimizers.append(spec)

    checker_resolved = {**checker_core, **_plain_options(checker.options)}
    if isinstance(checker.options, ToleranceOptions):
        checker_resolved["tolerance"] = test_tolerance
    resolved = {
        "scenario": scenario_dict,
        "path": {**path_core, **_plain_options(path.options)},
        "checker": checker_resolved,
        "objective": {**{k: v for k, v in objective_core.items() if v is not None},
                      **_plain_options(constraint.options)},
        "optimizer": [_resolved_optimizer(spec) for spec in optimizers],
        "plugins": {"disable": list(plugin_table["disable"])},
    }
    return Config(source=source, resolved=resolved, plugins=plugins, scenario=scenario, path=path,
                  samples=path_core["samples"], checker=checker, test=checker_core["test"], constraint=constraint,
                  clearance=objective_core["clearance"], max_curvature=objective_core["max_curvature"],
                  test_tolerance=test_tolerance, verification_tolerance=objective_core["verification_tolerance"],
                  optimizers=tuple(optimizers))


def _table(value: Any, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(key, f"expected a table, got {value!r}")
    return value


def _core(table_name: str, table: Mapping[str, Any],
          prefix: str | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a table into its checked core keys (defaults filled in) and the rest (the plugin's keys)."""
    prefix = prefix or table_name
    spec = _CORE_KEYS[table_name]
    core = {}
    for key, (tp, default) in spec.items():
        if key in table:
            core[key] = check_value(table[key], tp, f"{prefix}.{key}")
        elif default is dataclasses.MISSING:
            raise ConfigError(f"{prefix}.{key}", "missing required key")
        else:
            core[key] = default
    rest = {k: v for k, v in table.items() if k not in spec}
    if table_name == "plugins" and rest:
        key = next(iter(rest))
        raise ConfigError(f"{prefix}.{key}", f"unknown key; valid keys here: {', '.join(spec)}")
    return core, rest


def _plugin(registry: Any, name: str, name_key: str, rest: Mapping[str, Any], prefix: str,
            reserved: tuple[str, ...]) -> PluginSpec:
    try:
        cls = registry.get(name)
    except LookupError as err:
        raise ConfigError(name_key, str(err)) from None
    return PluginSpec(name=name, cls=cls, options=parse_options(cls.Options, rest, prefix, reserved))


def _scenario(table: Mapping[str, Any], plugins: Plugins, base: str | None) -> tuple[Scenario, dict[str, Any]]:
    geometric = set(table) - {"name", "description"}
    if geometric:
        scenario = Scenario.from_table(table, plugins.obstacle_kinds, base=base, map_readers=plugins.map_readers)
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
                                           base=entry.base or None, map_readers=plugins.map_readers)
        except ConfigError as err:
            raise ConfigError(err.key, f"{err.message} (in built-in scenario {name!r}, {entry.source})") from None
    return scenario, scenario.to_dict()


def _optimizer(table: Mapping[str, Any], prefix: str, plugins: Plugins, seed: int | None) -> OptimizerSpec:
    core, rest = _core("optimizer", table, prefix)
    spec = _plugin(plugins.optimizers, core["name"], f"{prefix}.name", rest, prefix, tuple(_CORE_KEYS["optimizer"]))
    if core["population"] < spec.cls.min_population:
        raise ConfigError(f"{prefix}.population", f"optimizer {spec.name!r} needs a population of at least "
                          f"{spec.cls.min_population}, got {core['population']}")
    if core["population"] > MAX_POPULATION:
        raise ConfigError(f"{prefix}.population", f"expected at most {MAX_POPULATION}, got {core['population']}")
    if not 1 <= core["iterations"] <= MAX_ITERATIONS:
        raise ConfigError(f"{prefix}.iterations", f"expected an integer in [1, {MAX_ITERATIONS}], got "
                          f"{core['iterations']}")
    if core["evaluations"] is not None and core["evaluations"] < core["population"]:
        raise ConfigError(f"{prefix}.evaluations", "expected at least one population's worth of evaluations, "
                          f"got {core['evaluations']}")
    if core["init"] not in INITS:
        raise ConfigError(f"{prefix}.init", f"expected one of {', '.join(map(repr, INITS))}, got {core['init']!r}")
    if not 0.0 < core["init_share"] <= 1.0:
        raise ConfigError(f"{prefix}.init_share", f"expected a number in (0, 1], got {core['init_share']}")
    if core["label"] is not None and not core["label"].strip():
        raise ConfigError(f"{prefix}.label", "expected a non-empty label")
    run_seed = seed if seed is not None else core["seed"]
    if run_seed is None:
        # a fresh seed, recorded in the results (entropy drawn by SeedSequence itself is an int)
        run_seed = int(cast(int, np.random.SeedSequence().entropy) % (2**63))
    if run_seed < 0:
        raise ConfigError(f"{prefix}.seed", f"expected an integer >= 0, got {run_seed}")
    budget = Budget(core["population"], core["iterations"], core["evaluations"])
    try:
        spec.cls.check_budget(spec.options, budget)
    except ConfigError as err:
        raise err.within(prefix) from None
    return OptimizerSpec(name=spec.name, cls=spec.cls, options=spec.options, budget=budget, seed=run_seed,
                         label=core["label"] if core["label"] is not None else spec.name,
                         polish=core["polish"] if core["polish"] is not None else core["init"] == "shortest-path",
                         init=core["init"], init_share=core["init_share"])


def _resolved_optimizer(spec: OptimizerSpec) -> dict[str, Any]:
    out = {"name": spec.name, "label": spec.label, "population": spec.budget.population,
           "iterations": spec.budget.iterations, "seed": spec.seed, "evaluations": spec.budget.evaluations,
           "polish": spec.polish, "init": spec.init, "init_share": spec.init_share}
    return {**out, **_plain_options(spec.options)}


def _plain_options(options: Any) -> dict[str, Any]:
    """An options instance as TOML-able plain data (tuples become lists; None values are left out)."""
    out = {}
    for key in option_fields(type(options)):
        value = getattr(options, key)
        if value is None:
            continue
        out[key] = _listify(value)
    return out


def _listify(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_listify(v) for v in value]
    return value
