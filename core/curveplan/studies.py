"""Studies: many seeds of many configurations, the runs a comparison of methods rests on.

:func:`study` runs a study file (docs/studies.md): a run config's tables plus ``[study]``, expanded into
cells (scenario x variant x grid point), each run for every seed, in this process, in worker processes or on
a Dask cluster; finished runs are kept in ``runs.jsonl`` as they finish, so an interrupted study resumes
where it stopped. :func:`run_seeds` and :func:`summarize` are the minimal helpers for one problem.

Many seeds of one configuration: the runs a comparison of methods rests on, and their summary statistics.

A study builds each problem once and runs only the optimizer per seed (the problem, its compiled obstacles
and cached bases are the same for every seed). Seeds run one after another in this process; a seed is the
unit a later parallel or Dask runner distributes, since each run needs nothing but the configuration and
its seed.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import itertools
import json
import logging
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .config import TABLES, Config, OptimizerSpec, _read_toml, load_config
from .errors import ConfigError, CurveplanError
from .manager import Plugins, get_plugin_manager
from .options import check_value
from .output import dumps, finite
from .problem import RouteProblem
from .result import OptimizeResult
from .run import TIME_FIELDS, loaded_config, problem_for, run_one, run_optimizer

__all__ = ["run_seeds", "SeedSummary", "summarize", "Study", "Cell", "StudyResult", "load_study", "study",
           "add_parallel_arguments", "execute", "success", "summary_rows", "wilson", "RUN_COLUMNS", "SUMMARY_COLUMNS"]

_log = logging.getLogger("curveplan")


def add_parallel_arguments(parser: Any) -> None:
    """Declare ``--jobs N`` and ``--dask ADDRESS`` on an argparse parser: how a command that runs a study
    (``curveplan study``, a plugin's command) spreads its runs; pass them on to :func:`study`."""
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    parser.add_argument("--dask", metavar="ADDRESS", help="run on Dask: 'local' (two single-threaded workers) or a "
                        "scheduler address")


def run_seeds(problem: RouteProblem, spec: OptimizerSpec, seeds: Iterable[int]) -> list[OptimizeResult]:
    """The results of *spec*'s optimizer on *problem*, one run per seed (its budget and options kept)."""
    return [run_optimizer(problem, dataclasses.replace(spec, seed=int(seed)))[0] for seed in seeds]


@dataclasses.dataclass(frozen=True)
class SeedSummary:
    """Best fitness over the seeds of one method, fitness maximized.

    :ivar runs: the number of seeds.
    :ivar success_rate: the share of seeds whose best route is collision-free.
    :ivar best: the largest best fitness over the seeds.
    :ivar median: the median best fitness.
    :ivar q1: the first quartile of the best fitness.
    :ivar q3: the third quartile.
    :ivar median_first_feasible: the median iteration at which a feasible route was first evaluated, over the
        seeds that found one (None if none did).
    """

    runs: int
    success_rate: float
    best: float
    median: float
    q1: float
    q3: float
    median_first_feasible: float | None

    @property
    def iqr(self) -> float:
        """The interquartile range q3 - q1."""
        return self.q3 - self.q1


def summarize(results: list[OptimizeResult]) -> SeedSummary:
    """Statistics of the best fitness of each run (quartiles by numpy's default linear interpolation)."""
    fun = np.array([r.fun for r in results], dtype=float)
    found = [r.first_feasible_iteration for r in results if r.first_feasible_iteration is not None]
    q1, median, q3 = np.percentile(fun, [25, 50, 75])
    return SeedSummary(runs=len(results), success_rate=float(np.mean([r.success for r in results])),
                       best=float(fun.max()), median=float(median), q1=float(q1), q3=float(q3),
                       median_first_feasible=float(np.median(found)) if found else None)


# --------------------------------------------------------------------------------------------------------------
# Study files: a run config's tables plus [study]; every cell (scenario x variant x grid point) x seed is a run.
# --------------------------------------------------------------------------------------------------------------

#: The keys of a study file's ``[study]`` table.
STUDY_KEYS = ("seeds", "grid", "variants", "scenarios", "ratio_target")

#: The most seeds, cells and runs a study may hold (each run is a line of runs.jsonl).
MAX_SEEDS = 100_000
MAX_CELLS = 10_000
MAX_RUNS = 1_000_000

#: runs.csv's columns, in order.
RUN_COLUMNS = ("scenario", "label", "family", "checker", "test", "constraint", "optimizer", "seed", "feasible",
               "verified", "length", "fitness", "lower_bound", "ratio", "clearance", "evaluations",
               "first_feasible_evaluation", *TIME_FIELDS)

#: The fields every record of runs.jsonl has (a record without them, written by an older curveplan, is
#: rerun).
RECORD_FIELDS = frozenset({"key", *RUN_COLUMNS, "evaluation_history", "iteration_history", "fun"})

#: summary.csv's columns, in order.
SUMMARY_COLUMNS = ("scenario", "label", "runs", "successes", "success_rate", "success_low", "success_high",
                   "length_median", "length_iqr", "length_best", "ratio_median", "ratio_iqr", "ratio_best",
                   "first_feasible_median", "seconds_median")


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
        return problem_for(loaded_config(self.config))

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
    """

    source: str
    seeds: tuple[int, ...]
    cells: tuple[Cell, ...]
    table: dict[str, Any]
    ratio_target: float = 1.1

    def runs(self) -> list[tuple[Cell, int]]:
        """Every run, cell by cell, seed by seed."""
        return [(cell, seed) for cell in self.cells for seed in self.seeds]

    def to_dict(self) -> dict[str, Any]:
        """study.json: the resolved study, every cell's resolved config and the versions in use."""
        from .run import versions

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
    if isinstance(study, Mapping):
        source, data = source or "<dict>", copy.deepcopy(dict(study))
    else:
        source = os.fspath(study)
        data = _read_toml(source)
    try:
        return _load_study(data, source, plugins)
    except ConfigError as err:
        raise err.within(source=source) from None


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


# --------------------------------------------------------------------------------------------------------------
# Running one run: in this process or in a worker, from the plain resolved config only.
# --------------------------------------------------------------------------------------------------------------


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """Carry out one run of a study: *task* holds plain data only (``key``, ``label``, ``config``, the resolved
    run config, ``seed``), so it can be sent to another process or machine. Returns the run's record (one
    line of runs.jsonl): :meth:`RunResult.to_dict` with the run's ``key``."""
    start = time.perf_counter()
    config = loaded_config(task["config"])
    spec = dataclasses.replace(config.optimizers[0], seed=int(task["seed"]), label=task["label"])
    result = run_one(config, spec, setup_seconds=time.perf_counter() - start)
    return finite({"key": task["key"], **result.to_dict()})


def success(record: Mapping[str, Any]) -> bool:
    """A run succeeded when its best route is feasible by the configured test and did not fail verification."""
    return bool(record["feasible"]) and record.get("verified") is not False


# --------------------------------------------------------------------------------------------------------------
# The output folder: runs.jsonl grows one fsynced line per finished run; the tables are rewritten at the end.
# --------------------------------------------------------------------------------------------------------------


class _Store:
    """DIR/runs.jsonl, locked for one study at a time; finished runs are appended, flushed and fsynced."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.path = folder / "runs.jsonl"
        self._lock: Any = None
        self._fh: Any = None

    def open(self) -> dict[str, dict[str, Any]]:
        """Lock the folder and read the finished runs, by key (a line cut short by a crash is dropped)."""
        import fcntl

        self.folder.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.folder / ".lock", "w")  # noqa: SIM115 - held until close()
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ConfigError("--out", f"{str(self.folder)!r} is in use by another study") from None
        records: dict[str, dict[str, Any]] = {}
        if self.path.exists():
            raw = self.path.read_bytes()
            end = raw.rfind(b"\n") + 1
            if end < len(raw):  # a line cut short: drop it, so that the next line starts clean
                with open(self.path, "r+b") as fh:
                    fh.truncate(end)
            for line in raw[:end].splitlines():
                try:
                    record = json.loads(line)
                except ValueError:
                    continue
                if isinstance(record, dict) and isinstance(record.get("key"), str):
                    records[record["key"]] = record
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()
        return records

    def append(self, record: Mapping[str, Any]) -> None:
        self._fh.write(dumps(record, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
        if self._lock is not None:
            self._lock.close()


def write_atomic(path: Path, text: str) -> None:
    """Write *text* to *path* through a temporary file beside it and one rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _csv(rows: Iterable[Mapping[str, Any]], columns: Sequence[str]) -> str:
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return buffer.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return str(value)


# --------------------------------------------------------------------------------------------------------------
# Summary statistics per scenario x cell.
# --------------------------------------------------------------------------------------------------------------


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval (95% by default) of a success rate."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def _quartiles(values: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    if not values:
        return None, None, None
    q1, median, q3 = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return float(median), float(q3 - q1), float(min(values))


def summary_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per scenario x cell (in the order of first appearance): runs, success rate with its Wilson 95%
    interval, median, IQR and best (smallest) of length and ratio over the successful runs, the median
    evaluation at which a feasible route first appeared (over the runs that found one) and median seconds."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for record in records:
        groups.setdefault((record["scenario"], record["label"]), []).append(record)
    rows = []
    for (scenario, label), group in groups.items():
        ok = [r for r in group if success(r)]
        low, high = wilson(len(ok), len(group))
        length = _quartiles([r["length"] for r in ok if r["length"] is not None])
        ratio = _quartiles([r["ratio"] for r in ok if r["ratio"] is not None])
        first = [r["first_feasible_evaluation"] for r in group if r["first_feasible_evaluation"] is not None]
        rows.append({"scenario": scenario, "label": label, "runs": len(group), "successes": len(ok),
                     "success_rate": len(ok) / len(group), "success_low": low, "success_high": high,
                     "length_median": length[0], "length_iqr": length[1], "length_best": length[2],
                     "ratio_median": ratio[0], "ratio_iqr": ratio[1], "ratio_best": ratio[2],
                     "first_feasible_median": float(np.median(first)) if first else None,
                     "seconds_median": float(np.median([r["seconds"] for r in group]))})
    return rows


# --------------------------------------------------------------------------------------------------------------
# Running a study.
# --------------------------------------------------------------------------------------------------------------

#: Environment set for worker processes, so that BLAS thread counts cannot change results or oversubscribe.
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """A finished study.

    :ivar study: the checked study.
    :ivar records: every run's record, in the study's order (cells, then seeds).
    :ivar ran: how many runs this call carried out (the others were found finished in the folder).
    :ivar discarded: records found in the folder whose config no longer belongs to the study (dropped).
    :ivar seconds: wall time of this call's runs.
    """

    study: Study
    folder: Path
    records: tuple[dict[str, Any], ...]
    ran: int
    discarded: int
    seconds: float

    def summary(self) -> list[dict[str, Any]]:
        """summary.csv's rows."""
        return summary_rows(self.records)


def study(study: str | os.PathLike[str] | Mapping[str, Any] | Study, out: str | os.PathLike[str], *,
          jobs: int = 1, dask: str | None = None, progress: bool = False, report: bool = True) -> StudyResult:
    """Run a study file into the folder *out*: every run not already finished there, then the tables (and,
    with *report*, tests.csv, report.md and its figures).

    :param jobs: worker processes (1: in this process).
    :param dask: ``"local"`` for a local Dask cluster of two single-threaded workers, or a scheduler's address.
    :param progress: a progress bar with ETA on stderr.
    :raises ConfigError: a mistake in the study (before anything runs) or an unusable *out*.
    """
    checked = study if isinstance(study, Study) else load_study(study)
    if jobs < 1:
        raise ConfigError("--jobs", f"expected at least 1, got {jobs}")
    folder = _folder(out)
    store = _Store(folder)
    found = store.open()
    try:
        plan = [(cell, seed, cell.key(seed)) for cell, seed in checked.runs()]
        keys = {key for _, _, key in plan}
        done = {k: v for k, v in found.items() if k in keys and RECORD_FIELDS <= v.keys()}
        discarded = len(found) - len(done)
        if discarded:
            _log.warning("%d finished run(s) in %s belong to a changed config (or an older curveplan's records); "
                         "they are rerun, not reused",
                         discarded, folder)
        todo = [{"key": key, "label": cell.label, "config": cell.run_config(seed), "seed": seed}
                for cell, seed, key in plan if key not in done]
        write_atomic(folder / "study.json", dumps(checked.to_dict(), indent=2) + "\n")
        start = time.perf_counter()
        with contextlib.ExitStack() as stack:
            # connect first: an unreachable scheduler is one error line, not a progress bar stuck at 0
            client = stack.enter_context(_dask_client(dask)) if dask is not None and todo else None
            bar = None
            if progress and todo:
                from tqdm import tqdm

                bar = stack.enter_context(tqdm(total=len(todo), unit="run", desc="study", file=sys.stderr,
                                               dynamic_ncols=True))

            def finished(record: dict[str, Any]) -> None:
                store.append(record)
                done[record["key"]] = record
                if bar is not None:
                    bar.update(1)

            if client is not None:
                _run_dask(todo, client, finished)
            elif jobs > 1 and len(todo) > 1:
                _run_pool(todo, jobs, finished)
            else:
                for task in todo:
                    finished(execute(task))
        seconds = time.perf_counter() - start
        records = tuple(done[key] for _, _, key in plan)
        write_atomic(store.path, "".join(dumps(r, sort_keys=True) + "\n" for r in records))
    finally:
        store.close()
    result = StudyResult(study=checked, folder=folder, records=records, ran=len(todo), discarded=discarded,
                         seconds=seconds)
    write_atomic(folder / "runs.csv", _csv(records, RUN_COLUMNS))
    write_atomic(folder / "summary.csv", _csv(result.summary(), SUMMARY_COLUMNS))
    if report:
        from .study_report import write_report

        write_report(result)
    return result


def _folder(out: str | os.PathLike[str]) -> Path:
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ConfigError("--out", f"{str(folder)!r} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not (folder / "runs.jsonl").exists() \
            and not (folder / "study.json").exists():
        raise ConfigError("--out", f"{str(folder)!r} holds files that are not a study's; choose another folder")
    return folder


def _worker_start() -> None:
    """A pool worker leaves Ctrl-C to the parent, which stops the pool (and keeps what finished)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_pool(todo: list[dict[str, Any]], jobs: int, finished: Callable[[dict[str, Any]], None]) -> None:
    """Runs in *jobs* spawned worker processes with single-threaded BLAS; records arrive as runs finish."""
    import concurrent.futures as cf
    import multiprocessing

    saved = {k: os.environ.get(k) for k in SINGLE_THREADED}
    os.environ.update(SINGLE_THREADED)  # inherited by the spawned workers before they import numpy
    try:
        pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(todo)), initializer=_worker_start,
                                      mp_context=multiprocessing.get_context("spawn"))
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    try:
        # cells stay together, so that each worker builds few problems
        futures = [pool.submit(execute, task) for task in todo]
        for future in cf.as_completed(futures):
            finished(future.result())
    except BaseException:
        for future in futures if "futures" in locals() else ():
            future.cancel()
        for process in list(getattr(pool, "_processes", {}).values()):  # stop the runs in progress now
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


@contextlib.contextmanager
def _dask_client(address: str) -> Iterator[Any]:
    """A Dask client: ``"local"`` starts a cluster of two single-threaded worker processes, anything else is a
    scheduler's address, connected to within Dask's ``distributed.comm.timeouts.connect`` (30 s unless
    configured, e.g. ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=60s``).

    :raises ConfigError: on ``--dask``, naming the address, when dask is missing, the address is malformed or
        no scheduler answers there in time.
    """
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("--dask", "needs dask[distributed]: pip install \"dask[distributed]\"") from None

    cluster = None
    with dask.config.set({"distributed.nanny.pre-spawn-environ": SINGLE_THREADED}):
        if address == "local":
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                   env=SINGLE_THREADED)
            client = Client(cluster)
        else:
            timeout = dask.config.get("distributed.comm.timeouts.connect")
            try:
                client = Client(address, timeout=timeout)
            except ValueError as err:
                raise ConfigError("--dask", f"{address!r} is not a scheduler address ('local' or like "
                                  f"tcp://host:8786): {err}") from None
            except OSError as err:  # TimeoutError included
                raise ConfigError("--dask", f"no Dask scheduler answered at {address!r} within {timeout} "
                                  f"({err}; the limit is Dask's distributed.comm.timeouts.connect)") from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _run_dask(todo: list[dict[str, Any]], client: Any, finished: Callable[[dict[str, Any]], None]) -> None:
    """Runs on a Dask cluster; workers get plain data and build their own problems."""
    from dask.distributed import as_completed

    futures = [client.submit(execute, task, key=f"curveplan-run-{task['key']}", pure=False) for task in todo]
    for future in as_completed(futures):
        finished(future.result())
