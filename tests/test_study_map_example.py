"""examples/study-map.toml, the study over a real map's queries that docs/studies.md shows (issue 24): it parses,
its map entry expands into one scenario per query whose start and goal are those of the .scen file's lines
(read here by hand), and every cell is the family or planner its label says. Nothing is run."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("ompl")  # the example's OMPL cells need the optional ompl extra

from curveplan.studies import load_study  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "study-map.toml"
SCEN = ROOT / "tests" / "data" / "maps" / "Denver_1_256.map.scen"


def _scen_query(index: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """Query *index* of the .scen file as world points: the cells' centres, y flipped (row 0 is the top)."""
    lines = [line.split("\t") for line in SCEN.read_text().splitlines()[1:] if line.strip()]
    _, _, _, height, sx, sy, gx, gy, _ = lines[index]
    h = int(height)
    return (int(sx) + 0.5, h - int(sy) - 0.5), (int(gx) + 0.5, h - int(gy) - 0.5)


def test_the_map_study_expands_into_its_queries_and_cells() -> None:
    study = load_study(EXAMPLE)
    queries = [100, 275, 450, 625]  # queries = "100:800:175"
    labels = ["bezier", "bspline-6", "BIT*", "RRTConnect", "BIT* (OMPL check)"]
    assert [(c.scenario, c.label) for c in study.cells] == [(f"denver/query-{q}", label) for q in queries
                                                            for label in labels]
    assert list(study.seeds) == [0, 1, 2]
    for cell in study.cells[::len(labels)]:
        scenario = cell.problem().scenario
        start, goal = _scen_query(int(cell.scenario.rsplit("-", 1)[1]))
        assert (tuple(scenario.start), tuple(scenario.goal)) == (start, goal)
        assert len(scenario.obstacles) == 60  # Denver's blocked cells merged (docs/maps.md)
    by_label = {c.label: c.config for c in study.cells[:len(labels)]}
    assert by_label["bezier"]["path"]["family"] == "bezier" and by_label["bezier"]["path"]["degree"] == 3
    assert by_label["bspline-6"]["path"]["control_points"] == 6
    for label in labels[:2]:
        optimizer = by_label[label]["optimizer"][0]
        assert (optimizer["name"], optimizer["population"], optimizer["iterations"], optimizer["init"]) == (
            "gwo", 20, 25, "shortest-path")
    for label, planner, check in (("BIT*", "BITstar", "curveplan"), ("RRTConnect", "RRTConnect", "curveplan"),
                                  ("BIT* (OMPL check)", "BITstar", "ompl")):
        optimizer, path = by_label[label]["optimizer"][0], by_label[label]["path"]
        assert (optimizer["name"], optimizer["planner"], optimizer["motion_check"]) == ("ompl", planner, check)
        assert (path["family"], path["degree"], path["control_points"]) == ("bspline", 1, 99)


def test_the_study_schema_takes_a_maps_queries_as_the_loader_does() -> None:
    import jsonschema

    import curveplan
    from curveplan.schema import study_schema

    validator = jsonschema.Draft202012Validator(study_schema(curveplan.get_plugin_manager()))
    base = {"optimizer": {"name": "gwo"}, "study": {"seeds": 1}}

    def valid(entry: dict) -> bool:
        return validator.is_valid({**base, "study": {**base["study"], "scenarios": [entry]}})

    assert valid({"map": "Denver_1_256.map", "queries": "0:100:10"})
    assert not valid({"queries": "0:3"})  # the loader: "only with a map file"
    for other in ({"query": 1}, {"start": [0, 0]}, {"goal": [1, 1]}):  # the loader: "not both"
        assert not valid({"map": "Denver_1_256.map", "queries": "0:3", **other})
    assert not valid({"map": "Denver_1_256.map", "queries": 3})  # a string, as parse_queries reads it
