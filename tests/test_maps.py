"""Map files (issue 22): the readers on real files against independent readings of the same files, polygons with
holes in every 2-D checker against shapely, the lower bound against the Moving AI optimal lengths, and bad
files rejected with one line."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image

import curveplan
from curveplan import Polygon, Scenario, shortest_path
from curveplan.maps import MapData, grid_obstacles, parse_queries, read_map

DATA = Path(__file__).parent / "data" / "maps"
BERLIN, DENVER = DATA / "Berlin_0_256.map", DATA / "Denver_1_256.map"
TURTLEBOT, INTEL = DATA / "turtlebot3_world" / "map.yaml", DATA / "intel-lab.yaml"
GEOJSON = DATA / "multipoly-with-hole.geojson"


@pytest.fixture(scope="module")
def plugins() -> curveplan.manager.Plugins:
    return curveplan.get_plugin_manager(autoload=False)


def _read(plugins, path: Path, **options) -> MapData:
    return read_map(plugins.map_readers, path, "scenario.map", options=options)[1]


def _scenario(plugins, **table) -> Scenario:
    return Scenario.from_table(table, plugins.obstacle_kinds, map_readers=plugins.map_readers)


def _union(obstacles) -> shapely.Geometry:
    return shapely.union_all([shapely.Polygon(ob.vertices, ob.holes) for ob in obstacles])


def _cells(path: Path) -> np.ndarray:
    """The blocked cells of a Moving AI map read with plain Python (row 0 at the top)."""
    rows = path.read_text().splitlines()[4:]
    return np.array([[c in "@OTW" for c in row] for row in rows if row])


# ------------------------------------------------------------------------------------------------------------
# Readers on the real files


@pytest.mark.parametrize("path", [BERLIN, DENVER])
def test_moving_ai_cells_become_polygons_that_cover_exactly_the_blocked_cells(plugins, path) -> None:
    blocked = _cells(path)
    data = _read(plugins, path)
    assert data.bounds == (0.0, 256.0, 0.0, 256.0)
    union = _union(data.obstacles)
    assert union.area == pytest.approx(blocked.sum())  # the polygons overlap nowhere and miss no cell
    rows, cols = np.indices(blocked.shape)
    inside = shapely.intersects_xy(union, cols.ravel() + 0.5, 255.5 - rows.ravel())  # y grows upwards
    assert np.array_equal(inside, blocked.ravel())
    assert len(data.obstacles) < blocked.sum() / 100  # merged: components, not cells
    assert all(shapely.Polygon(ob.vertices, ob.holes).is_valid for ob in data.obstacles)


def test_berlin_has_courtyards_as_holes_and_its_queries(plugins) -> None:
    data = _read(plugins, BERLIN)
    assert sum(len(ob.holes) for ob in data.obstacles) > 0
    lines = BERLIN.with_name(BERLIN.name + ".scen").read_text().splitlines()
    assert len(data.queries) == len(lines) - 1
    # the first line: start (248, 165), goal (249, 164), optimal length 2
    assert data.queries[0].start == (248.5, 256 - 165 - 0.5) and data.queries[0].goal == (249.5, 256 - 164 - 0.5)
    assert data.queries[0].length == 2.0
    half = _read(plugins, BERLIN, resolution=0.5)
    assert half.bounds == (0.0, 128.0, 0.0, 128.0) and half.queries[0].start == (124.25, 45.25)
    assert _union(half.obstacles).area == pytest.approx(_union(data.obstacles).area / 4)


def test_ros_map_blocks_occupied_and_unknown_pixels(plugins) -> None:
    pixels = np.asarray(Image.open(TURTLEBOT.with_name("map.pgm")), dtype=float)
    p = (255.0 - pixels) / 255.0  # map_server's occupancy, negate: 0
    data = _read(plugins, TURTLEBOT)
    assert data.bounds == pytest.approx((-10.0, -10.0 + 384 * 0.05, -10.0, -10.0 + 384 * 0.05))
    assert _union(data.obstacles).area == pytest.approx((p >= 0.196).sum() * 0.05**2)
    occupied = _read(plugins, TURTLEBOT, unknown="free")
    assert _union(occupied.obstacles).area == pytest.approx((p > 0.65).sum() * 0.05**2)
    # the lower-left pixel's corner is the origin: pixel (row, col) has its centre at these coordinates
    row, col = np.argwhere(p > 0.65)[0]
    x, y = -10.0 + 0.05 * (col + 0.5), -10.0 + 0.05 * (383 - row + 0.5)
    assert shapely.intersects_xy(_union(occupied.obstacles), x, y)


def test_image_maze_has_hundreds_of_components(plugins) -> None:
    data = _read(plugins, INTEL)
    pixels = np.asarray(Image.open(INTEL.with_name("intel-lab.png")).convert("RGB"), dtype=float).mean(axis=2)
    blocked = (255.0 - pixels) / 255.0 >= 0.196
    assert len(data.obstacles) > 500
    assert _union(data.obstacles).area == pytest.approx(blocked.sum() * 0.01)


def test_geojson_multipolygon_with_a_hole(plugins) -> None:
    raw = json.loads(GEOJSON.read_text())["geometry"]["coordinates"]
    data = _read(plugins, GEOJSON)
    assert [len(ob.holes) for ob in data.obstacles] == [0, 1]
    expected = shapely.MultiPolygon([(part[0], part[1:]) for part in raw])
    assert _union(data.obstacles).equals(expected)
    hole = shapely.Polygon(raw[1][1])
    x, y = hole.representative_point().coords[0]
    assert not shapely.intersects_xy(_union(data.obstacles), x, y)  # a point in the hole is free
    xmin, ymin, xmax, ymax = expected.bounds
    pad = 0.05 * max(xmax - xmin, ymax - ymin)
    assert data.bounds == pytest.approx((xmin - pad, xmax + pad, ymin - pad, ymax + pad))


def test_grid_corner_neighbours_are_separate_and_an_enclosed_cell_is_a_hole() -> None:
    ring = np.ones((3, 3), dtype=bool)
    ring[1, 1] = False
    (square,) = grid_obstacles(ring)
    assert len(square.holes) == 1 and shapely.Polygon(square.holes[0]).area == 1.0
    diagonal = np.eye(2, dtype=bool)
    assert len(grid_obstacles(diagonal)) == 2
    assert grid_obstacles(np.zeros((4, 4), dtype=bool)) == ()


def test_map_scenario_round_trips_and_keeps_its_data_small(plugins) -> None:
    scenario = _scenario(plugins, map=str(BERLIN), query=320)
    plain = scenario.to_dict()
    assert plain["map"] == str(BERLIN) and plain["query"] == 320 and plain["obstacles"] == []
    assert _scenario(plugins, **plain) == scenario
    assert scenario.start == (102.5, 256 - 184 - 0.5) or scenario.start == _read(plugins, BERLIN).queries[320].start
    explicit = _scenario(plugins, map=str(BERLIN), start=[0.5, 0.5], goal=[10.5, 0.5],
                         obstacles=[{"kind": "circle", "center": [5, 5], "radius": 1}])
    assert len(explicit.obstacles) == len(scenario.obstacles) + 1
    assert _scenario(plugins, **explicit.to_dict()) == explicit


def test_polygons_without_holes_write_no_holes_key(plugins) -> None:
    table = {"bounds": [0, 4, 0, 4], "start": [0, 0], "goal": [4, 4],
             "obstacles": [{"kind": "polygon", "vertices": [[1, 1], [2, 1], [2, 2]]}]}
    assert Scenario.from_table(table, plugins.obstacle_kinds).to_dict()["obstacles"] == [
        {"kind": "polygon", "vertices": [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]]}]


def test_parse_queries() -> None:
    assert list(parse_queries("0:100:10", 830)) == list(range(0, 100, 10))
    assert list(parse_queries("5", 830)) == [5] and list(parse_queries("825:", 830)) == [825, 826, 827, 828, 829]
    for bad in ("a:b", "900", "1:2:3:4", "10:5"):
        with pytest.raises(ValueError):
            parse_queries(bad, 830)


# ------------------------------------------------------------------------------------------------------------
# Polygons with holes in every 2-D checker, against shapely

#: An outer square with two courtyards, one of them touching the outline at a corner point.
OUTER = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0))
HOLES = (((2.0, 2.0), (5.0, 2.0), (5.0, 6.0), (2.0, 6.0)), ((6.0, 6.0), (8.0, 7.0), (7.0, 9.0)))


def _models(scenario: Scenario, plugins) -> dict[str, curveplan.CollisionModel]:
    return {name: plugins.checkers.get(name)().compile(scenario) for name in ("analytic", "shapely", "fcl")}


@pytest.mark.parametrize("extra", [0, 20], ids=["alone", "among-20"])  # the few-obstacle and the grid paths
def test_checkers_agree_with_shapely_on_polygons_with_holes(plugins, extra) -> None:
    rng = np.random.default_rng(extra)
    holed = Polygon(vertices=OUTER, holes=HOLES)
    others = tuple(Polygon(vertices=((x, y), (x + 0.4, y), (x, y + 0.4))) for x, y in rng.uniform(11, 19, (extra, 2)))
    scenario = Scenario(name="t", bounds=(-1, 20, -1, 20), start=(-0.5, -0.5), goal=(19.5, 19.5),
                        obstacles=(holed, *others))
    reference = [shapely.Polygon(OUTER, HOLES), *(shapely.Polygon(ob.vertices) for ob in others)]
    points = rng.uniform(-1, 11, size=(6, 400, 2))
    a, b = points[:, :-1], points[:, 1:] * 0.1 + points[:, :-1] * 0.9  # short segments
    segments = shapely.linestrings(np.stack([a, b], axis=-2))
    expect_inside = shapely.intersects_xy(reference[0], points[..., 0], points[..., 1])
    expect_distance = shapely.distance(reference[0], segments)
    assert expect_inside.any() and (~expect_inside).any()
    for name, model in _models(scenario, plugins).items():
        assert np.array_equal(model.inside(points)[:, 0], expect_inside), name
        assert np.allclose(model.distance(a, b)[:, 0], expect_distance, atol=1e-9), name
        radius = np.full(6, 0.05)
        violate = model.pieces_violate(a, b, radius)[:, 0]
        sure = np.abs(expect_distance - 0.05) > 1e-9
        assert np.array_equal(violate[sure], (expect_distance <= 0.05)[sure]), name


def test_a_route_inside_a_courtyard_is_feasible_and_one_through_its_wall_is_not(plugins) -> None:
    holed = Polygon(vertices=OUTER, holes=HOLES)
    scenario = Scenario(name="t", bounds=(-1, 11, -1, 11), start=(2.5, 2.5), goal=(4.5, 5.5), obstacles=(holed,))
    courtyard = np.linspace([2.5, 2.5], [4.5, 5.5], 50)[None]
    through = np.linspace([2.5, 2.5], [-0.5, 2.5], 50)[None]
    for name, model in _models(scenario, plugins).items():
        assert not model.inside(courtyard).any() and model.inside(through).any(), name
        assert model.clearance(courtyard)[0] == pytest.approx(0.5), name
        assert not model.pieces_violate(courtyard[:, :-1], courtyard[:, 1:], np.array([0.4])).any(), name
        assert model.pieces_violate(through[:, :-1], through[:, 1:], np.array([0.0])).any(), name


@pytest.mark.parametrize("checker", ["analytic", "shapely", "fcl"])
def test_checkers_on_a_real_map_agree_with_its_cells(plugins, checker) -> None:
    scenario = _scenario(plugins, map=str(BERLIN), query=320)
    blocked = _cells(BERLIN)
    rng = np.random.default_rng(1)
    # routes as the checkers see them: samples along polylines (fcl's broad phase boxes runs of samples)
    corners = rng.uniform(0, 256, size=(20, 11, 2))
    t = np.linspace(0.0, 1.0, 100, endpoint=False)[:, None]
    points = (corners[:, :-1, None] * (1 - t) + corners[:, 1:, None] * t).reshape(20, -1, 2)
    col, row = np.floor(points[..., 0]).astype(int), 255 - np.floor(points[..., 1]).astype(int)
    model = plugins.checkers.get(checker)().compile(scenario)
    assert np.array_equal(model.inside(points).any(axis=1), blocked[row, col])


@pytest.mark.parametrize("checker", ["analytic", "shapely"])
def test_distances_and_the_continuous_test_on_a_real_map_agree_with_shapely(plugins, checker) -> None:
    scenario = _scenario(plugins, map=str(BERLIN), query=320)
    reference = _union(scenario.obstacles)
    corners = np.random.default_rng(2).uniform(0, 256, size=(2, 5, 2))
    t = np.linspace(0.0, 1.0, 40, endpoint=False)[:, None]
    points = (corners[:, :-1, None] * (1 - t) + corners[:, 1:, None] * t).reshape(2, -1, 2)
    a, b = points[:, :-1], points[:, 1:]
    expected = shapely.distance(reference, shapely.linestrings(np.stack([a, b], axis=-2)))
    model = plugins.checkers.get(checker)().compile(scenario)
    assert np.allclose(model.distance(a, b).min(axis=1), expected, atol=1e-9)
    sure = np.abs(expected - 0.3) > 1e-9
    violate = model.pieces_violate(a, b, np.full(2, 0.3)).any(axis=1)
    assert np.array_equal(violate[sure], (expected <= 0.3)[sure])
    assert np.allclose(model.clearance(points), expected.min(axis=1), atol=1e-9)


def test_lower_bound_lies_between_the_straight_line_and_the_grid_optimum(plugins) -> None:
    """The 8-connected optimal path of a .scen query is a free polyline through cell centres, so the any-angle
    shortest path (the lower bound) is at most its length, and at least the straight line's."""
    data = _read(plugins, DENVER)
    for q in (0, 300, 500, 700):
        scenario = _scenario(plugins, map=str(DENVER), query=q)
        bound = shortest_path(scenario).length
        straight = float(np.hypot(*np.subtract(scenario.goal, scenario.start)))
        assert straight - 1e-9 <= bound <= data.queries[q].length + 1e-6
    assert bound < data.queries[700].length - 1.0  # a long query: any-angle is strictly shorter


def test_lower_bound_inside_a_courtyard_is_the_straight_line() -> None:
    scenario = Scenario(name="t", bounds=(-1, 11, -1, 11), start=(2.5, 2.5), goal=(4.5, 5.5),
                        obstacles=(Polygon(vertices=OUTER, holes=HOLES),))
    assert shortest_path(scenario).length == pytest.approx(np.hypot(2.0, 3.0))


# ------------------------------------------------------------------------------------------------------------
# Bad files: exit status 2, one line naming the file and the key

_RUN = "\n[[optimizer]]\nname = \"gwo\"\npopulation = 4\niterations = 1\n"


def _copy(tmp_path: Path, *names: str) -> None:
    for name in names:
        shutil.copy(DATA / name, tmp_path / Path(name).name)


def test_missing_map_file(rejects, tmp_path) -> None:
    rejects(f'[scenario]\nmap = "nowhere.map"\nquery = 0\n{_RUN}', "scenario.map", str(tmp_path / "nowhere.map"),
            "No such file")


def test_unknown_suffix(rejects) -> None:
    rejects(f'[scenario]\nmap = "city.osm"\nstart = [0, 0]\ngoal = [1, 1]\n{_RUN}', "scenario.map", "city.osm",
            "no map reader takes this file's suffix", "movingai (.map)")


def test_wrong_header(rejects, tmp_path) -> None:
    (tmp_path / "bad.map").write_text("type octile\nheigth 2\nwidth 2\nmap\n..\n..\n")
    rejects(f'[scenario]\nmap = "bad.map"\nstart = [0.5, 0.5]\ngoal = [1.5, 1.5]\n{_RUN}', "scenario.map",
            str(tmp_path / "bad.map"), "line 2: expected 'height N'")


def test_bad_cell_and_short_row(rejects, tmp_path) -> None:
    (tmp_path / "bad.map").write_text("type octile\nheight 2\nwidth 2\nmap\n.X\n..\n")
    rejects(f'[scenario]\nmap = "bad.map"\nstart = [0.5, 0.5]\ngoal = [1.5, 1.5]\n{_RUN}', "line 5, column 2",
            "unknown cell 'X'")
    (tmp_path / "bad.map").write_text("type octile\nheight 2\nwidth 2\nmap\n..\n.\n")
    rejects(f'[scenario]\nmap = "bad.map"\nstart = [0.5, 0.5]\ngoal = [1.5, 1.5]\n{_RUN}', "line 6: expected 2 cells")


def test_query_out_of_range(rejects, tmp_path) -> None:
    _copy(tmp_path, "Denver_1_256.map", "Denver_1_256.map.scen")
    rejects(f'[scenario]\nmap = "Denver_1_256.map"\nquery = 830\n{_RUN}', "scenario.query", "query 830 is out of range",
            "830 queries (0 to 829)", str(tmp_path / "Denver_1_256.map"))


def test_query_without_scen_file(rejects, tmp_path) -> None:
    _copy(tmp_path, "Denver_1_256.map")
    rejects(f'[scenario]\nmap = "Denver_1_256.map"\nquery = 3\n{_RUN}', "scenario.query", "comes with no queries")


def test_bad_scen_line(rejects, tmp_path) -> None:
    _copy(tmp_path, "Denver_1_256.map")
    (tmp_path / "Denver_1_256.map.scen").write_text("version 1\n0\tDenver_1_256.map\t256\t256\t1\t2\t300\t4\t5.0\n")
    rejects(f'[scenario]\nmap = "Denver_1_256.map"\nquery = 0\n{_RUN}', "scenario.map", "Denver_1_256.map.scen",
            "line 2: a point lies outside the map's 256 x 256 cells")


def test_start_in_a_blocked_cell(rejects, tmp_path) -> None:
    _copy(tmp_path, "Denver_1_256.map")
    blocked = _cells(DENVER)
    row, col = np.argwhere(blocked)[0]
    point = [float(col) + 0.5, 255.5 - float(row)]
    rejects(f'[scenario]\nmap = "Denver_1_256.map"\nstart = {point}\ngoal = [128, 128]\n{_RUN}', "scenario.start",
            f"the start {point} is blocked", str(tmp_path / "Denver_1_256.map"))


def test_unreadable_image(rejects, tmp_path) -> None:
    (tmp_path / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (tmp_path / "map.pgm").write_bytes(b"P5\nnot an image")
    rejects(f'[scenario]\nmap = "map.yaml"\nstart = [0.1, 0.1]\ngoal = [0.2, 0.2]\n{_RUN}', "scenario.map",
            str(tmp_path / "map.pgm"))
    (tmp_path / "map.pgm").unlink()
    rejects(f'[scenario]\nmap = "map.yaml"\nstart = [0.1, 0.1]\ngoal = [0.2, 0.2]\n{_RUN}', "scenario.map",
            str(tmp_path / "map.pgm"), "No such file")


def test_bad_ros_yaml(rejects, tmp_path) -> None:
    (tmp_path / "map.yaml").write_text("image: map.pgm\norigin: [0, 0, 0]\n")
    rejects(f'[scenario]\nmap = "map.yaml"\nstart = [0.1, 0.1]\ngoal = [0.2, 0.2]\n{_RUN}', "scenario.map",
            str(tmp_path / "map.yaml"), "missing key 'resolution'")
    (tmp_path / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n")
    rejects(f'[scenario]\nmap = "map.yaml"\nstart = [0.1, 0.1]\ngoal = [0.2, 0.2]\n{_RUN}', "a rotated map")


def test_geojson_line_is_refused(rejects, tmp_path) -> None:
    line = {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}
    (tmp_path / "roads.geojson").write_text(json.dumps(
        {"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, "geometry": line}]}))
    rejects(f'[scenario]\nmap = "roads.geojson"\nstart = [0.1, 0.1]\ngoal = [0.2, 0.2]\n{_RUN}', "scenario.map",
            "feature 0: a LineString is not an area")


def test_map_keys_need_a_map_and_query_excludes_start(rejects, tmp_path) -> None:
    rejects(f'[scenario]\nbounds = [0, 1, 0, 1]\nstart = [0, 0]\ngoal = [1, 1]\nquery = 3\n{_RUN}', "scenario.query",
            "only with a map file")
    _copy(tmp_path, "Denver_1_256.map", "Denver_1_256.map.scen")
    rejects(f'[scenario]\nmap = "Denver_1_256.map"\nquery = 3\nstart = [0.5, 0.5]\n{_RUN}', "scenario.start",
            "not both")
    rejects(f'[scenario]\nmap = "Denver_1_256.map"\n[scenario.map_options]\nresolutoin = 2\n{_RUN}',
            "scenario.map_options.resolutoin", "unknown key")


# ------------------------------------------------------------------------------------------------------------
# A study's scenarios from a map's queries


def test_expand_queries_makes_one_scenario_per_query(plugins, tmp_path) -> None:
    from curveplan.maps import expand_queries

    _copy(tmp_path, "Denver_1_256.map", "Denver_1_256.map.scen")
    inline = {"name": "room", "bounds": [0, 1, 0, 1], "start": [0, 0], "goal": [1, 1]}
    entries = [inline, {"map": "Denver_1_256.map", "queries": "0:100:10", "control_bounds": [0, 256, 0, 256]}]
    out = expand_queries(entries, plugins.map_readers, base=str(tmp_path))
    assert out[0] is inline and len(out) == 11
    assert [e["query"] for e in out[1:]] == list(range(0, 100, 10))
    assert out[3] == {"map": str(tmp_path / "Denver_1_256.map"), "query": 20, "name": "Denver_1_256/query-20",
                      "control_bounds": [0, 256, 0, 256]}
    scenario = _scenario(plugins, **out[3])
    assert scenario.start == _read(plugins, DENVER).queries[20].start
    for entry, key, message in (({"queries": "0:3"}, "study.scenarios[0].queries", "only with a map file"),
                                ({"map": "Denver_1_256.map", "queries": "0:3", "query": 1}, "study.scenarios[0].query",
                                 "not both"),
                                ({"map": "Denver_1_256.map", "queries": "900:"}, "study.scenarios[0].queries",
                                 "picks no query"),
                                ({"map": "nowhere.map", "queries": "1"}, "study.scenarios[0].map", "No such file")):
        with pytest.raises(curveplan.ConfigError, match=f"{re.escape(key)}: .*{message}"):
            expand_queries([entry], plugins.map_readers, base=str(tmp_path))


def test_a_study_takes_its_scenarios_from_a_maps_queries(tmp_path) -> None:
    study = tmp_path / "study.toml"
    study.write_text(f'[[study.scenarios]]\nmap = "{DATA / "Denver_1_256.map"}"\nqueries = "600:660:30"\n'
                     '[study]\nseeds = [0]\n[path]\nfamily = "bezier"\n[[optimizer]]\nname = "ga"\n')
    loaded = curveplan.studies.load_study(study)
    assert [c.scenario for c in loaded.cells] == ["Denver_1_256/query-600", "Denver_1_256/query-630"]
