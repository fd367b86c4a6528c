"""Plugin: the named scenarios shipped as data, one ``[[scenario]]`` table per scenario in this folder's
``*.toml`` files; files they name (a mesh's ``file``) are taken relative to this folder."""

from __future__ import annotations

import copy
import pathlib
import time
import tomllib
from importlib.resources import files
from importlib.resources.abc import Traversable
from typing import Any

import curveplan
from curveplan import ScenarioEntry
from curveplan.plugin import settled

#: A file's path -> its modification time and size, and its ``[[scenario]]`` tables as parsed.
_parsed: dict[str, tuple[tuple[int, int], list[dict[str, Any]]]] = {}


@curveplan.hookimpl
def curveplan_register_scenarios() -> list[ScenarioEntry]:
    entries = []
    folder = files(__name__)
    for resource in sorted(folder.iterdir(), key=lambda r: r.name):
        if not resource.name.endswith(".toml"):
            continue
        for table in _tables(resource):
            name = table.pop("name")
            entries.append(ScenarioEntry(name=name, table=table, description=table.get("description", ""),
                                         source=f"{__name__}/{resource.name}", base=str(folder)))
    return entries


def _tables(resource: Traversable) -> list[dict[str, Any]]:
    """The ``[[scenario]]`` tables of one file, a fresh copy each call (each plugin manager owns its
    entries), parsed once per process while the file's modification time and size are unchanged: every
    plugin manager built calls this hook, and parsing the files was a fifth of a build."""
    stamp = None
    if isinstance(resource, pathlib.Path):  # a file on disk (not one in a zip)
        status = resource.stat()
        stamp = (status.st_mtime_ns, status.st_size)
        cached = _parsed.get(str(resource))
        if cached is not None and cached[0] == stamp:
            return copy.deepcopy(cached[1])
    started = time.time_ns()
    tables = [dict(table) for table in tomllib.loads(resource.read_text(encoding="utf-8"))["scenario"]]
    if stamp is not None and settled(stamp[0], started):  # not kept if changed just before the read
        _parsed[str(resource)] = (stamp, copy.deepcopy(tables))
    return tables
