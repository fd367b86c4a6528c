"""Study files: a run config's tables plus ``[study]``, checked and expanded into cells (scenario x variant x
grid point); every cell x seed is a run (docs/studies.md)."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import os
import time
from collections.abc import Mapping
from typing import Any

from ..config import TABLES, Config, _read_toml, load_config
from ..errors import ConfigError, CurveplanError
from ..manager import Plugins, get_plugin_manager
from ..options import check_value
from ..output import finite
from ..problem import RouteProblem
from ..run import problem_for, versions

__all__ = ["Study", "Cell", "load_study", "STUDY_KEYS", "MAX_SEEDS", "MAX_CELLS", "MAX_RUNS"]

#: The keys of a study file's ``[study]`` table.
STUDY_KEYS = ("seeds", "grid", "variants", "scenarios", "ratio_target")

#: The most seeds, cells and runs a study may hold (each run is a line of runs.jsonl).
MAX_SEEDS = 100_000
MAX_CELLS = 10_000
MAX_RUNS = 1_000_000


@dataclasses.dataclass(frozen=True)
class Cell:
    """One combination of a study: a scenario, a variant and a grid point, checked like a run config.

    :ivar scenario: the scenario's name.
    :ivar label: the variant's label and the grid point's values joined by ``/`` (the optimizer's name when
        the study has neither).
    :ivar overrides: the dotted keys the variant and the grid point set.
    :ivar config: the resolved run config (one optimizer, seed 0); a run sets the seed.
    """

    scenario: str
    label: str
    overrides: dict[str, Any]
    config: dict[str, Any]
    loaded: Config = dataclasses.field(repr=False, compare=False)

    @property
    def name(self) -> str:
        """How errors and logs name the cell."""
        return f"scenario {self.scenario!r}, cell {self.label!r}"

    def run_config(self, seed: int) -> dict[str, Any]:
        """The resolved config of the run with *seed*."""
        config = copy.deepcopy(self.config)
        config["optimizer"][0]["seed"] = int(seed)
        return config

    def problem(self) -> RouteProblem:
        """The cell's problem, built once per process (the one :func:`load_study` checked)."""
        return problem_for(self.loaded)

    def key(self, seed: int) -> str:
        """The run's identity: a hash of the cell's label and the run's resolved config (seed included). A
        finished run is reused only under the same key; a changed config is a new run."""
        text = json.dumps({"scenario": self.scenario, "label": self.label, "config": finite(self.run_config(seed))},
                          sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


@dataclasses.dataclass(frozen=True)
class Study:
    """A checked study: its cells and seeds, ready to run.

    :ivar source: the file it came from (or ``"<dict>"``).
    :ivar table: the ``[study]`` table as given.
    :ivar ratio_target: the ratio the fixed-target ECDF counts as reached (``[study] ratio_target``).
    :ivar seconds: the time :func:`load_study` took (it loads every cell and builds its problem).
    """

    source: str
    seeds: tuple[int, ...]
    cells: tuple[Cell, ...]
    table: dict[str, Any]
    ratio_target: float = 1.1
    seconds: float = 0.0

    def runs(self) -> list[tuple[Cell, int]]:
        """Every run, cell by cell, seed by seed."""
        return [(cell, seed) for cell in self.cells for seed in self.seeds]

    def to_dict(self) -> dict[str, Any]:
        """study.json: the resolved study, every cell's resolved config and the versions in use."""
        return finite({"schema_version": 1, "source": self.source, "seeds": list(self.seeds),
                       "ratio_target": self.ratio_target, "study": self.table,
                       "cells": [{"scenario": c.scenario, "label": c.label, "overrides": c.overrides,
                                  "config": c.config} for c in self.cells],
                       "versions": versions(self.cells[0].loaded)})


def load_study(study: str | os.PathLike[str] | Mapping[str, Any], *, plugins: Plugins | None = None,
               source: str | None = None) -> Study:
    """Read and check a study file (a TOML path, or the same content as a dict): every cell is loaded as a run
    config and its problem built, so that every mistake shows before anything runs.

    :param source: how errors and study.json name a dict's origin (default ``"<dict>"``), e.g. the file it
        was read from before overrides were applied.
    :raises ConfigError: naming the source, the dotted key and, for a mistake in one cell, the cell.
    """
    start = time.perf_counter()
    if isinstance(study, Mapping):
        source, data = source or "<dict>", copy.deepcopy(dict(study))
    else:
        source = os.fspath(study)
        data = _read_toml(source)
    try:
        checked = _load_study(data, source, plugins)
    except ConfigError as err:
        raise err.within(source=source) from None
    return dataclasses.replace(checked, seconds=time.perf_counter() - start)


def _load_study(data: dict[str, Any], source: str, plugins: Plugins | None) -> Study:
    if "study" not in data:
        raise ConfigError("study", "missing required table: a study file is a run config plus a [study] table "
                          "(docs/studies.md)")
    table = data.pop("study")
    if not isinstance(table, Mapping):
        raise ConfigError("study", f"expected a table, got {table!r}")
    for key in table:
        if key not in STUDY_KEYS:
            raise ConfigError(f"study.{key}", f"unknown key; valid keys here: {', '.join(STUDY_KEYS)}")
    for key in data:
        if key not in TABLES:
            raise ConfigError(key, f"unknown table; valid tables: study, {', '.join(TABLES)}")
    seeds = _seeds(table.get("seeds", 30))
    ratio_target = check_value(table.get("ratio_target", 1.1), float, "study.ratio_target")
    if not ratio_target >= 1.0:
        raise ConfigError("study.ratio_target", f"expected a number >= 1, got {ratio_target}")

    optimizer = data.get("optimizer")
    if isinstance(optimizer, list):
        if len(optimizer) != 1:
            raise ConfigError("optimizer", "a study file has a single [optimizer] table; vary the optimizer with "
                              "[study.grid] (\"optimizer.name\" = [...]) or [[study.variants]]")
        data["optimizer"] = optimizer = optimizer[0]
    if optimizer is None:
        raise ConfigError("optimizer", "missing required table")
    if not isinstance(optimizer, Mapping):
        raise ConfigError("optimizer", f"expected a table, got {optimizer!r}")
    if "seed" in optimizer:
        raise ConfigError("optimizer.seed", "a study sets the seed of every run from [study] seeds; remove it")

    grid = _grid(table.get("grid", {}))
    variants = _variants(table.get("variants", []), grid)
    scenarios = _scenarios(table, data)
    points = list(itertools.product(*grid.values())) if grid else [()]
    n_cells = len(scenarios) * max(len(variants), 1) * len(points)
    if n_cells > MAX_CELLS or n_cells * len(seeds) > MAX_RUNS:
        raise ConfigError("study", f"{n_cells} cells x {len(seeds)} seeds; at most {MAX_CELLS} cells and "
                          f"{MAX_RUNS} runs")

    managers: dict[tuple[str, ...], Plugins] = {}
    cells: list[Cell] = []
    seen: dict[tuple[str, str], int] = {}
    for s, scenario in enumerate(scenarios):
        for variant in variants or (None,):
            for point in points:
                overrides = dict(variant.items()) if variant else {}
                label_parts = [overrides.pop("label")] if variant else []
                for key, value in zip(grid, point):
                    overrides[key] = value
                    label_parts.append(_show(value))
                config = copy.deepcopy(data)
                config["scenario"] = copy.deepcopy(scenario)
                label = "/".join(label_parts)
                where = f"cell {label!r}" if label else "the study"
                shown_scenario = scenario.get("name", f"study.scenarios[{s}]") if isinstance(scenario, Mapping) \
                    else f"study.scenarios[{s}]"
                where = f"scenario {shown_scenario!r}, {where}"
                for key, value in overrides.items():
                    _set(config, key, value, where)
                config["optimizer"]["seed"] = 0
                disable = config.get("plugins", {}).get("disable", ()) if isinstance(config.get("plugins"),
                                                                                      Mapping) else ()
                manager_key = tuple(disable) if isinstance(disable, (list, tuple)) else ()
                if plugins is None and manager_key not in managers:
                    try:
                        managers[manager_key] = get_plugin_manager(blocked=manager_key)
                    except CurveplanError as err:
                        raise ConfigError("plugins.disable", f"{err} (in {where})") from None
                try:
                    loaded = load_config(config, plugins=plugins or managers[manager_key])
                    problem_for(loaded)
                except ConfigError as err:
                    raise ConfigError(err.key, f"{err.message} (in {where})") from None
                resolved = copy.deepcopy(loaded.resolved)
                name = loaded.scenario.name
                label = label or loaded.optimizers[0].name
                if (name, label) in seen:
                    raise ConfigError(f"study.scenarios[{s}]" if len(scenarios) > 1 else "study",
                                      f"two cells are named scenario {name!r}, cell {label!r}: give each scenario "
                                      "a unique name and each variant a unique label")
                seen[(name, label)] = s
                cells.append(Cell(scenario=name, label=label, overrides=overrides, config=resolved, loaded=loaded))
    return Study(source=source, seeds=seeds, cells=tuple(cells), table=copy.deepcopy(dict(table)),
                 ratio_target=ratio_target)


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, bool) or not isinstance(value, (int, list)):
        raise ConfigError("study.seeds", f"expected a number of seeds or a list of seeds, got {value!r}")
    if isinstance(value, int):
        if not 1 <= value <= MAX_SEEDS:
            raise ConfigError("study.seeds", f"expected a number of seeds in [1, {MAX_SEEDS}], got {value}")
        return tuple(range(value))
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


def _grid(value: Any) -> dict[str, list[Any]]:
    if not isinstance(value, Mapping):
        raise ConfigError("study.grid", f"expected a table of dotted keys and lists of values, got {value!r}")
    grid: dict[str, list[Any]] = {}
    for key, values in value.items():
        where = f'study.grid."{key}"'
        _check_dotted(key, where)
        if not isinstance(values, list) or not values:
            raise ConfigError(where, f"expected a non-empty list of values, got {values!r}")
        grid[key] = list(values)
    return grid


def _variants(value: Any, grid: Mapping[str, Any]) -> list[dict[str, Any]]:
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
                raise ConfigError(f'{prefix}.{key}', 'write overrides as quoted dotted keys: "path.family" = "bspline"')
            _check_dotted(key, f'{prefix}."{key}"')
            if key in grid:
                raise ConfigError(f'{prefix}."{key}"', "is also a key of [study.grid]; set it in one place")
        out.append(dict(variant))
    return out


def _scenarios(table: Mapping[str, Any], data: Mapping[str, Any]) -> list[Any]:
    if "scenarios" not in table:
        if "scenario" not in data:
            raise ConfigError("scenario", "missing required table (or give [[study.scenarios]])")
        return [data["scenario"]]
    value = table["scenarios"]
    if "scenario" in data:
        raise ConfigError("study.scenarios", "the file has a [scenario] table too; give one or the other")
    if not isinstance(value, list) or not value:
        raise ConfigError("study.scenarios", "expected a non-empty array of tables [[study.scenarios]]")
    for i, entry in enumerate(value):
        if not isinstance(entry, Mapping):
            raise ConfigError(f"study.scenarios[{i}]", f"expected a scenario table, got {entry!r}")
    return list(value)


def _set(config: dict[str, Any], dotted: str, value: Any, where: str) -> None:
    """Set the dotted key in the config dict (creating tables on the way)."""
    parts = dotted.split(".")
    node = config
    for depth, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(".".join(parts[:depth + 1]), f"is not a table, so {dotted!r} cannot be set (in {where})")
        node = child
    node[parts[-1]] = copy.deepcopy(value)


def _show(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)
