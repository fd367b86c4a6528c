"""A study's runs as OMPL benchmark logs, which OMPL's ``ompl_benchmark_statistics.py`` turns into the SQLite
database that Planner Arena (plannerarena.org) opens.

The log format is OMPL's (doc/markdown/benchmark.md, "The benchmark logfile format"): a preamble naming the
experiment, then per planner its common properties, the names and types of the per-run properties, one line
of values per run and, optionally, progress data per run. One log is one experiment, so a study becomes one
log per scenario, its planners the study's cells (their labels), each with one run per seed.

What each run records, as the columns of the database's ``runs`` table (names as the script makes them):

- ``time`` (REAL): the run's seconds (``seconds``; the whole run's, as curveplan reports it);
- ``solved`` (BOOLEAN): the run succeeded: its best route is feasible and did not fail verification;
- ``correct_solution`` (BOOLEAN): the route passed the independent verification (empty when not verified);
- ``solution_length`` (REAL), ``solution_clearance`` (REAL): of the best route, when it is feasible;
- ``ratio`` (REAL): its length over the exact shortest path's (``lower_bound``);
- ``feasible`` (BOOLEAN), ``evaluations`` (INTEGER), ``iterations`` (INTEGER), ``first_feasible_evaluation``
  (INTEGER), ``seed`` (INTEGER).

Progress (the ``progress`` table, Planner Arena's convergence plots): the run's ``evaluation_history`` (best fitness and
ratio by evaluations) as ``time`` (REAL), ``evaluations`` (INTEGER), ``best_cost`` (REAL, the best feasible
length so far) and ``ratio`` (REAL); ``time`` is the history's seconds since the run started (a record of
schema 2, whose rows hold no clock, gets the run's seconds times the share of its evaluations done: an
estimate that assumes evaluations cost the same).

The experiment's ``lower_bound`` (REAL) is an experiment property; its seed is 0 (each run's is in ``seed``),
its time limit the longest run's seconds unless given, its memory limit 0 (not measured).
"""

from __future__ import annotations

import datetime
import importlib.metadata
import math
import os
import platform
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["benchmark_logs", "write_benchmark_logs", "RUN_PROPERTIES", "PROGRESS_PROPERTIES"]

#: The per-run properties: (OMPL property name and type, the record's field or a function of the record).
RUN_PROPERTIES: tuple[tuple[str, str], ...] = (
    ("time REAL", "seconds"),
    ("solved BOOLEAN", "solved"),
    ("correct solution BOOLEAN", "verified"),
    ("solution length REAL", "solution length"),
    ("solution clearance REAL", "solution clearance"),
    ("ratio REAL", "ratio"),
    ("feasible BOOLEAN", "feasible"),
    ("evaluations INTEGER", "evaluations"),
    ("iterations INTEGER", "iterations"),
    ("first feasible evaluation INTEGER", "first_feasible_evaluation"),
    ("seed INTEGER", "seed"),
)

#: The progress properties, each sample one entry of a record's ``evaluation_history``.
PROGRESS_PROPERTIES = ("time REAL", "evaluations INTEGER", "best cost REAL", "ratio REAL")

#: The record fields a planner's common properties (its settings in Planner Arena) are made of.
_SETTINGS = ("family", "checker", "test", "constraint", "optimizer")


def _value(value: Any) -> str:
    """One datum of a log line: booleans as 1 / 0, numbers as Python writes them, None and non-finite
    numbers empty (the script stores them as NULL)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def _run_values(record: Mapping[str, Any]) -> list[Any]:
    feasible = bool(record.get("feasible"))
    solved = feasible and record.get("verified") is not False  # as curveplan.studies.success
    derived = {"solved": solved,
               "solution length": record.get("length") if feasible else None,
               "solution clearance": record.get("clearance") if feasible else None}
    return [derived[field] if field in derived else record.get(field) for _, field in RUN_PROPERTIES]


def _progress(record: Mapping[str, Any]) -> str:
    """One run's progress line: ``t,evaluations,cost,ratio,;`` per history entry."""
    total = record.get("evaluations") or 0
    seconds = record.get("seconds") or 0.0
    bound = record.get("lower_bound")
    samples = []
    for row in record.get("evaluation_history") or ():
        nfev, ratio = row[0], row[2]
        t = row[3] if len(row) > 3 else seconds * nfev / total if total else 0.0
        cost = ratio * bound if ratio is not None and bound is not None else None
        samples.append(",".join(_value(v) for v in (float(t), int(nfev), cost, ratio)) + ",")
    return "".join(s + ";" for s in samples)


def _version() -> str:
    """curveplan's installed version (as ``curveplan.__version__``, read here without importing the package's
    face from below it)."""
    try:
        return importlib.metadata.version("curveplan")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a source tree never installed
        return "0+unknown"


def _token(text: str) -> str:
    """*text* as one whitespace-free token (the script reads the experiment's and host's names as the last
    token of their lines)."""
    return "_".join(str(text).split()) or "unnamed"


def benchmark_logs(records: Iterable[Mapping[str, Any]], *, host: str | None = None, date: str | None = None,
                   time_limit: float | None = None, progress: bool = True) -> dict[str, str]:
    """OMPL benchmark logs of a study's run records (the rows of its runs.jsonl, as
    :func:`curveplan.studies.execute` writes them): one log per scenario, ``{scenario: text}``, in the order
    the scenarios first appear; within a log one planner per label, in the order the labels first appear.

    :param host: the ``Running on`` host (default: this machine's name).
    :param date: the ``Starting at`` date (default: now, UTC, ISO 8601).
    :param time_limit: the experiment's seconds per run (default: the longest run's seconds).
    :param progress: write each run's history as progress data.
    """
    by_scenario: dict[str, dict[str, list[Mapping[str, Any]]]] = {}
    for record in records:
        by_scenario.setdefault(str(record["scenario"]), {}).setdefault(str(record["label"]), []).append(record)
    host = _token(host or platform.node())
    date = date or datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    logs = {}
    for scenario, planners in by_scenario.items():
        runs = [r for rows in planners.values() for r in rows]
        seconds = [float(r.get("seconds") or 0.0) for r in runs]
        bounds = {float(b) for b in (r.get("lower_bound") for r in runs) if b is not None}
        lines = [f"curveplan version {_version()}", f"Experiment {_token(scenario)}"]
        if len(bounds) == 1:
            lines += ["1 experiment properties", f"lower_bound REAL = {_value(bounds.pop())}"]
        lines += [f"Running on {host}", f"Starting at {date}", "<<<|",
                  f"curveplan study: scenario {scenario}, {len(planners)} cells, {len(runs)} runs", "|>>>",
                  "0 is the random seed", f"{_value(float(time_limit if time_limit is not None else max(seconds)))}"
                  " seconds per run", "0 MB per run"]
        counts = {len(rows) for rows in planners.values()}
        if len(counts) == 1:
            lines.append(f"{counts.pop()} runs per planner")
        lines += [f"{_value(float(sum(seconds)))} seconds spent to collect the data", f"{len(planners)} planners"]
        for label, rows in planners.items():
            settings = [(key, rows[0].get(key)) for key in _SETTINGS if rows[0].get(key) is not None]
            lines += [label, f"{len(settings)} common properties", *(f"{k} = {v}" for k, v in settings),
                      f"{len(RUN_PROPERTIES)} properties for each run", *(name for name, _ in RUN_PROPERTIES),
                      f"{len(rows)} runs", *("".join(_value(v) + "; " for v in _run_values(r)) for r in rows)]
            if progress:
                lines += [f"{len(PROGRESS_PROPERTIES)} progress properties for each run", *PROGRESS_PROPERTIES,
                          f"{len(rows)} runs", *(_progress(r) for r in rows)]
            lines.append(".")
        logs[scenario] = "\n".join(lines) + "\n"
    return logs


def write_benchmark_logs(records: Iterable[Mapping[str, Any]], folder: str | os.PathLike[str],
                         **options: Any) -> list[Path]:
    """Write :func:`benchmark_logs` into *folder* (created if missing), one ``<scenario>.log`` per scenario
    (``/`` in a scenario's name becomes ``_``); the paths written. Then
    ``ompl_benchmark_statistics.py FOLDER/*.log -d study.db`` makes Planner Arena's database."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for scenario, text in benchmark_logs(records, **options).items():
        path = out / f"{_token(scenario).replace('/', '_')}.log"
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
