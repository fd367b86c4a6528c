"""Plugin: the named scenarios shipped as data, one ``[[scenario]]`` table per scenario in this folder's
``*.toml`` files; files they name (a mesh's ``file``) are taken relative to this folder."""

from __future__ import annotations

import tomllib
from importlib.resources import files

import curveplan
from curveplan import ScenarioEntry


@curveplan.hookimpl
def curveplan_register_scenarios() -> list[ScenarioEntry]:
    entries = []
    folder = files(__name__)
    for resource in sorted(folder.iterdir(), key=lambda r: r.name):
        if not resource.name.endswith(".toml"):
            continue
        for table in tomllib.loads(resource.read_text(encoding="utf-8"))["scenario"]:
            table = dict(table)
            name = table.pop("name")
            entries.append(ScenarioEntry(name=name, table=table, description=table.get("description", ""),
                                         source=f"{__name__}/{resource.name}", base=str(folder)))
    return entries
