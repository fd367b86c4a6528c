"""curveplan.shortest_path: known answers, a brute-force reference on random scenes, and the bound it gives."""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import ClassVar

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import curveplan
from curveplan.obstacles import Circle, Obstacle, Polygon, Rectangle
from curveplan.shortest_path import obstacle_region, shortest_path, shortest_path_among, shortest_paths, signature
from curveplan.visibility import HAIR, Region, Visibility, quad_segments

BOX = (0.0, 10.0, 0.0, 10.0)


def scene(*obstacles, start=(0.0, 5.0), goal=(10.0, 5.0), bounds=BOX) -> curveplan.Scenario:
    return curveplan.Scenario("t", bounds, start, goal, tuple(obstacles))


def _free_length(polyline: np.ndarray) -> float:
    return float(np.hypot(*np.diff(polyline, axis=0).T).sum())


def test_without_obstacles_it_is_the_straight_segment() -> None:
    sp = shortest_path(scene(start=(1.0, 2.0), goal=(7.0, 9.0)))
    assert sp.length == pytest.approx(math.hypot(6.0, 7.0), rel=1e-12)
    np.testing.assert_array_equal(sp.polyline, [[1.0, 2.0], [7.0, 9.0]])


def test_one_box_is_passed_over_its_two_near_corners() -> None:
    sp = shortest_path(scene(Rectangle(x=(4.0, 6.0), y=(3.0, 6.0))))
    # over the top corners (4, 6) and (6, 6): 2 sqrt(4^2 + 1^2) + 2 (the bottom way, 2 down, is longer)
    assert sp.length == pytest.approx(2 * math.hypot(4.0, 1.0) + 2.0, rel=1e-12)
    np.testing.assert_allclose(sp.polyline, [[0, 5], [4, 6], [6, 6], [10, 5]])


def test_a_slit_is_passed_through_its_corners() -> None:
    wall = (Rectangle(x=(4.9, 5.1), y=(0.0, 4.5)), Rectangle(x=(4.9, 5.1), y=(5.5, 10.0)))
    sp = shortest_path(scene(*wall, start=(0.0, 2.0), goal=(10.0, 2.0)))
    assert sp.length == pytest.approx(2 * math.hypot(4.9, 2.5) + 0.2, rel=1e-12)


def test_two_staggered_walls() -> None:
    walls = (Rectangle(x=(3.0, 3.5), y=(0.0, 7.0)), Rectangle(x=(6.5, 7.0), y=(3.0, 10.0)))
    sp = shortest_path(scene(*walls, start=(1.0, 1.0), goal=(9.0, 9.0)))
    # up over the first wall's top corners, down under the second's bottom ones
    want = math.dist((1, 1), (3, 7)) + 0.5 + math.dist((3.5, 7), (6.5, 3)) + 0.5 + math.dist((7, 3), (9, 9))
    assert sp.length == pytest.approx(want, rel=1e-12)


def test_a_circle_gives_a_bound_just_below_the_tangent_and_arc_path() -> None:
    sp = shortest_path(scene(Circle(center=(5.0, 5.0), radius=1.0)))
    # two tangents of length sqrt(5^2 - 1) and the arc between the tangent points
    exact = 2 * math.sqrt(24.0) + 2 * (math.pi / 2 - math.acos(1 / 5))
    assert exact - 1e-3 < sp.length <= exact


def test_clearance_grows_the_obstacles() -> None:
    box = Rectangle(x=(4.0, 6.0), y=(3.0, 6.0))
    c = 0.5
    sp = shortest_path(scene(box), clearance=c)
    # around the grown box: tangents from (0, 5) and (10, 5) to the circles of radius c at (4, 6) and (6, 6),
    # the top edge between them, and two arcs; computed here in closed form
    d = math.dist((0, 5), (4, 6))
    tangent = math.sqrt(d * d - c * c)
    heading = math.atan2(1, 4) + math.asin(c / d)  # of the tangent line from the start
    arc = c * heading  # along the arc the heading turns from that to 0, the top edge's
    exact = 2 * (tangent + arc) + 2.0
    assert exact - 1e-3 < sp.length <= exact


def test_start_inside_the_clearance_or_a_closed_wall_means_no_path() -> None:
    box = Rectangle(x=(1.0, 2.0), y=(4.0, 6.0))
    assert shortest_path(scene(box), clearance=1.5).length == math.inf
    wall = Rectangle(x=(4.0, 5.0), y=(-1.0, 11.0))
    sp = shortest_path(scene(wall))
    assert sp.length == math.inf and sp.polyline is None


def test_a_passage_narrower_than_twice_the_clearance_is_closed() -> None:
    wall = (Rectangle(x=(4.9, 5.1), y=(0.0, 4.5)), Rectangle(x=(4.9, 5.1), y=(5.5, 10.0)))
    open_ = shortest_path(scene(*wall, start=(0.0, 2.0), goal=(10.0, 2.0)), clearance=0.45)
    closed = shortest_path(scene(*wall, start=(0.0, 2.0), goal=(10.0, 2.0)), clearance=0.55)
    assert math.isfinite(open_.length) and closed.length == math.inf


# -- random scenes against a brute-force reference -------------------------------------------------------------

def _brute_force(sc: curveplan.Scenario) -> float:
    """Floyd-Warshall over start, goal and every vertex of the obstacle region inside the bounds (convex or
    not, no tangent pruning), each segment tested on its own with shapely's DE-9IM: free when its interior
    misses the region's interior."""
    region = obstacle_region(sc)
    coords = [sc.start, sc.goal]
    xmin, xmax, ymin, ymax = sc.bounds
    for x, y in shapely.get_coordinates(shapely.boundary(region)) if not region.is_empty else []:
        if xmin < x < xmax and ymin < y < ymax:
            coords.append((x, y))
    n = len(coords)
    dist = np.full((n, n), np.inf)
    np.fill_diagonal(dist, 0.0)
    for a, b in itertools.combinations(range(n), 2):
        seg = shapely.LineString([coords[a], coords[b]])
        if region.is_empty or shapely.relate_pattern(seg, region, "F********"):
            dist[a, b] = dist[b, a] = math.dist(coords[a], coords[b])
    for k in range(n):
        dist = np.minimum(dist, dist[:, k:k + 1] + dist[k:k + 1, :])
    return float(dist[0, 1])


coordinate = st.floats(1.0, 9.0, allow_nan=False)


@st.composite
def obstacles(draw) -> tuple:
    out = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["rectangle", "circle", "triangle"]))
        cx, cy = draw(coordinate), draw(coordinate)
        size = draw(st.floats(0.3, 2.0))
        if kind == "rectangle":
            out.append(Rectangle(x=(cx - size, cx + size * 0.7), y=(cy - size * 0.5, cy + size)))
        elif kind == "circle":
            out.append(Circle(center=(cx, cy), radius=size))
        else:
            angles = draw(st.lists(st.floats(0.0, 2 * math.pi), min_size=3, max_size=3, unique=True))
            pts = tuple((cx + size * math.cos(a), cy + size * math.sin(a)) for a in sorted(angles))
            area = abs(shapely.area(shapely.Polygon(pts)))
            assume(area > 0.05)
            out.append(Polygon(vertices=pts))
    return tuple(out)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(obstacles(), st.tuples(st.floats(0.1, 9.9), st.floats(0.1, 9.9)),
       st.tuples(st.floats(0.1, 9.9), st.floats(0.1, 9.9)))
def test_random_scenes_agree_with_brute_force(obs, start, goal) -> None:
    region = obstacle_region(scene(*obs))
    assume(start != goal)
    assume(not shapely.intersects(region, shapely.points(start)))
    assume(not shapely.intersects(region, shapely.points(goal)))
    sc = scene(*obs, start=start, goal=goal)
    sp = shortest_path(sc)
    want = _brute_force(sc)
    if math.isinf(want):
        assert sp.length == math.inf
        return
    assert sp.length == pytest.approx(want, rel=1e-9, abs=1e-9)
    # the polyline is what its length says, runs from start to goal and keeps out of the obstacles' interiors
    assert _free_length(sp.polyline) == pytest.approx(sp.length, rel=1e-12)
    np.testing.assert_array_equal(sp.polyline[[0, -1]], [start, goal])
    path = shapely.LineString(sp.polyline)
    assert shapely.relate_pattern(path, region, "F********") or shapely.distance(
        shapely.intersection(path, region), shapely.boundary(region)) < 1e-9


# -- the graph itself against all pairs, and a peer --------------------------------------------------------------

@st.composite
def fields(draw, kinds: int = 3) -> tuple:
    """6-30 disjoint pentagons, boxes and (of the first *kinds* of those three) circles on a jittered grid in
    (0.5, 9.5)^2."""
    count = draw(st.integers(6, 30))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(count))
    cell = 9.0 / side
    out = []
    for index in range(count):
        row, col = divmod(index, side)
        centre = 0.5 + cell * (np.array([col, row]) + 0.5) + rng.uniform(-0.1, 0.1, 2) * cell
        radius = cell * rng.uniform(0.15, 0.35)
        kind = rng.integers(kinds)
        if kind == 0:
            angles = rng.uniform(0, 2 * np.pi) + np.arange(5) * 2 * np.pi / 5
            out.append(Polygon(vertices=tuple(map(tuple, centre + radius * np.column_stack([np.cos(angles),
                                                                                           np.sin(angles)])))))
        elif kind == 1:
            out.append(Rectangle(x=(centre[0] - radius, centre[0] + radius), y=(centre[1] - radius * 0.6,
                                                                                centre[1] + radius)))
        else:
            out.append(Circle(center=tuple(centre), radius=radius))
    return tuple(out)


def all_pairs_edges(vis: Visibility, extent: float) -> list[tuple[int, int]]:
    """The visibility graph's edges the way Lozano-Perez and Wesley define them, pair by pair: tangent at
    each obstacle end (its ring neighbours on one side of the line, by explicit cross products) and missing
    the obstacles shrunk by the hair (shapely, one segment at a time); i < j in row-major order. Every pair is
    tested, as arrays over all pairs (the same products, element by element, and shapely's ``intersects`` of
    each segment on its own)."""
    blocked = shapely.buffer(vis.region.geometry, -HAIR * extent)
    nodes = vis.nodes
    a, b = np.triu_indices(len(nodes), 1)  # the pairs i < j in row-major order, as itertools.combinations

    def tangent(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = nodes[b] - nodes[a]
        sides = [d[:, 0] * (q[:, 1] - nodes[a][:, 1]) - d[:, 1] * (q[:, 0] - nodes[a][:, 0])
                 for q in (vis.before[a], vis.after[a])]
        return (a < 2) | (sides[0] * sides[1] >= 0.0)

    keep = tangent(a, b) & tangent(b, a)
    a, b = a[keep], b[keep]
    free = ~shapely.intersects(blocked, shapely.linestrings(np.stack([nodes[a], nodes[b]], axis=1)))
    return list(zip(a[free].tolist(), b[free].tolist()))


@settings(max_examples=10, deadline=None)
@given(fields(), st.floats(0.0, 0.2))
def test_the_graph_is_the_all_pairs_graph(obs, clearance) -> None:
    """The chunked pairs, the discs' sure block and the exact test in pieces give exactly the edges of the
    pair-by-pair construction; a finite reach, exactly those a route that long can use."""
    sc = scene(*obs, start=(0.1, 0.2), goal=(9.9, 9.7))
    tolerance = 1e-3 * sc.extent  # (coarse circles: the reference tests the pairs one by one)
    region = Region.of([shapely.Polygon(ob.outline(tolerance)) for ob in obs], clearance, tolerance)
    vis = Visibility(region, np.array(sc.start), np.array(sc.goal), sc.bounds, sc.extent)
    assume(not vis.blocked_ends)
    want = set(all_pairs_edges(vis, sc.extent))
    graph = vis.graph()
    assert set(zip(graph.i.tolist(), graph.j.tolist())) == want
    reach = 1.02 * math.dist(sc.start, sc.goal)
    near = vis.graph(reach)
    ds, dg, nodes = vis.to_start, vis.to_goal, vis.nodes
    assert set(zip(near.i.tolist(), near.j.tolist())) == {
        (a, b) for a, b in want
        if math.dist(nodes[a], nodes[b]) + min(ds[a] + dg[b], ds[b] + dg[a]) <= reach}


@settings(max_examples=15, deadline=None)
@given(fields(kinds=2), st.tuples(st.floats(0.05, 9.95), st.floats(0.05, 9.95)),
       st.tuples(st.floats(0.05, 9.95), st.floats(0.05, 9.95)))
def test_fields_agree_with_extremitypathfinder(obs, start, goal) -> None:
    """The lengths of extremitypathfinder's exact shortest paths (its own visibility graph, with the
    obstacles as holes of the bounds) among the same polygons; skipped where it is not installed."""
    epf = pytest.importorskip("extremitypathfinder")
    sc = scene(*obs, start=start, goal=goal)
    region = obstacle_region(sc)
    assume(start != goal and not region.intersects(shapely.points([start, goal])).any())
    env = epf.PolygonEnvironment()
    holes = [np.asarray(shapely.orient_polygons(p, exterior_cw=True).exterior.coords)[:-1]
             for p in shapely.get_parts(region)]
    env.store([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)], holes, validate=False)
    _, want = env.find_shortest_path(start, goal)
    sp = shortest_path(sc)
    assert sp.length == pytest.approx(want if want is not None else math.inf, rel=1e-9)


# -- polygons with holes ----------------------------------------------------------------------------------------

COURTYARD = shapely.Polygon([(3, 3), (7, 3), (7, 7), (3, 7)], [[(4, 4), (6, 4), (6, 6), (4, 6)]])


def test_a_courtyard_is_passed_round_from_outside() -> None:
    sp = shortest_path_among(COURTYARD, (0.0, 5.0), (10.0, 5.0), BOX)
    assert sp.length == pytest.approx(2 * math.hypot(3.0, 2.0) + 4.0, rel=1e-12)
    rings = [np.asarray(COURTYARD.exterior.coords), np.asarray(COURTYARD.interiors[0].coords)]
    assert shortest_path_among([rings], (0.0, 5.0), (10.0, 5.0), BOX).length == sp.length


def test_a_courtyard_is_reached_only_from_inside() -> None:
    assert shortest_path_among(COURTYARD, (5.0, 5.0), (10.0, 5.0), BOX).length == math.inf
    assert shortest_path_among(COURTYARD, (0.0, 5.0), (5.0, 5.5), BOX).polyline is None
    inside = shortest_path_among(COURTYARD, (4.5, 4.5), (5.5, 5.8), BOX)
    assert inside.length == pytest.approx(math.hypot(1.0, 1.3), rel=1e-12)


def test_inside_a_courtyard_the_path_bends_at_its_obstacles_and_keeps_the_clearance() -> None:
    """A box inside the courtyard: the path from one side of it to the other bends at the box's corners;
    with a clearance the courtyard's walls and the box both grow, the passage between them narrows."""
    box = shapely.box(4.8, 4.2, 5.2, 5.8)
    start, goal = (4.3, 5.0), (5.7, 5.0)
    sp = shortest_path_among([COURTYARD, box], start, goal, BOX)
    assert sp.length == pytest.approx(2 * math.hypot(0.5, 0.8) + 0.4, rel=1e-12)
    c = 0.1
    grown = shortest_path_among([COURTYARD, box], start, goal, BOX, clearance=c)
    # the reference: shapely's own buffer of the same polygons, and the brute-force graph over its vertices
    quad_segs = quad_segments(c, 1e-4 * math.hypot(10.0, 10.0))  # as fine as the module makes them
    region = shapely.union_all([shapely.buffer(COURTYARD, c, quad_segs=quad_segs),
                                shapely.buffer(box, c, quad_segs=quad_segs)])
    assert grown.length == pytest.approx(_brute_force_region(region, start, goal), rel=1e-9)
    assert grown.length > sp.length
    assert shortest_path_among([COURTYARD, box], start, goal, BOX, clearance=0.2).length == math.inf


@dataclasses.dataclass(frozen=True)
class _Yard(Obstacle):
    """An obstacle kind with a hole (``interiors``)."""

    name: ClassVar[str] = "yard"

    def outline(self, tolerance: float) -> np.ndarray:
        return np.asarray(COURTYARD.exterior.coords)[:-1]

    def interiors(self, tolerance: float) -> tuple[np.ndarray, ...]:
        return tuple(np.asarray(r.coords)[:-1] for r in COURTYARD.interiors)


def test_a_scenario_obstacle_with_interiors_has_a_courtyard() -> None:
    """A kind that is not one of the exact built-ins is shrunk by twice the tolerance (a bound a hair
    looser), its holes kept."""
    tolerance = 1e-4 * scene().extent
    outside = shortest_path(scene(_Yard()))
    assert 2 * math.hypot(3.0, 2.0) + 4.0 - 8 * tolerance < outside.length < 2 * math.hypot(3.0, 2.0) + 4.0
    assert shortest_path(scene(_Yard(), start=(5.0, 5.0))).length == math.inf
    assert shortest_path(scene(_Yard(), start=(4.5, 4.5), goal=(5.5, 5.5))).length == pytest.approx(
        math.sqrt(2.0), rel=1e-12)


def _brute_force_region(region, start, goal) -> float:
    """:func:`_brute_force` over a given region (every vertex inside the box, shapely's DE-9IM)."""
    coords = [start, goal] + [tuple(p) for p in shapely.get_coordinates(shapely.boundary(region))]
    n = len(coords)
    dist = np.full((n, n), np.inf)
    np.fill_diagonal(dist, 0.0)
    for a, b in itertools.combinations(range(n), 2):
        if shapely.relate_pattern(shapely.LineString([coords[a], coords[b]]), region, "F********"):
            dist[a, b] = dist[b, a] = math.dist(coords[a], coords[b])
    for k in range(n):
        dist = np.minimum(dist, dist[:, k:k + 1] + dist[k:k + 1, :])
    return float(dist[0, 1])


# -- several homotopy classes ---------------------------------------------------------------------------------

def _winding(loop: np.ndarray, point: np.ndarray) -> int:
    """The winding number of the closed polyline *loop* (V, 2) around *point*, counterclockwise positive, from
    the sum of the angles its edges subtend: independent of the ray crossings the signature counts."""
    v = loop - point
    angles = np.arctan2(v[:, 1], v[:, 0])
    turn = np.diff(np.concatenate([angles, angles[:1]]))
    return int(round(float(np.sum((turn + np.pi) % (2 * np.pi) - np.pi)) / (2 * np.pi)))


def _interior_points(sc: curveplan.Scenario, clearance: float = 0.0) -> np.ndarray:
    """A point inside each component of the obstacle region, in the signature's order: by the first obstacle
    of each (any point inside will do, the winding number does not care which)."""
    parts = shapely.get_parts(obstacle_region(sc, clearance))
    points = shapely.point_on_surface([shapely.Polygon(ob.outline(1e-3)) for ob in sc.obstacles])
    component = [int(np.flatnonzero(shapely.intersects(parts, q))[0]) for q in points]
    first = sorted({c: i for i, c in reversed(list(enumerate(component)))}.items(), key=lambda ci: ci[1])
    return shapely.get_coordinates(points[[i for _, i in first]])


def _check_classes(sc: curveplan.Scenario, paths: list, clearance: float = 0.0) -> None:
    """What every answer of shortest_paths must satisfy: the first is shortest_path, lengths ascend and are
    the polylines' lengths, the polylines run from start to goal outside the obstacles, and the signatures are
    distinct and agree with winding numbers: for two routes a and b, the closed loop a + reversed b winds
    around an obstacle as many times as their crossings of its ray differ (a crossing left to right above
    a point turns clockwise around it)."""
    first = shortest_path(sc, clearance)
    assert paths[0].length == pytest.approx(first.length, rel=1e-12)
    np.testing.assert_allclose(paths[0].polyline, first.polyline)
    lengths = [p.length for p in paths]
    assert lengths == sorted(lengths)
    assert len({p.signature for p in paths}) == len(paths)
    region = obstacle_region(sc, clearance)
    for p in paths:
        assert _free_length(p.polyline) == pytest.approx(p.length, rel=1e-12)
        np.testing.assert_array_equal(p.polyline[[0, -1]], [sc.start, sc.goal])
        line = shapely.LineString(p.polyline)
        assert shapely.relate_pattern(line, region, "F********") or shapely.distance(
            shapely.intersection(line, region), shapely.boundary(region)) < 1e-9
    inside = _interior_points(sc, clearance)
    for a, b in itertools.combinations(paths, 2):
        loop = np.concatenate([a.polyline[:-1], b.polyline[::-1][:-1]])
        want = [-(sa - sb) for sa, sb in zip(a.signature, b.signature)]
        assert [_winding(loop, q) for q in inside] == want


def test_one_box_has_two_classes_over_and_under() -> None:
    sc = scene(Rectangle(x=(4.0, 6.0), y=(3.0, 6.0)))
    paths = shortest_paths(sc, 5)  # loops pruned: the box is passed over or under, nothing else
    assert [p.signature for p in paths] == [(1,), (0,)]
    assert paths[0].length == pytest.approx(2 * math.hypot(4.0, 1.0) + 2.0, rel=1e-12)
    assert paths[1].length == pytest.approx(2 * math.hypot(4.0, 2.0) + 2.0, rel=1e-12)
    np.testing.assert_allclose(paths[1].polyline, [[0, 5], [4, 3], [6, 3], [10, 5]])
    _check_classes(sc, paths)


def test_two_boxes_give_four_classes_each_the_shortest_route_on_its_sides() -> None:
    a, b = Rectangle(x=(2.5, 3.5), y=(4.0, 6.5)), Rectangle(x=(6.5, 7.5), y=(3.0, 5.8))
    sc = scene(a, b)
    paths = shortest_paths(sc, 6)
    assert len(paths) == 4
    _check_classes(sc, paths)
    # the reference for each class: the shortest path once each box is extended to the wall on the side the
    # class does not pass it on (over a box: extended down to the floor; under it: up to the ceiling)
    def blocked(box: Rectangle, over: int) -> Rectangle:
        return Rectangle(x=box.x, y=(-1.0, box.y[1]) if over else (box.y[0], 11.0))

    want = {}
    for sides in itertools.product((0, 1), repeat=2):
        want[sides] = shortest_path(scene(blocked(a, sides[0]), blocked(b, sides[1]))).length
    assert [p.signature for p in paths] == sorted(want, key=want.get)
    for p in paths:
        assert p.length == pytest.approx(want[p.signature], rel=1e-12)


def test_clearance_is_kept_by_every_class() -> None:
    sc = scene(Circle(center=(3.0, 5.0), radius=1.0), Circle(center=(7.0, 4.0), radius=1.5))
    paths = shortest_paths(sc, 4, clearance=0.3)
    assert len(paths) == 4
    _check_classes(sc, paths, clearance=0.3)


def test_a_search_capped_before_any_class_still_gives_the_shortest_path() -> None:
    """With many obstacles the states (node, signature) multiply and the cap can come before the goal is
    reached at all (a 42-obstacle field: 200,000 states, none at the goal); the first class, the shortest
    path, must come back anyway, with its signature, or a warm start silently gets no start."""
    a, b = Rectangle(x=(2.5, 3.5), y=(4.0, 6.5)), Rectangle(x=(6.5, 7.5), y=(3.0, 5.8))
    sc = scene(a, b)
    full, capped = shortest_paths(sc, 3), shortest_paths(sc, 3, max_states=2)
    assert len(capped) == 1
    assert capped[0].length == pytest.approx(full[0].length, rel=1e-12)
    assert capped[0].signature == full[0].signature
    assert shortest_paths(scene(Rectangle(x=(4.0, 5.0), y=(-1.0, 11.0))), 3, max_states=2) == []


def test_no_classes_when_start_and_goal_are_not_connected() -> None:
    assert shortest_paths(scene(Rectangle(x=(4.0, 5.0), y=(-1.0, 11.0))), 3) == []
    with pytest.raises(ValueError, match="k >= 1"):
        shortest_paths(scene(), 0)


def test_signature_of_a_polyline() -> None:
    sc = scene(Rectangle(x=(4.0, 6.0), y=(3.0, 6.0)))
    anchors = _interior_points(sc)
    # over the box left to right, back right to left over it: one crossing each way; then under it
    assert signature(np.array([[0, 5], [5, 8], [10, 5]]), anchors) == (1,)
    assert signature(np.array([[0, 5], [5, 8], [0, 8], [5, 1], [10, 5]]), anchors) == (0,)
    assert signature(np.array([[10, 5], [5, 8], [0, 5]]), anchors) == (-1,)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(obstacles(), st.tuples(st.floats(0.1, 9.9), st.floats(0.1, 9.9)),
       st.tuples(st.floats(0.1, 9.9), st.floats(0.1, 9.9)), st.integers(1, 5))
def test_random_scenes_give_distinct_classes(obs, start, goal, k) -> None:
    region = obstacle_region(scene(*obs))
    assume(start != goal)
    assume(not shapely.intersects(region, shapely.points(start)))
    assume(not shapely.intersects(region, shapely.points(goal)))
    sc = scene(*obs, start=start, goal=goal)
    paths = shortest_paths(sc, k)
    assert len(paths) <= k
    if not paths:
        assert shortest_path(sc).length == math.inf
        return
    _check_classes(sc, paths)


# -- the bound ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["paper/triangle", "paper/two-curves", "paper/combination-2"])
def test_no_collision_free_route_of_any_family_is_shorter(name) -> None:
    """The best verified routes optimizers find, of every family, are never shorter than the bound; and no
    random route that passes verification is."""
    config = {"scenario": {"name": name}, "objective": {"constraint": "graded"},
              "optimizer": [{"name": "de", "population": 20, "iterations": 40, "seed": 0}, {"name": "gwo", "seed": 1}]}
    bound = shortest_path(curveplan.load_config(config).scenario).length
    verified_routes = 0
    for family in ({"family": "bezier"}, {"family": "bezier", "degree": 5},
                   {"family": "bspline", "control_points": 6}):
        report = curveplan.run({**config, "path": {**family, "samples": 300}})
        for run in report.runs:
            row = run.to_dict()
            for route in (row, row["best_verified"] or {}):
                if route.get("verified"):
                    verified_routes += 1
                    assert route["length"] >= bound * (1 - 1e-9), (family, run.optimizer)
        problem = report.problem
        # random routes around the straight line from start to goal, most of them shorter than the bound (routes
        # uniform in the bounds never were, so they tested nothing): none of those may pass verification
        sc = problem.scenario
        line = problem.family.fit(np.linspace(sc.start, sc.goal, 20))
        step = np.random.default_rng(0).normal(0.0, 0.004, (30, problem.n_var)) * (problem.upper - problem.lower)
        X = np.clip(line + step, problem.lower, problem.upper)
        short = problem.family.length(X) < bound * (1 - 1e-9)
        assert np.count_nonzero(short) >= 10, family
        verified, _ = problem.verify(X[short])
        assert not verified.any(), family
    assert verified_routes >= 3


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_results_carry_the_bound_and_the_ratio(tmp_path, capsys) -> None:
    """run (result.json rows), evaluate and the CLI summary report lower_bound and ratio = length / bound."""
    from curveplan.cli import main

    config = {"scenario": {"name": "demo/five-obstacles"}, "optimizer": {"name": "gwo", "seed": 2}}
    report = curveplan.run(config)
    bound = shortest_path(report.problem.scenario).length
    row = report.to_dict()["runs"][0]
    assert row["feasible"] and row["lower_bound"] == pytest.approx(bound, rel=1e-12)
    assert row["ratio"] == pytest.approx(row["length"] / bound, rel=1e-12) and row["ratio"] >= 1.0
    ev = curveplan.evaluate(config, [[1.3, 1.5, 1.1, 7.5], [5.0, 5.0, 5.0, 5.0]])  # free; through the circle
    assert ev.lower_bound == pytest.approx(bound, rel=1e-12)
    assert ev.row(0)["ratio"] == pytest.approx(ev.length[0] / bound) and ev.row(1)["ratio"] is None
    path = tmp_path / "c.toml"
    path.write_text('[scenario]\nname = "demo/five-obstacles"\n[optimizer]\nname = "gwo"\nseed = 2\n')
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert f"lower bound {bound:.6g}, the shortest collision-free polyline" in out
    assert f"ratio {row['ratio']:.4f}" in out
