"""The config tables (curveplan.tables) and the JSON Schema `curveplan schema` prints: every example validates,
the schema refuses what the loader refuses, the study table's checks give load_study's messages, and the
loader's range checks, numpy values and --seed."""

from __future__ import annotations

import copy
import json
import sys
import tomllib
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest

import curveplan
from curveplan.cli import main
from curveplan.errors import ConfigError, InapplicableError
from curveplan.options import require_range
from curveplan.schema import config_schema, options_schema, study_schema
from curveplan.tables import OptimizerTable, PathTable, StudyTable, parse_study

#: This module on one worker (xdist group): its module fixture, the schemas' validators, is computed once.
pytestmark = pytest.mark.xdist_group("schema")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ACME = EXAMPLES / "acme-plugin"
FIVE = tomllib.loads((EXAMPLES / "five-obstacles.toml").read_text())


@pytest.fixture(scope="module")
def validators() -> dict[str, jsonschema.Draft202012Validator]:
    plugins = curveplan.get_plugin_manager()
    out = {}
    for name, schema in (("config", config_schema(plugins)), ("study", study_schema(plugins))):
        jsonschema.Draft202012Validator.check_schema(schema)
        out[name] = jsonschema.Draft202012Validator(schema)
    return out


def errors(validator: jsonschema.Draft202012Validator, data: Any) -> list[str]:
    return [e.message for e in validator.iter_errors(data)]


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_every_example_validates(validators, path) -> None:
    data = tomllib.loads(path.read_text())
    kind = "study" if "study" in data else "config"
    assert errors(validators[kind], data) == []
    # the other schema refuses it: a study file is no run config, and a run config lacks [study]
    assert errors(validators["config" if kind == "study" else "study"], data)


def test_the_acme_example_validates_with_the_acme_plugin(monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(ACME / "src"))
    import acme_curveplan.plugin

    try:
        plugins = curveplan.get_plugin_manager(autoload=False, extra=[acme_curveplan.plugin])
        data = tomllib.loads((ACME / "acme.toml").read_text())
        curveplan.load_config(data, plugins=plugins)  # the loader takes it, and so does the schema
        schema = config_schema(plugins)
        assert errors(jsonschema.Draft202012Validator(schema), data) == []
        assert errors(jsonschema.Draft202012Validator(config_schema()), data)  # without the plugin: no "sine"
        bad = copy.deepcopy(data)
        bad["path"]["harmonics"] = "three"
        assert errors(jsonschema.Draft202012Validator(schema), bad)
    finally:
        for name in [n for n in sys.modules if n.startswith("acme_curveplan")]:
            sys.modules.pop(name)  # as test_plugins does: the next import finds the installed package, if any


def _set(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    """A copy of *data* with the dotted key (``optimizer[0].bits``) set, or removed for value None."""
    out = copy.deepcopy(data)
    node: Any = out
    parts = dotted.replace("[", ".").replace("]", "").split(".")
    for part in parts[:-1]:
        node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
    if value is None:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return out


@pytest.mark.parametrize(("key", "value", "message"), [
    ("path.family", "nurbs", "path.family: unknown path family 'nurbs'"),
    ("path.samples", "many", "path.samples: expected an integer, got 'many'"),
    ("path.samples", 2, "path.samples: expected an integer in [3, 100000], got 2"),  # the ranges too
    ("optimizer[0].iterations", 0, "optimizer[0].iterations: expected an integer in [1, 1000000], got 0"),
    ("optimizer[0].init_share", 0.0, "optimizer[0].init_share: expected a number in (0, 1], got 0.0"),
    ("objective.clearance", -0.5, "objective.clearance: expected a number >= 0, got -0.5"),
    ("objective.max_curvature", 0.0, "objective.max_curvature: expected a number > 0, got 0.0"),
    ("path.control_points", 5, "path.control_points: unknown key"),  # a B-spline's key under bezier
    ("checker.test", "sometimes", "checker.test: expected one of 'continuous', 'samples'"),
    ("objective.constraint", 3, "objective.constraint: expected a string"),
    ("optimizer[0].crossover", "three", "optimizer[0].crossover: expected one of 'single', 'two'"),
    ("optimizer[1].bits", 10, "optimizer[1].bits: unknown key"),  # a GA key under gwo
    ("optimizer[0].name", None, "optimizer[0].name: missing required key"),
    ("optimizer[0].init", "warm", "optimizer[0].init: expected one of 'random', 'shortest-path'"),
    ("optimizer[0].polish", 1, "optimizer[0].polish: expected true or false"),
    ("plugins.enable", ["x"], "plugins.enable: unknown key; valid keys here: disable"),
    ("scenario.name", "nowhere", "scenario.name: unknown scenario 'nowhere'"),
    ("extra.key", 1, "extra: unknown table"),
])
def test_the_schema_refuses_what_the_loader_refuses(validators, key, value, message) -> None:
    data = _set(FIVE, key, value)
    with pytest.raises(ConfigError) as caught:
        curveplan.load_config(data)
    assert message in str(caught.value)
    assert errors(validators["config"], data)


def test_the_ranges_ends_are_the_loaders(validators) -> None:
    """The schema's bounds come from the same declaration (options.ranged) the loader checks."""
    for key, value in (("path.samples", 3), ("path.samples", 100_000), ("optimizer[0].init_share", 1.0),
                       ("objective.max_curvature", 1e-9), ("optimizer[0].seed", 0)):
        data = _set(FIVE, key, value)
        curveplan.load_config(data)
        assert errors(validators["config"], data) == [], key
    samples = config_schema()["properties"]["path"]["properties"]["samples"]
    assert (samples["minimum"], samples["maximum"]) == (3, 100_000)
    init_share = config_schema()["$defs"]["optimizer"]["properties"]["init_share"]
    assert (init_share["exclusiveMinimum"], init_share["maximum"]) == (0, 1) and "minimum" not in init_share


def test_an_inline_scenario_is_checked_by_kind(validators) -> None:
    inline = {"bounds": [0, 10, 0, 10], "start": [1, 1], "goal": [9, 9],
              "obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1}]}
    assert errors(validators["config"], {**FIVE, "scenario": inline}) == []
    for obstacle in ({"kind": "circle", "center": [5, 5]}, {"kind": "circle", "center": [5, 5], "radius": 1,
                                                             "vertices": [[0, 0]]}, {"kind": "oval"}):
        data = {**FIVE, "scenario": {**inline, "obstacles": [obstacle]}}
        assert errors(validators["config"], data), obstacle
        with pytest.raises(ConfigError, match=r"scenario\.obstacles\[0\]"):
            curveplan.load_config(data)
    for scenario in ({k: v for k, v in inline.items() if k != "start"}, {"description": "no name"}):
        assert errors(validators["config"], {**FIVE, "scenario": scenario})
        with pytest.raises(ConfigError, match="scenario"):
            curveplan.load_config({**FIVE, "scenario": scenario})


def test_a_study_schema_wants_one_optimizer_without_a_seed(validators) -> None:
    study = tomllib.loads((EXAMPLES / "study-families.toml").read_text())
    for bad in (_set(study, "optimizer.seed", 3), {**study, "optimizer": [study["optimizer"]] * 2},
                _set(study, "study.ratio", 1.2), _set(study, "study.variants", [{"path.family": "bspline"}])):
        assert errors(validators["study"], bad)
        with pytest.raises(ConfigError):
            curveplan.load_study(bad)


def test_every_plugin_and_field_is_in_the_schema() -> None:
    plugins = curveplan.get_plugin_manager()
    schema = config_schema(plugins)
    for table, key, registry in (("path", "family", plugins.path_families), ("checker", "backend", plugins.checkers),
                                 ("objective", "constraint", plugins.constraints)):
        node = schema["properties"][table]
        assert node["properties"][key]["enum"] == registry.names()
        branches = {b["if"]["properties"][key]["const"]: b["then"] for b in node["allOf"]}
        assert set(branches) == set(registry.names())
        for name, then in branches.items():
            assert set(then["properties"]) == {f.name for f in _fields(registry.get(name).Options)}
    optimizer = schema["$defs"]["optimizer"]
    assert set(optimizer["properties"]) == {f.name for f in _fields(OptimizerTable)}
    assert optimizer["required"] == ["name"]
    kinds = {b["if"]["properties"]["kind"]["const"] for b in schema["$defs"]["obstacle"]["allOf"]}
    assert kinds == set(plugins.obstacle_kinds.names())


def _fields(cls: type) -> list[Any]:
    import dataclasses

    return list(dataclasses.fields(cls))


def test_descriptions_and_defaults_come_from_the_fields() -> None:
    schema = options_schema(PathTable)
    assert schema["properties"]["samples"]["default"] == 700
    assert schema["properties"]["samples"]["description"].startswith("the number n of curve points checked")
    assert schema["properties"]["family"] == {"type": "string", "default": "bezier",
                                              "description": "the path family (``curveplan plugins`` lists them)."}
    scenario = config_schema()["$defs"]["scenario"]["properties"]
    assert scenario["goal"]["description"] == "the route's last point."  # from Scenario's :param goal:
    study = options_schema(StudyTable)["properties"]
    assert study["seeds"]["anyOf"] == [{"type": "integer"}, {"type": "array", "items": {"type": "integer"}}]


def test_the_command_prints_the_schemas(capsys) -> None:
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == config_schema()
    assert main(["schema", "--study"]) == 0
    assert json.loads(capsys.readouterr().out) == study_schema()


# --- the tables' checks -----------------------------------------------------------------------------------------

@pytest.mark.parametrize(("args", "kwargs", "message"), [
    ((0, "bits", 1, 52), {}, "bits: expected an integer in [1, 52], got 0"),
    ((0.0, "x", 0), {"low_open": True}, "x: expected a number > 0, got 0.0"),
    ((2.0, "rate", 0, 1), {}, "rate: expected a number in [0, 1], got 2.0"),
    ((2.0, "F", 0, 2), {"high_open": True}, "F: expected a number in [0, 2), got 2.0"),
    ((7, "n", None, 5), {}, "n: expected an integer <= 5, got 7"),
    ((0, "seeds", 1, 9), {"what": "a number of seeds"}, "seeds: expected a number of seeds in [1, 9], got 0"),
])
def test_require_range_messages(args, kwargs, message) -> None:
    with pytest.raises(ConfigError) as caught:
        require_range(*args, **kwargs)
    assert str(caught.value) == message
    value, key, *bounds = args
    require_range(bounds[0] if bounds[0] is not None else bounds[1], key, *bounds)  # an end itself is inside
    require_range(None, key, *bounds)


@pytest.mark.parametrize(("change", "message"), [
    ({"samples": 2}, "path.samples: expected an integer in [3, 100000], got 2"),
    ({"samples": 100_001}, "path.samples: expected an integer in [3, 100000], got 100001"),
])
def test_the_path_table_checks_its_range(change, message) -> None:
    with pytest.raises(ConfigError) as caught:
        curveplan.load_config({**FIVE, "path": {**FIVE["path"], **change}})
    assert str(caught.value) == f"<dict>: {message}"


@pytest.mark.parametrize(("change", "message"), [
    ({"iterations": 0}, "optimizer[0].iterations: expected an integer in [1, 1000000], got 0"),
    ({"population": 2_000_000}, "optimizer[0].population: expected an integer <= 1000000, got 2000000"),
    ({"population": 1}, "optimizer[0].population: optimizer 'ga' needs a population of at least 2, got 1"),
    ({"seed": -1}, "optimizer[0].seed: expected an integer >= 0, got -1"),
    ({"seed": 1.0}, "optimizer[0].seed: expected an integer or nothing, got 1.0"),
    ({"evaluations": 5}, "optimizer[0].evaluations: expected at least one population's worth of evaluations"),
    ({"init_share": 0.0}, "optimizer[0].init_share: expected a number in (0, 1], got 0.0"),
    ({"label": " "}, "optimizer[0].label: expected a non-empty label"),
])
def test_the_optimizer_table_checks_itself(change, message) -> None:
    data = copy.deepcopy(FIVE)
    data["optimizer"][0].update(change)
    with pytest.raises(ConfigError, match=r"^<dict>: " + message.replace("[", r"\[").replace("(", r"\(")):
        curveplan.load_config(data)


def test_numpy_values_count_as_the_numbers_they_hold() -> None:
    data = copy.deepcopy(FIVE)
    data["optimizer"][0].update(seed=np.int64(3), population=np.int32(12), mutation_rate=np.float64(0.25),
                                polish=np.bool_(True))
    data["scenario"] = {"bounds": np.array([0.0, 10.0, 0.0, 10.0]), "start": np.array([1, 1]), "goal": [9.0, 9.0],
                        "obstacles": [{"kind": "polygon", "vertices": np.array([[4.0, 4.0], [6.0, 4.0], [5.0, 6.0]])}]}
    config = curveplan.load_config(data, seed=np.uint8(7))
    ga = config.optimizers[0]
    assert (ga.seed, ga.budget.population, ga.options.mutation_rate, ga.polish) == (7, 12, 0.25, True)
    assert type(ga.seed) is int and config.scenario.start == (1.0, 1.0)
    assert config.scenario.obstacles[0].vertices == ((4.0, 4.0), (6.0, 4.0), (5.0, 6.0))
    json.dumps(config.resolved)  # plain data, numpy gone
    with pytest.raises(ConfigError, match=r"optimizer\[0\]\.seed: expected an integer or nothing, got 1\.5"):
        curveplan.load_config(_set(FIVE, "optimizer[0].seed", np.float64(1.5)))


@pytest.mark.parametrize(("seed", "message"), [(-1, "--seed: expected an integer >= 0, got -1"),
                                               (1.5, "--seed: expected an integer, got 1.5")])
def test_a_bad_seed_argument_names_the_flag(seed, message) -> None:
    with pytest.raises(ConfigError) as caught:
        curveplan.load_config(FIVE, seed=seed)
    assert str(caught.value) == message


def test_seed_minus_one_on_the_command_line_names_the_flag(capsys) -> None:
    assert main(["run", str(EXAMPLES / "five-obstacles.toml"), "--seed", "-1"]) == 2
    assert capsys.readouterr().err == "curveplan: error: --seed: expected an integer >= 0, got -1\n"


def test_the_dims_message_is_the_familys_own() -> None:
    city = curveplan.load_config({"scenario": {"name": "demo/city"}, "optimizer": {"name": "ga"}})
    polynomial = curveplan.get_plugin_manager().path_families.get("polynomial")
    with pytest.raises(InapplicableError) as direct:
        polynomial(city.scenario, polynomial.Options())
    with pytest.raises(ConfigError) as loaded:
        curveplan.load_config({"scenario": {"name": "demo/city"}, "path": {"family": "polynomial"},
                               "optimizer": {"name": "ga"}})
    assert str(loaded.value) == f"<dict>: path.family: {direct.value}"
    assert "handles 2-D scenarios only; this one is 3-D" in str(direct.value)


def test_the_resolved_config_loads_to_itself() -> None:
    config = curveplan.load_config(EXAMPLES / "bspline.toml", seed=4)
    again = curveplan.load_config(config.resolved)
    assert again.resolved == config.resolved
    assert config.resolved["optimizer"][0]["evaluations"] == config.optimizers[0].budget.evaluations


# --- [study] ----------------------------------------------------------------------------------------------------

STUDY = {"scenario": {"name": "demo/slalom"}, "path": {"samples": 100},
         "optimizer": {"name": "ga", "population": 10, "iterations": 2},
         "study": {"seeds": 2, "grid": {"optimizer.name": ["ga", "gwo"]},
                   "variants": [{"label": "b", "path.family": "bezier"}, {"label": "s", "path.family": "bspline"}]}}


def test_parse_study_reads_the_table() -> None:
    table, base = parse_study(STUDY)
    assert table.seed_values == (0, 1) and table.grid == {"optimizer.name": ("ga", "gwo")}
    assert table.scenarios == (STUDY["scenario"],) and table.cell_count == 4 and table.targets == (1.05, 1.01)
    assert base == {k: v for k, v in STUDY.items() if k != "study"} and "study" in STUDY
    listed, _ = parse_study({**_without(STUDY, "scenario"), "optimizer": [STUDY["optimizer"]],
                             "study": {"seeds": [5, 3], "scenarios": [STUDY["scenario"]] * 2}})
    assert listed.seed_values == (5, 3) and len(listed.scenarios) == 2


def _without(data: dict[str, Any], key: str) -> dict[str, Any]:
    return {k: v for k, v in data.items() if k != key}


@pytest.mark.parametrize(("data", "message"), [
    (_without(STUDY, "study"),
     'study: missing required table: a study file is a run config plus a [study] table (docs/studies.md)'),
    ({**STUDY, "study": 3},
     'study: expected a table, got 3'),
    (_set(STUDY, "study.repeats", 3),
     'study.repeats: unknown key; valid keys here: seeds, grid, variants, scenarios, targets, posthoc, '
     'control'),
    ({**STUDY, "runs": {}},
     'runs: unknown table; valid tables: study, scenario, path, checker, optimizer, objective, plugins'),
    (_set(STUDY, "study.seeds", 0),
     'study.seeds: expected a number of seeds in [1, 100000], got 0'),
    (_set(STUDY, "study.seeds", True),
     'study.seeds: expected a number of seeds or a list of seeds, got True'),
    (_set(STUDY, "study.seeds", [1, 1]),
     'study.seeds: a seed appears twice'),
    (_set(STUDY, "study.seeds", []),
     'study.seeds: expected a list of 1 to 100000 seeds, got 0'),
    (_set(STUDY, "study.seeds", [1, -2]),
     'study.seeds[1]: expected an integer >= 0, got -2'),
    (_set(STUDY, "study.seeds", 200_000),
     'study.seeds: expected a number of seeds in [1, 100000], got 200000'),
    (_set(STUDY, "study.targets", [1.1, 1.0]),
     'study.targets[1]: expected a number > 1, got 1.0'),
    (_set(STUDY, "study.targets", [1.1, "high"]),
     "study.targets[1]: expected a number, got 'high'"),
    (_set(STUDY, "study.targets", 1.05),
     'study.targets: expected an array of numbers, got 1.05'),
    (_set(STUDY, "study.targets", []),
     'study.targets: expected at least one target ratio'),
    (_set(STUDY, "study.targets", [1.05, 1.05]),
     'study.targets: a target appears twice in [1.05, 1.05]'),
    ({**STUDY, "optimizer": [STUDY["optimizer"]] * 2},
     'optimizer: a study file has a single [optimizer] table; vary the optimizer with [study.grid] '
     '("optimizer.name" = [...]) or [[study.variants]]'),
    (_without(STUDY, "optimizer"),
     'optimizer: missing required table'),
    ({**STUDY, "optimizer": "ga"},
     "optimizer: expected a table, got 'ga'"),
    (_set(STUDY, "optimizer.seed", 1),
     'optimizer.seed: a study sets the seed of every run from [study] seeds; remove it'),
    (_set(STUDY, "study.grid", [1]),
     'study.grid: expected a table of dotted keys and lists of values, got [1]'),
    (_set(STUDY, "study.grid", {"name": ["ga"]}),
     'study.grid."name": expected a dotted config key such as "optimizer.name", got \'name\''),
    (_set(STUDY, "study.grid", {"scenario.name": ["x"]}),
     'study.grid."scenario.name": \'scenario.name\': the first part must name a table of the config (path, '
     'checker, optimizer, objective, plugins); vary scenarios with [[study.scenarios]]'),
    (_set(STUDY, "study.grid", {"optimizer.seed": [1]}),
     'study.grid."optimizer.seed": the seed of every run comes from [study] seeds'),
    (_set(STUDY, "study.grid", {"optimizer.name": []}),
     'study.grid."optimizer.name": expected a non-empty list of values, got []'),
    (_set(STUDY, "study.variants", {"label": "x"}),
     'study.variants: expected an array of tables [[study.variants]]'),
    (_set(STUDY, "study.variants", ["x"]),
     "study.variants[0]: expected a table, got 'x'"),
    (_set(STUDY, "study.variants", [{"path.family": "bezier"}]),
     'study.variants[0].label: missing: every variant needs a non-empty label'),
    (_set(STUDY, "study.variants", [{"label": "a"}, {"label": "a"}]),
     "study.variants[1].label: 'a' labels two variants"),
    (_set(STUDY, "study.variants", [{"label": "a", "path": {"family": "bezier"}}]),
     'study.variants[0].path: write overrides as quoted dotted keys: "path.family" = "bspline"'),
    (_set(STUDY, "study.variants", [{"label": "a", "optimizer.name": "gwo"}]),
     'study.variants[0]."optimizer.name": is also a key of [study.grid]; set it in one place'),
    (_set(STUDY, "study.scenarios", [{"name": "demo/slalom"}]),
     'study.scenarios: the file has a [scenario] table too; give one or the other'),
    (_set(_without(STUDY, "scenario"), "study.scenarios", []),
     'study.scenarios: expected a non-empty array of tables [[study.scenarios]]'),
    (_set(_without(STUDY, "scenario"), "study.scenarios", ["demo/slalom"]),
     "study.scenarios[0]: expected a scenario table, got 'demo/slalom'"),
    (_without(STUDY, "scenario"),
     'scenario: missing required table (or give [[study.scenarios]])'),
    (_set(STUDY, "study.grid", {"optimizer.name": ["ga"] * 200, "path.samples": list(range(100, 200))}),
     'study: 40000 cells x 2 seeds; at most 10000 cells and 1000000 runs'),
], ids=lambda d: json.dumps(d.get("study"), default=str)[:60] if isinstance(d, dict) else "")
def test_parse_study_gives_load_studys_messages(data, message) -> None:
    """The messages studies.load_study gave before parse_study existed (its _load_study, _seeds, _grid,
    _variants and _scenarios), for each of its checks; load_study gives them too."""
    with pytest.raises(ConfigError) as caught:
        parse_study(copy.deepcopy(data))
    assert str(caught.value) == message
    with pytest.raises(ConfigError) as loaded:
        curveplan.load_study(copy.deepcopy(data))
    assert str(loaded.value) == f"<dict>: {message}"
