"""The visibility graph and the homotopy classes at scale (issue 22): merged components, the graph kept for
later reaches, the warm start's margins on large graphs; against pair-by-pair and brute-force references."""

from __future__ import annotations

import itertools
import math
import sys

import numpy as np
import pytest
import shapely
from test_shortest_path import all_pairs_edges  # the pair-by-pair reference graph

import curveplan
from curveplan import warm_start
from curveplan.obstacles import Polygon
from curveplan.shortest_path import shortest_path, shortest_paths
from curveplan.visibility import HAIR, Region, Visibility

BOX = (0.0, 10.0, 0.0, 10.0)


def scene(*obstacles, start=(0.0, 5.0), goal=(10.0, 5.0)) -> curveplan.Scenario:
    return curveplan.Scenario("t", BOX, start, goal, tuple(obstacles))


def _comb() -> list[shapely.Polygon]:
    """A spine with teeth, each tooth its own overlapping polygon: one merged component of 13 polygons."""
    spine = shapely.box(1.0, 6.0, 9.0, 6.5)
    teeth = [shapely.Polygon([(x, 6.2), (x + 0.4, 6.2), (x + 0.2, 2.0 + 0.3 * (k % 3))])
             for k, x in enumerate(np.linspace(1.2, 8.4, 12))]
    return [spine, *teeth]


def test_a_merged_component_gets_a_disc_in_each_of_its_polygons() -> None:
    region = Region.of(_comb(), 0.05, 1e-3)
    assert len(region.parts) == 1
    vis = Visibility(region, np.array([0.5, 0.5]), np.array([9.5, 1.0]), BOX, math.hypot(10, 10))
    # every disc inside the component, and one round each polygon's point on surface (besides the grid's)
    inside = shapely.contains(region.geometry, shapely.buffer(shapely.points(vis.centres), np.sqrt(vis.radius2)))
    assert inside.all()
    probes = shapely.get_coordinates(shapely.point_on_surface(_comb()))
    assert all((np.abs(vis.centres - p).max(axis=1) == 0.0).any() for p in probes)


def test_the_graph_of_a_merged_component_is_the_pair_by_pair_graph() -> None:
    region = Region.of(_comb(), 0.05, 1e-3)
    extent = math.hypot(10, 10)
    vis = Visibility(region, np.array([0.5, 0.5]), np.array([9.5, 1.0]), BOX, extent)
    want = all_pairs_edges(vis, extent)
    graph = vis.graph()
    assert list(zip(graph.i.tolist(), graph.j.tolist())) == want


def test_a_graph_taken_from_a_wider_one_is_the_graph_built_for_its_reach() -> None:
    """The widest graph built is kept for later reaches: the same edges, in the same order, as a fresh build."""
    obs = [Polygon(vertices=((x, y), (x + 0.6, y + 0.1), (x + 0.3, y + 0.7)))
           for x, y in itertools.product((2.0, 4.0, 6.0, 8.0), (1.5, 3.5, 5.5, 7.5))]
    sc = scene(*obs, start=(0.2, 0.3), goal=(9.7, 9.6))
    region = Region.of([shapely.Polygon(ob.outline(1e-3)) for ob in obs], 0.0, 1e-3)

    def fresh() -> Visibility:
        return Visibility(region, np.array(sc.start), np.array(sc.goal), sc.bounds, sc.extent)

    kept = fresh()
    kept.graph(1.3 * math.dist(sc.start, sc.goal))
    for slack in (1.0, 1.01, 1.1, 1.3):
        reach = slack * math.dist(sc.start, sc.goal)
        a, b = kept.graph(reach), fresh().graph(reach)
        np.testing.assert_array_equal(a.i, b.i)
        np.testing.assert_array_equal(a.j, b.j)
    # and rising: each wider graph tests only the pairs beyond the last one's ellipse, and is the fresh one
    rising = fresh()
    for slack in (1.0, 1.01, 1.1, 1.3, math.inf):
        reach = slack * math.dist(sc.start, sc.goal)
        a, b = rising.graph(reach), fresh().graph(reach)
        assert a.i.size
        np.testing.assert_array_equal(a.i, b.i)
        np.testing.assert_array_equal(a.j, b.j)


def _brute_force_classes(obstacles: list[shapely.Polygon], start, goal, bound: float) -> dict[tuple[int, ...], float]:
    """The shortest length of each homotopy class of simple routes no longer than *bound*: every simple path
    over start, goal and the obstacles' vertices whose segments miss the obstacles' interiors (shapely, one
    segment at a time), its class by the rays straight up from each obstacle's centroid (counted here)."""
    points = [np.asarray(start, float), np.asarray(goal, float)]
    for ob in obstacles:
        points += [np.asarray(p) for p in ob.exterior.coords[:-1]]
    shrunk = [ob.buffer(-1e-9) for ob in obstacles]
    n = len(points)
    free = np.zeros((n, n), dtype=bool)
    for a, b in itertools.combinations(range(n), 2):
        line = shapely.LineString([points[a], points[b]])
        free[a, b] = free[b, a] = not any(s.intersects(line) for s in shrunk)
    anchors = [np.asarray(ob.centroid.coords[0]) for ob in obstacles]

    best: dict[tuple[int, ...], float] = {}

    def walk(path: list[int], length: float, sig: list[int]) -> None:
        if length > bound * (1 + 1e-12):
            return
        if path[-1] == 1:
            if max(map(abs, sig), default=0) <= 1:
                key = tuple(sig)
                best[key] = min(best.get(key, math.inf), length)
            return
        for nxt in range(1, n):
            if nxt not in path and free[path[-1], nxt]:
                p, q = points[path[-1]], points[nxt]
                walk(path + [nxt], length + float(np.hypot(*(q - p))),
                     [s + _ray(p, q, c) for s, c in zip(sig, anchors)])

    walk([0], 0.0, [0] * len(obstacles))
    return best


@pytest.mark.parametrize("whole_edges", [None, 0], ids=["at-once", "by-reach"])
def test_the_classes_are_the_shortest_of_their_classes_by_brute_force(whole_edges, monkeypatch) -> None:
    """Three triangles: each class the search gives is, by an independent brute force (simple paths over all
    vertices, its own visibility test and its own rays), the shortest route of a class of its own, and
    the classes are the four shortest; every class's polyline misses the obstacles (shapely). The same when
    the whole graph's classes are searched reach by reach (as a whole graph of more than
    ``shortest_path.WHOLE_EDGES`` edges is)."""
    if whole_edges is not None:
        monkeypatch.setattr(sys.modules["curveplan.shortest_path"], "WHOLE_EDGES", whole_edges)
    shapes = [((2.0, 3.0), (3.5, 3.2), (2.6, 6.5)), ((5.0, 5.5), (6.4, 4.8), (5.8, 8.0)),
              ((7.2, 2.0), (8.3, 2.4), (7.6, 5.2))]
    obs = [Polygon(vertices=v) for v in shapes]
    sc = scene(*obs, start=(0.5, 4.5), goal=(9.5, 5.0))
    paths = shortest_paths(sc, 4)
    assert len(paths) == 4
    polygons = [shapely.Polygon(v) for v in shapes]
    want = _brute_force_classes(polygons, sc.start, sc.goal, 1.3 * paths[0].length)
    assert paths[0].length == pytest.approx(min(want.values()), rel=1e-12)
    anchors = [np.asarray(p.centroid.coords[0]) for p in polygons]
    classes = []
    for p in paths:
        line = shapely.LineString(p.polyline)
        assert not any(shapely.buffer(q, -1e-9).intersects(line) for q in polygons)
        sig = tuple(sum(_ray(a, b, c) for a, b in zip(p.polyline[:-1], p.polyline[1:])) for c in anchors)
        classes.append(sig)
        assert p.length == pytest.approx(want[sig], rel=1e-12)
    assert len(set(classes)) == 4
    assert sorted(p.length for p in paths) == pytest.approx(sorted(want.values())[:4], rel=1e-12)


def _ray(p: np.ndarray, q: np.ndarray, c: np.ndarray) -> int:
    """The signed crossing of the segment p -> q with the ray straight up from c (+1 left to right)."""
    if p[0] < c[0] <= q[0] or q[0] < c[0] <= p[0]:
        y = p[1] + (c[0] - p[0]) * (q[1] - p[1]) / (q[0] - p[0])
        if y > c[1]:
            return 1 if p[0] < q[0] else -1
    return 0


def test_no_margins_on_a_graph_of_more_nodes_than_margin_nodes(monkeypatch) -> None:
    """Above :data:`warm_start.MARGIN_NODES` nodes the warm start fits the classes at the clearance alone;
    at or below it, each margin's too."""
    config = curveplan.load_config({"scenario": {"bounds": list(BOX), "start": [0.5, 5], "goal": [9.5, 5],
                                                 "obstacles": [{"kind": "rectangle", "x": [4, 6], "y": [3, 6]}]},
                                    "optimizer": {"name": "gwo", "init": "shortest-path"}})
    problem = curveplan.build_problem(config)
    extent = problem.scenario.extent
    at_clearance = list(warm_start.homotopy_paths(problem.scenario, problem.clearance))
    assert warm_start.start_paths(problem) == [
        p for m in (*warm_start.START_MARGINS, 0.0)
        for p in warm_start.homotopy_paths(problem.scenario, problem.clearance + m * extent)]
    monkeypatch.setattr(warm_start, "MARGIN_NODES", 5)  # (the box's graph: start, goal and 4 corners)
    assert warm_start.start_paths(problem) == at_clearance
    assert len(at_clearance) == 2  # over the box and under it
    assert at_clearance[0].length == pytest.approx(shortest_path(problem.scenario).length, rel=1e-12)


def _field(count: int, seed: int) -> list[shapely.Polygon]:
    """Pentagons and boxes on a jittered grid in the box, some overlapping (merged into non-convex parts)."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(count))
    out = []
    for k in range(count):
        centre = (np.array([k % side, k // side]) + rng.uniform(0.2, 0.8, 2)) * (9.0 / side) + 0.5
        radius = (9.0 / side) * rng.uniform(0.2, 0.55)
        if k % 3:
            angles = rng.uniform(0, 2 * np.pi) + np.arange(5) * 2 * np.pi / 5
            out.append(shapely.Polygon(centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])))
        else:
            out.append(shapely.box(*(centre - radius), *(centre + radius * 0.7)))
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_no_segment_longer_than_its_occlusion_length_is_free(seed) -> None:
    """Every segment from a node that passes its sector's length is blocked (shapely: it meets the region
    shrunk by the hair) or leaves the bounds; and the lengths block something (they are not all the walls)."""
    from curveplan.occlusion import SECTORS, sector

    region = Region.of(_field(60, seed), 0.02, 1e-3)
    extent = math.hypot(10, 10)
    vis = Visibility(region, np.array([0.1, 0.2]), np.array([9.9, 9.8]), BOX, extent)
    nodes = vis.nodes
    rng = np.random.default_rng(seed)
    a = rng.integers(0, len(nodes), 3000)
    b = rng.integers(0, len(nodes), 3000)
    a, b = a[a != b], b[a != b]
    d = nodes[b] - nodes[a]
    length = np.hypot(d[:, 0], d[:, 1])
    limit = vis.occlusion.lengths(a)[np.arange(len(a)), sector(d[:, 0], d[:, 1])]
    beyond = length > limit
    assert beyond.sum() > 100
    blocked = shapely.intersects(shapely.buffer(region.geometry, -HAIR * extent),
                                 shapely.linestrings(np.stack([nodes[a[beyond]], nodes[b[beyond]]], axis=1)))
    assert blocked.all()
    assert SECTORS == vis.occlusion.lengths(a[:1]).shape[1]


def test_the_occlusion_filter_keeps_the_pair_by_pair_graph(monkeypatch) -> None:
    """With the occlusion filter on every graph, a field's graph is still the pair-by-pair one."""
    from curveplan import visibility

    monkeypatch.setattr(visibility, "OCCLUSION_NODES", 0)
    monkeypatch.setattr(visibility, "OCCLUSION_GAIN", 0.0)
    region = Region.of(_field(30, 2), 0.02, 1e-3)
    extent = math.hypot(10, 10)
    vis = Visibility(region, np.array([0.1, 0.2]), np.array([9.9, 9.8]), BOX, extent)
    want = all_pairs_edges(vis, extent)
    graph = vis.graph()
    assert list(zip(graph.i.tolist(), graph.j.tolist())) == want


def _circles(count: int, seed: int) -> list[shapely.Polygon]:
    """Circles' polygons of 24 vertices on a jittered grid in the box (narrow tangent arcs: 15 degrees)."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(count))
    grid = np.column_stack([np.arange(count) % side, np.arange(count) // side])
    centres = grid + rng.uniform(0.25, 0.75, (count, 2))
    return [shapely.Point(c).buffer(rng.uniform(0.1, 0.3) * 9.0 / side, quad_segs=6)
            for c in centres * (9.0 / side) + 0.5]


def test_the_pairs_by_direction_buckets_give_the_pair_by_pair_graph(monkeypatch) -> None:
    """Among circles' polygons the pairs are enumerated by direction buckets (each pair in its direction's
    bucket, among the nodes whose tangent arc meets it, each node against those in its band across the
    bucket's direction): the same edges as pair by pair, and for a finite reach the same edges in the same
    order as all against all."""
    from curveplan import tangents, visibility

    monkeypatch.setattr(visibility, "DIRECTION_NODES", 0)
    monkeypatch.setattr(tangents, "GROUP_PAIRS", 0)
    region = Region.of(_circles(9, 3), 0.05, 1e-3)
    extent = math.hypot(10, 10)
    start, goal = np.array([0.1, 0.2]), np.array([9.9, 9.8])
    vis = Visibility(region, start, goal, BOX, extent)
    groups = vis._direction_groups(np.arange(len(vis.nodes)), math.inf)
    assert len(groups) > 1 and sum(g.size ** 2 for g, _, _ in groups) < len(vis.nodes) ** 2 / 2
    graph = vis.graph()
    assert list(zip(graph.i.tolist(), graph.j.tolist())) == all_pairs_edges(vis, extent)
    reach = 1.05 * float(np.hypot(*(goal - start)))
    near = Visibility(region, start, goal, BOX, extent).graph(reach)
    monkeypatch.setattr(visibility, "DIRECTION_NODES", 10**9)
    dense = Visibility(region, start, goal, BOX, extent).graph(reach)
    assert near.i.size > 100 and np.array_equal(near.i, dense.i) and np.array_equal(near.j, dense.j)


def test_grid_discs_only_inside_components_their_own_discs_leave_mostly_uncovered() -> None:
    """A city block (a large U) gets discs on a grid inside it; a circle, whose anchor's disc covers most of
    it, gets none beyond its anchor's and its probe's."""
    block = shapely.Polygon([(1, 1), (6, 1), (6, 6), (5, 6), (5, 2), (2, 2), (2, 6), (1, 6)])
    circle = shapely.Point(8.0, 8.0).buffer(1.0, quad_segs=16)
    region = Region.of([block, circle], 0.0, 1e-3)
    vis = Visibility(region, np.array([0.2, 0.2]), np.array([9.8, 9.8]), BOX, math.hypot(10, 10))
    in_block = shapely.contains_xy(block, vis.centres[:, 0], vis.centres[:, 1])
    in_circle = shapely.contains_xy(circle, vis.centres[:, 0], vis.centres[:, 1])
    assert in_block.sum() > 20 and in_circle.sum() <= 2 and (in_block | in_circle).all()


def test_a_graph_with_an_end_inside_an_obstacle_is_still_the_pair_by_pair_graph() -> None:
    """With start inside a grown obstacle (a warm start's margin closing it in) the sure block is built only
    when a graph is asked for, and that graph is the pair-by-pair one (no edge leaves the start)."""
    region = Region.of(_field(12, 4), 0.05, 1e-3)
    extent = math.hypot(10, 10)
    inside = shapely.get_coordinates(shapely.point_on_surface(region.parts[0]))[0]
    vis = Visibility(region, inside, np.array([9.9, 9.8]), BOX, extent)
    assert vis.blocked_ends
    graph = vis.graph()
    want = all_pairs_edges(vis, extent)
    assert list(zip(graph.i.tolist(), graph.j.tolist())) == want and not any(a == 0 for a, _ in want)


def test_the_detour_searches_together_are_each_layered_search_by_bellman_ford() -> None:
    """The detour searches of several tuples of components in one Dijkstra (``_Detours.solve_all``): for
    each tuple, the length of the shortest path to the goal in every layer of signature values on it is the
    one Bellman-Ford finds in the layered graph built here edge by edge (its own rays), every path found
    has its layer's signature on the tuple, and no layer is missed or found beyond the reach."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import shortest_path as csgraph_shortest_path

    from curveplan.homotopy import _Detours

    shapes = [((2.0, 3.0), (3.5, 3.2), (2.6, 6.5)), ((5.0, 5.5), (6.4, 4.8), (5.8, 8.0)),
              ((7.2, 2.0), (8.3, 2.4), (7.6, 5.2)), ((4.0, 1.0), (5.0, 1.2), (4.4, 2.6))]
    vis = Visibility(Region.of([shapely.Polygon(v) for v in shapes]), np.array([0.5, 4.5]), np.array([9.5, 5.0]),
                     BOX, math.hypot(10, 10))
    graph = vis.graph(math.inf)
    first = shortest_path(scene(*(Polygon(vertices=v) for v in shapes), start=(0.5, 4.5), goal=(9.5, 5.0)))
    reach = 1.4 * first.length
    search = _Detours(graph, reach)
    asked = [(0,), (2,), (0, 1), (1, 3), (2, 3)]
    points = graph.nodes[search.keep]
    for comps, found in zip(asked, search.solve_all(asked)):
        m, n = len(comps), search.size
        layers = list(itertools.product((-1, 0, 1), repeat=m))
        index = {layer: i for i, layer in enumerate(layers)}
        rows, cols, weights = [], [], []
        for u, w, weight in zip(search.u, search.w, search.weight):
            cross = [_ray(points[u], points[w], graph.anchors[c]) for c in comps]
            for layer in layers:
                after = tuple(s + c for s, c in zip(layer, cross))
                if max(map(abs, after)) <= 1:
                    rows.append(index[layer] * n + u)
                    cols.append(index[after] * n + w)
                    weights.append(weight)
        matrix = coo_matrix((weights, (rows, cols)), shape=(len(layers) * n, len(layers) * n)).tocsr()
        dist = csgraph_shortest_path(matrix, method="BF", indices=index[(0,) * m] * n + search.start)
        want = {layer: dist[i * n + search.goal] for i, layer in enumerate(layers)
                if dist[i * n + search.goal] <= reach * (1 + 1e-9)}
        got = {tuple(path.signature[c] for c in comps): path.length for path in found}
        assert len(got) == len(found) == len(want) > 1
        assert got == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("chunk", [7, 1 << 16], ids=["many-chunks", "one-chunk"])
def test_the_detours_signatures_in_chunks_are_each_paths_own(chunk, monkeypatch) -> None:
    """The signatures of the detours' paths, computed several paths at a time (in chunks of at most
    ``homotopy._CHUNK`` entries), are each path's own signed ray crossings (this file's own rays)."""
    from curveplan import homotopy

    monkeypatch.setattr(homotopy, "_CHUNK", chunk)
    rng = np.random.default_rng(5)
    nodes, anchors = rng.uniform(0, 10, (60, 2)), rng.uniform(0, 10, (9, 2))
    search = homotopy._Detours.__new__(homotopy._Detours)
    search.graph = type("Graph", (), {"nodes": nodes, "anchors": anchors})()
    paths = [rng.choice(60, size=int(rng.integers(2, 12)), replace=False) for _ in range(40)]
    want = [tuple(sum(_ray(nodes[p], nodes[q], c) for p, q in zip(path[:-1], path[1:])) for c in anchors)
            for path in paths]
    assert search._signatures(paths) == want
