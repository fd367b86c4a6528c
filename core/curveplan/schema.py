"""JSON Schemas (draft 2020-12) of a run config and of a study file, for editors and other tools.

Generated, like tox's ``tox schema``, from what the loader itself checks against: the core tables'
dataclasses (:mod:`curveplan.tables`), every registered plugin's ``Options`` and every obstacle kind's
fields, each key with its type, default and the description written above its field. A table that selects a
plugin (``[path] family`` ...) gets the plugin's keys through ``if``/``then`` on the selecting key, and
``unevaluatedProperties: false`` refuses the keys no branch declares, as the loader does.

A schema checks shapes and names; the loader checks more (ranges, a start inside an obstacle, a population
below an optimizer's minimum), so a file the schema accepts may still be refused, never the other way round.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
import types
import typing
from typing import Any, Literal

from .manager import Plugins, get_plugin_manager
from .options import option_fields
from .robots import ROBOT_KEYS
from .scenario import Scenario
from .tables import CheckerTable, ObjectiveTable, OptimizerTable, PathTable, PluginsTable, StudyTable

__all__ = ["config_schema", "study_schema", "options_schema", "DRAFT"]

#: The JSON Schema dialect of the schemas.
DRAFT = "https://json-schema.org/draft/2020-12/schema"


def config_schema(plugins: Plugins | None = None) -> dict[str, Any]:
    """The JSON Schema of a run config with the contributions of *plugins* (default: every installed one)."""
    plugins = plugins or get_plugin_manager()
    return {
        "$schema": DRAFT,
        "title": "curveplan run config",
        "description": "A route planning run (docs/config.md): a scenario, a path family, a checker, an "
                       "objective and one or more optimizers.",
        "type": "object",
        "properties": {
            "scenario": {"$ref": "#/$defs/scenario"},
            "path": _selecting(PathTable, "family", plugins.path_families),
            "checker": _selecting(CheckerTable, "backend", plugins.checkers),
            "objective": _selecting(ObjectiveTable, "constraint", plugins.constraints),
            "optimizer": _one_or_array({"$ref": "#/$defs/optimizer"}),
            "plugins": {**options_schema(PluginsTable), "additionalProperties": False},
        },
        "required": ["scenario", "optimizer"],
        "additionalProperties": False,
        "$defs": {
            "scenario": _scenario(plugins),
            "obstacle": _selecting(None, "kind", plugins.obstacle_kinds),
            "optimizer": _selecting(OptimizerTable, "name", plugins.optimizers),
        },
    }


def study_schema(plugins: Plugins | None = None) -> dict[str, Any]:
    """The JSON Schema of a study file (docs/studies.md): a run config with one optimizer and no seed, its
    scenario in ``[scenario]`` or in ``[[study.scenarios]]``, plus ``[study]``."""
    schema = config_schema(plugins)
    study = {**options_schema(StudyTable), "additionalProperties": False}
    study["properties"]["variants"]["items"] = {**study["properties"]["variants"]["items"], "required": ["label"],
                                                "properties": {"label": {"type": "string", "minLength": 1}}}
    # a study's scenario may also be a map's queries, one scenario each (curveplan.maps.expand_queries)
    entry = {**schema["$defs"]["scenario"], "properties": {**schema["$defs"]["scenario"]["properties"], "queries": {
        "type": "string", "description": "queries \"start:stop:step\" (or \"N\") of the map's queries, one "
                                         "scenario each (a Moving AI .scen file)"}}}
    entry.update(dependentRequired={"queries": ["map"]},
                 **{"not": {"anyOf": [{"required": ["queries", other]} for other in ("query", "start", "goal")]}})
    schema["$defs"]["study_scenario"] = entry
    study["properties"]["scenarios"]["items"] = {"$ref": "#/$defs/study_scenario"}
    study["properties"]["scenarios"]["minItems"] = 1
    study["properties"]["targets"].update(minItems=1, uniqueItems=True)
    study["properties"]["targets"]["items"]["exclusiveMinimum"] = 1
    optimizer = {"$ref": "#/$defs/optimizer", "not": {"required": ["seed"]}}
    schema.update(title="curveplan study file",
                  description="A study (docs/studies.md): a run config's tables plus [study], which says which "
                              "configurations (cells) to compare and on which seeds.",
                  required=["study", "optimizer"])
    schema["properties"].update(
        study=study,
        optimizer=_one_or_array(optimizer, most=1))
    schema["oneOf"] = [{"required": ["scenario"]},
                       {"properties": {"study": {"required": ["scenarios"]}}, "required": ["study"]}]
    return schema


def options_schema(cls: type) -> dict[str, Any]:
    """The schema of a table read into the dataclass *cls* (an ``Options``, a core table, an obstacle kind):
    an object with a property per field (its type, default and description) and the required fields."""
    docs = dict(_field_docs(cls))
    properties: dict[str, Any] = {}
    required = []
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name, (tp, default) in option_fields(cls).items():
        prop = _type_schema(tp)
        if default is dataclasses.MISSING:
            required.append(name)
        elif default is not None and not callable(default):
            prop["default"] = list(default) if isinstance(default, tuple) else default
        if name in docs:
            prop["description"] = docs[name]
        properties[name] = {**prop, **_range(fields[name])}
    out: dict[str, Any] = {"type": "object", "properties": properties}
    if required:
        out["required"] = required
    doc = _class_doc(cls)
    if doc:
        out["description"] = doc
    return out


def _selecting(table: type | None, key: str, registry: Any) -> dict[str, Any]:
    """A table whose *key* names a plugin of *registry*: its own fields (those of the dataclass *table*, or
    *key* alone) and, for each plugin, ``if key is its name then its options``."""
    schema: dict[str, Any] = options_schema(table) if table is not None else {
        "type": "object", "properties": {key: {}}, "required": [key]}
    names = registry.names()
    schema["properties"][key] = {**schema["properties"][key], "enum": names}
    default = schema["properties"][key].get("default")
    branches = []
    for name in names:
        plugin = registry.get(name)
        condition: dict[str, Any] = {"properties": {key: {"const": name}}}
        if name != default:
            condition["required"] = [key]
        then = options_schema(getattr(plugin, "Options", plugin))  # an obstacle kind is its own options
        then.pop("type")
        description = getattr(plugin, "description", "")
        if description:
            then["description"] = f"{name}: {description}"
        branches.append({"if": condition, "then": then})
    if branches:
        schema["allOf"] = branches
    schema["unevaluatedProperties"] = False
    return schema


def _one_or_array(table: dict[str, Any], most: int | None = None) -> dict[str, Any]:
    """*table* as ``[optimizer]`` or as ``[[optimizer]]``: an array of at least one (and at most *most*)."""
    array: dict[str, Any] = {"items": table, "minItems": 1}
    if most is not None:
        array["maxItems"] = most
    return {"if": {"type": "array"}, "then": array, "else": table}


def _scenario(plugins: Plugins) -> dict[str, Any]:
    """A built-in scenario by name, or an inline one (bounds, start, goal and obstacles)."""
    schema = options_schema(Scenario)
    schema.pop("required")
    schema["properties"]["obstacles"] = {"type": "array", "items": {"$ref": "#/$defs/obstacle"},
                                         "description": schema["properties"]["obstacles"].get("description", "")}
    schema["properties"]["name"]["description"] = ("a built-in scenario's name (`curveplan plugins` lists them), "
                                                   "or an inline scenario's label (default \"inline\")")
    schema["properties"].update({
        "map": {"type": "string", "description": "a map file (relative to the config): its obstacles and bounds"},
        "map_format": {"enum": plugins.map_readers.names(),
                       "description": "the map reader (default: chosen by the file's suffix)"},
        "map_options": {"type": "object", "description": "the map reader's options"},
        "query": {"type": "integer", "minimum": 0, "description": "the start and goal of query N of the map's "
                                                                  "queries (a Moving AI .scen file)"},
        "robot": {"type": "string", "description": "a robot scenario: a registered robot "
                  f"({', '.join(plugins.robots.names()) or 'none'}) or a robot file (a URDF) a robot kind reads; "
                  "its bounds are the joint limits, its start and goal the request's"},
        "srdf": {"type": "string", "description": "the robot file's SRDF (planning groups, disabled collision "
                                                  "pairs), relative to the config"},
        "group": {"type": "string", "description": "the SRDF's planning group (default: its first)"},
        "spherized_urdf": {"type": "string", "description": "the robot's collision spheres as a URDF (default: "
                                                            "the robot file's own sphere elements)"},
        "moveit_scene": {"type": "string", "description": "a MoveIt planning-scene YAML file (MotionBenchMaker's "
                                                          "format), relative to the config"},
        "moveit_request": {"type": "string", "description": "a MoveIt motion-plan-request YAML file: the start "
                                                            "state and the goal's joint constraints"},
        "problem": {"type": "string", "description": "one of the robot's built-in problems (\"box/0001\"), "
                                                     "instead of moveit_scene and moveit_request"},
    })
    schema["properties"].pop("world", None)  # Scenario.world is built from the robot keys, not written
    schema.update({
        "description": "A built-in scenario by its name alone, an inline one (bounds, start, goal and obstacles), "
                       "a map file with a start and goal or a query, or a robot with its problem.",
        "if": {"propertyNames": {"enum": ["name", "description"]}},
        "then": {"required": ["name"], "properties": {"name": {"enum": plugins.scenarios.names()}}},
        "else": {"if": {"required": ["map"]}, "then": {},
                 "else": {"if": {"required": ["robot"]},
                          "then": {"propertyNames": {"enum": ["name", "description", *ROBOT_KEYS]},
                                   "oneOf": [{"required": ["problem"]},
                                             {"required": ["moveit_scene", "moveit_request"]}]},
                          "else": {"required": ["bounds", "start", "goal"]}}},
        "additionalProperties": False,
    })
    return schema


def _range(field: dataclasses.Field[Any]) -> dict[str, Any]:
    """The JSON Schema bounds of a field declared with :func:`~curveplan.options.ranged` ({} for others)."""
    span = field.metadata.get("range")
    out: dict[str, Any] = {}
    if span is not None and span.low is not None:
        out["exclusiveMinimum" if span.low_open else "minimum"] = span.low
    if span is not None and span.high is not None:
        out["exclusiveMaximum" if span.high_open else "maximum"] = span.high
    return out


def _type_schema(tp: Any) -> dict[str, Any]:
    """The schema of a value of the annotation *tp* (the types :mod:`curveplan.options` supports, plus
    ``dict[str, X]`` and ``Any``). None is left out: TOML has no null, and an unset key means None."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        members = [_type_schema(a) for a in args if a is not type(None)]
        return members[0] if len(members) == 1 else {"anyOf": members}
    if origin is Literal:
        return {"enum": list(args)}
    if origin is tuple:
        return {"type": "array", "items": _type_schema(args[0])}
    if origin is dict:
        return {"type": "object", "additionalProperties": _type_schema(args[1])}
    simple = {bool: "boolean", int: "integer", float: "number", str: "string"}
    if tp in simple:
        return {"type": simple[tp]}
    return {}  # Any, or a type only Python code can give (an obstacle record)


def _class_doc(cls: type) -> str:
    """The first paragraph of *cls*'s own docstring ("" for none, or for the signature dataclass writes)."""
    doc = cls.__dict__.get("__doc__") or ""
    if not doc or doc.startswith(f"{cls.__name__}("):
        return ""
    return " ".join(inspect.cleandoc(doc).split("\n\n")[0].split())


@functools.cache
def _field_docs(cls: type) -> dict[str, str]:
    """The description of each documented field of *cls*: the ``#:`` comment lines above it in the source,
    or its ``:param name:`` / ``:ivar name:`` in the class docstring. Read once per class (a class's source
    does not change while it exists, and ``inspect.getsource`` parses its whole module for it: some 5-20 ms,
    and a schema asks for some 35 classes); the caller gets a copy."""
    docs: dict[str, str] = {}
    doc = inspect.cleandoc(cls.__dict__.get("__doc__") or "")
    for match in re.finditer(r"^:(?:param|ivar) (\w+): (.*?)(?=^:|\Z)", doc, re.S | re.M):
        docs[match[1]] = " ".join(match[2].split())
    try:
        lines = inspect.getsource(cls).splitlines()
    except (OSError, TypeError):  # pragma: no cover - a class without source (built in a REPL)
        return docs
    comment: list[str] = []
    for line in lines:
        text = line.strip()
        if text.startswith("#:"):
            comment.append(text[2:].strip())
            continue
        field = re.match(r"(\w+)\s*:", text)
        if field and comment:
            docs[field[1]] = " ".join(comment)
        comment = []
    return docs
