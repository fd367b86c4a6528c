"""The CPU time of each test, on request: ``CURVEPLAN_TEST_CPU=PREFIX python -m pytest``.

Each process (each xdist worker, or the one process under ``-n 0``) writes ``PREFIX.<worker>.json``: every
test's node id and the CPU seconds it took (user and system, its own and those of the subprocesses it waited
for: a CLI run in a subprocess counts), and the process's total (collection and imports included). The
process that reports then prints the total and the costliest files and tests. CPU time, not wall time,
because two workers share two cores with whatever else runs; it is what decides the suite's wall time on two
workers (about the larger worker's total). docs/performance.md, "The test suite", has the figures.
"""

from __future__ import annotations

import collections
import glob
import json
import os
import resource
from typing import Any

import pytest

#: Where the figures go (the prefix of the files), or None: nothing is recorded.
PREFIX = os.environ.get("CURVEPLAN_TEST_CPU")

#: How many files and tests the summary names.
TOP = 15

_rows: list[tuple[str, float]] = []


def cpu_seconds() -> float:
    """The user and system CPU time of this process and of its children it waited for."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Any:
    if PREFIX is None:
        return (yield)
    start = cpu_seconds()  # setup, call and teardown: a module fixture counts in its first test
    try:
        return (yield)
    finally:
        _rows.append((item.nodeid, cpu_seconds() - start))


def pytest_sessionfinish(session: pytest.Session) -> None:
    if PREFIX is not None and (_rows or hasattr(session.config, "workerinput")):
        worker = getattr(session.config, "workerinput", {}).get("workerid", "main")
        with open(f"{PREFIX}.{worker}.json", "w") as fh:
            json.dump({"rows": _rows, "total": cpu_seconds()}, fh)


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if PREFIX is None or hasattr(terminalreporter.config, "workerinput"):
        return
    rows: list[tuple[str, float]] = []
    totals: dict[str, float] = {}
    for path in sorted(glob.glob(f"{glob.escape(PREFIX)}.*.json")):
        data = json.loads(open(path).read())
        rows += [tuple(row) for row in data["rows"]]
        totals[path.rsplit(".", 2)[-2]] = data["total"]
    by_file: collections.Counter[str] = collections.Counter()
    counts: collections.Counter[str] = collections.Counter()
    for nodeid, seconds in rows:
        by_file[nodeid.split("::")[0]] += seconds
        counts[nodeid.split("::")[0]] += 1
    write = terminalreporter.write_line
    processes = ", ".join(f"{name} {seconds:.1f}" for name, seconds in totals.items())
    write(f"CPU seconds: {sum(s for _, s in rows):.1f} in {len(rows)} tests; by process (with collection): "
          f"{processes}")
    for name, seconds in by_file.most_common(TOP):
        write(f"{seconds:8.1f} {counts[name]:5d} {name}")
    for nodeid, seconds in sorted(rows, key=lambda row: -row[1])[:TOP]:
        write(f"{seconds:8.1f} {nodeid}")
