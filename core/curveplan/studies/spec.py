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
from typing import Any, Literal

from ..config import Config, load_config, read_toml
from ..errors import ConfigError, CurveplanError
from ..manager import Plugins, get_plugin_manager
from ..maps import expand_queries
from ..output import finite
from ..problem import RouteProblem
from ..run import problem_for, versions
from ..tables import parse_study

__all__ = ["Study", "Cell", "load_study"]


@dataclasses.dataclass(frozen=True)
class Cell:
    """One combination of a study: a scenario, a variant and a grid point, checked like a run config.

    :ivar scenario: the scenario's name.
    :ivar label: the variant's label and the grid point's values joined by ``/`` (the optimizer's name when
        the study has neither).
    :ivar overrides: the dotted keys the variant and the grid point set.
    :ivar config: the resolved run config (one optimizer, seed 0); a run sets the seed.
    :ivar variant: the label of the cell's ``[[study.variants]]`` entry (None without variants).
    """

    scenario: str
    label: str
    overrides: dict[str, Any]
    config: dict[str, Any]
    loaded: Config = dataclasses.field(repr=False, compare=False)
    variant: str | None = None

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
    :ivar targets: the ratios a run counts as reached (``[study] targets``): the fixed-target ECDFs and the
        time to each target.
    :ivar posthoc: the post-hoc test across scenes, ``"all"`` pairs or against ``"control"`` (``[study]
        posthoc``, docs/studies.md "Across scenes").
    :ivar control: the control cell's label (``[study] control``), one of the cells' labels.
    :ivar seconds: the time :func:`load_study` took (it loads every cell and builds its problem).
    """

    source: str
    seeds: tuple[int, ...]
    cells: tuple[Cell, ...]
    table: dict[str, Any]
    targets: tuple[float, ...] = (1.05, 1.01)
    posthoc: Literal["all", "control"] = "all"
    control: str | None = None
    seconds: float = 0.0

    def runs(self) -> list[tuple[Cell, int]]:
        """Every run, cell by cell, seed by seed."""
        return [(cell, seed) for cell in self.cells for seed in self.seeds]

    def to_dict(self) -> dict[str, Any]:
        """study.json: the resolved study, every cell's resolved config and the versions in use (schema 2:
        ``targets`` replaced ``ratio_target``)."""
        return finite({"schema_version": 2, "source": self.source, "seeds": list(self.seeds),
                       "targets": list(self.targets), "study": self.table,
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
        data = read_toml(source)
    try:
        checked = _load_study(data, source, plugins)
    except ConfigError as err:
        raise err.within(source=source) from None
    return dataclasses.replace(checked, seconds=time.perf_counter() - start)


#: The key of each table that names its plugin; that plugin's options are the table's other keys.
_NAMING_KEYS = {"path": "family", "checker": "backend", "optimizer": "name"}


def _variants_hint(err: ConfigError, grid: Mapping[str, Any]) -> str:
    """A hint for a cell's unknown key in a table whose plugin the grid varies (``[path] control_points``
    with ``"path.family" = ["bspline", "bezier"]``): such options go in ``[[study.variants]]``."""
    table = (err.key or "").split(".")[0].split("[")[0]
    naming = f"{table}.{_NAMING_KEYS.get(table, '')}"
    if not err.message.startswith("unknown key") or naming not in grid:
        return ""
    return (f"; the grid varies {naming}, and this key belongs to another {table} plugin: set it in a "
            f"[[study.variants]] table together with the {naming} it belongs to (docs/studies.md)")


def _load_study(data: dict[str, Any], source: str, plugins: Plugins | None) -> Study:
    study_table, base = parse_study(data)
    grid, variants, scenarios, seeds = (study_table.grid, study_table.variants, study_table.scenarios,
                                        study_table.seed_values)
    folder = None if source == "<dict>" else os.path.dirname(os.path.abspath(source))
    scenarios = tuple(expand_queries(scenarios, (plugins or get_plugin_manager()).map_readers, folder))
    points = list(itertools.product(*grid.values())) if grid else [()]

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
                config = copy.deepcopy(base)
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
                        managers[manager_key] = get_plugin_manager(blocked=manager_key, source=source)
                    except CurveplanError as err:
                        raise ConfigError("plugins.disable", f"{err} (in {where})") from None
                try:
                    loaded = load_config(config, plugins=plugins or managers[manager_key])
                    problem_for(loaded)
                except ConfigError as err:
                    raise ConfigError(err.key, f"{err.message} (in {where}){_variants_hint(err, grid)}") from None
                resolved = copy.deepcopy(loaded.resolved)
                name = loaded.scenario.name
                label = label or loaded.optimizers[0].name
                if (name, label) in seen:
                    raise ConfigError(f"study.scenarios[{s}]" if len(scenarios) > 1 else "study",
                                      f"two cells are named scenario {name!r}, cell {label!r}: give each scenario "
                                      "a unique name and each variant a unique label")
                seen[(name, label)] = s
                cells.append(Cell(scenario=name, label=label, overrides=overrides, config=resolved, loaded=loaded,
                                  variant=variant["label"] if variant else None))
    labels = list(dict.fromkeys(cell.label for cell in cells))
    if study_table.control is not None and study_table.control not in labels:
        raise ConfigError("study.control", f"{study_table.control!r} is not a cell's label; the labels: "
                          f"{', '.join(labels)}")
    return Study(source=source, seeds=seeds, cells=tuple(cells), table=copy.deepcopy(dict(data["study"])),
                 targets=study_table.targets, posthoc=study_table.posthoc, control=study_table.control)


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
