"""pieces_violate (the continuous test's primitive) and the grid broad phase, against independent references:
whether shapely's distance from each segment, as a LineString, to each obstacle's exact geometry (a circle as a
fine buffer, whose error is allowed for) is within the radius (shapely's dwithin)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from test_checkers import BACKENDS, build, obstacle, reference_geometry, scenarios

from curveplan_builtins.checkers._broad import BoxGrid

SETTINGS = settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: how far a backend may say True beyond the radius: fcl's GJK margin; the buffered circles' error
TOLERANCE = {"analytic": 1e-9, "shapely": 1e-9, "fcl": 1e-6}
CIRCLE_ERROR = 1e-6  # buffer(quad_segs=1024) of a radius <= 1 lies within 1.2e-6 inside the circle


def _geometries(obstacles: list[dict]) -> list[shapely.Geometry]:
    """Each obstacle's exact geometry, a circle as a fine buffer; prepared (for dwithin)."""
    out = []
    for ob in obstacles:
        if ob["kind"] == "rectangle":
            geom = shapely.box(ob["x"][0], ob["y"][0], ob["x"][1], ob["y"][1])
        elif ob["kind"] == "polygon":
            geom = shapely.Polygon(ob["vertices"])
        else:
            geom = shapely.Point(ob["center"]).buffer(ob["radius"], quad_segs=1024)
        shapely.prepare(geom)
        out.append(geom)
    return out


def within(geoms: list[shapely.Geometry], a: np.ndarray, b: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Whether each segment a -> b lies within *distance* (m, P) of each geometry (P, m, N): shapely's distance
    between the segment, as a LineString (a point where a = b), and the geometry is at most that (shapely's
    dwithin, which on a prepared geometry searches its edges by an index: on the circles' 4096 edges, which
    shapely.distance tries one by one, some 50 times faster). False where *distance* is negative."""
    P, N = a.shape[:2]
    lines = shapely.linestrings(np.stack([a, b], axis=-2).reshape(-1, 2, 2)).reshape(P, N)
    lines = np.where(np.all(a == b, axis=-1), shapely.points(a), lines)  # dwithin is False for a degenerate line
    out = [shapely.dwithin(geom, lines, np.maximum(d, 0.0)[:, None]) & (d >= 0.0)[:, None]
           for geom, d in zip(geoms, distance)]
    return np.stack(out, axis=1) if out else np.zeros((P, 0, N), dtype=bool)


def check(obstacles: list[dict], a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> None:
    geoms = _geometries(obstacles)
    circle = np.array([ob["kind"] == "circle" for ob in obstacles], dtype=bool)[:, None]  # (m, 1)
    # never False within the radius (a circle's buffer lies inside it: its distances are up to the error
    # too large, so the certain violations are those within the radius less that error)
    must = within(geoms, a, b, radius[None] - np.where(circle, CIRCLE_ERROR, 0.0))
    for be in BACKENDS:
        got = build(obstacles, be).model.pieces_violate(a, b, radius)
        assert got.shape == must.shape and got.dtype == bool, be
        assert not np.any(must & ~got), f"{be}: False within the radius at {np.argwhere(must & ~got)[:3].tolist()}"
        may = within(geoms, a, b, np.broadcast_to(radius + TOLERANCE[be], (len(geoms), len(radius))))
        assert not np.any(got & ~may), f"{be}: True beyond the radius at {np.argwhere(got & ~may)[:3].tolist()}"


# random routes of random populations: points drawn as arrays, so that a failure shrinks
segments = hnp.arrays(np.float64, st.tuples(st.integers(1, 3), st.integers(1, 40), st.just(2)),
                      elements=st.floats(-1.0, 11.0, width=32))


@SETTINGS
@given(scenarios, segments, st.data())
def test_pieces_violate_matches_shapely(obstacles, a, data):
    P, N = a.shape[:2]
    step = data.draw(hnp.arrays(np.float64, a.shape, elements=st.floats(-1.0, 1.0, width=32)))
    b = a + step * data.draw(st.sampled_from([0.0, 0.05, 1.0]))  # zero-length, chord-like and long segments
    radius = data.draw(hnp.arrays(np.float64, (P,), elements=st.sampled_from([0.0, 1e-3, 0.05, 0.7])))
    check(obstacles, a, b, radius)


def _boundary_points(obstacles: list[dict]) -> np.ndarray:
    """Points near the obstacles' vertices, edge midpoints and box corners, 3e-9 and 1e-8 off them: where a
    raster's or a grid's cell is decided by rounding (their margins are 1e-9 of the scene's size)."""
    pts = []
    for ob in obstacles:
        if ob["kind"] == "circle":
            (cx, cy), r = ob["center"], ob["radius"]
            angle = np.linspace(0.0, 2.0 * np.pi, 9)[:-1]
            pts += [[cx - r, cy - r], [cx + r, cy + r], [cx - r, cy + r], [cx + r, cy - r]]
            pts += np.column_stack([cx + r * np.cos(angle), cy + r * np.sin(angle)]).tolist()
            continue
        geom = reference_geometry(ob)
        xmin, ymin, xmax, ymax = geom.bounds
        ring = np.asarray(geom.exterior.coords)[:-1]
        pts += [[xmin, ymin], [xmax, ymax], [xmin, ymax], [xmax, ymin]]
        pts += ring.tolist() + ((ring + np.roll(ring, -1, axis=0)) / 2.0).tolist()
    pts = np.asarray(pts)
    return np.concatenate([pts + offset for offset in ([3e-9, 3e-9], [-3e-9, 3e-9], [1e-8, -1e-8], [-1e-8, -1e-8])])


def _off_the_boundary(ob: dict, pts: np.ndarray) -> np.ndarray:
    """Whether each point lies farther than 1e-9 from the obstacle's boundary (not dwithin 1e-9 of the
    prepared boundary: distance > 1e-9, its edges found by an index)."""
    if ob["kind"] == "circle":
        return np.abs(np.hypot(pts[:, 0] - ob["center"][0], pts[:, 1] - ob["center"][1]) - ob["radius"]) > 1e-9
    boundary = reference_geometry(ob).boundary
    shapely.prepare(boundary)
    return ~shapely.dwithin(boundary, shapely.points(pts), 1e-9)


#: 17-30 obstacles: more than _broad.BRUTE_MAX, so the point test goes through the raster and the pieces
#: through the grid, where the few obstacles above do not
many = st.lists(obstacle, min_size=17, max_size=30)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(many, st.data())
def test_among_many_obstacles_the_point_test_and_the_pieces_match_shapely(obstacles, data):
    rng = np.random.default_rng(data.draw(st.integers(0, 1000)))
    pts = np.concatenate([rng.uniform(-1.0, 11.0, (4000, 2)), _boundary_points(obstacles)])
    exact = np.stack([shapely.intersects_xy(reference_geometry(ob), pts[:, 0], pts[:, 1])
                      if ob["kind"] != "circle" else
                      np.hypot(pts[:, 0] - ob["center"][0], pts[:, 1] - ob["center"][1]) <= ob["radius"]
                      for ob in obstacles])
    # the paper's tests and shapely's predicate may differ by rounding on a boundary, nowhere else
    sure = np.stack([_off_the_boundary(ob, pts) for ob in obstacles])
    few = slice(4000, None)  # the boundary points alone: fewer than RASTER_MIN_POINTS, tested on the grid's pairs
    for be in ("analytic", "shapely"):
        model = build(obstacles, be).model
        got_few = model.inside(pts[None, few])[0]
        got = model.inside(pts[None])[0]  # through the raster
        assert np.array_equal(got_few, got[:, few]), be
        assert np.array_equal(got[sure], exact[sure]), f"{be}: {np.count_nonzero(got[sure] != exact[sure])} differ"
    a = rng.uniform(-1.0, 11.0, (3, 200, 2))
    check(obstacles, a, a + rng.normal(0.0, 0.05, a.shape), np.array([0.0, 1e-3, 0.3]))


@SETTINGS
@given(obstacle, st.data())
def test_pieces_inside_an_obstacle_violate_it(ob, data):
    """Segments wholly inside an obstacle, far from its boundary, violate it at radius 0."""
    poly = (shapely.box(ob["x"][0], ob["y"][0], ob["x"][1], ob["y"][1]) if ob["kind"] == "rectangle"
            else shapely.Polygon(ob["vertices"]) if ob["kind"] == "polygon"
            else shapely.Point(ob["center"]).buffer(ob["radius"], quad_segs=256))
    core = poly.buffer(-0.01)
    assume(not core.is_empty)
    t = data.draw(hnp.arrays(np.float64, (2, 30), elements=st.floats(0.0, 1.0)))
    xmin, ymin, xmax, ymax = core.bounds
    pts = np.column_stack([xmin + t[0] * (xmax - xmin), ymin + t[1] * (ymax - ymin)])
    pts = pts[shapely.contains_xy(core, pts[:, 0], pts[:, 1])]
    assume(len(pts) >= 2)
    a, b = pts[None, :-1], pts[None, 1:]
    inside = shapely.contains(core, shapely.linestrings(np.stack([a[0], b[0]], axis=1)))
    for be in BACKENDS:
        got = build([ob], be).model.pieces_violate(a, b, np.zeros(1))[0, 0]
        assert got[inside].all(), be


def test_zero_obstacles_and_per_route_radii():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.0, 10.0, (4, 50, 2))
    b = a + rng.normal(0.0, 0.1, a.shape)
    for be in BACKENDS:
        got = build([], be).model.pieces_violate(a, b, np.full(4, 0.5))
        assert got.shape == (4, 0, 50)
    # the same segment near a circle: violates for the route whose radius reaches it only
    circle = {"kind": "circle", "center": [5.0, 5.0], "radius": 1.0}
    a = np.tile([[[3.0, 6.5]]], (2, 1, 1))
    b = np.tile([[[7.0, 6.5]]], (2, 1, 1))  # distance 0.5 from the disc
    for be in BACKENDS:
        got = build([circle], be).model.pieces_violate(a, b, np.array([0.49, 0.51]))
        assert got[:, 0, 0].tolist() == [False, True], be


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(0, 30), st.just(4)), elements=st.floats(0.0, 10.0, width=32)),
       hnp.arrays(np.float64, st.tuples(st.integers(0, 60), st.just(4)), elements=st.floats(-2.0, 12.0, width=32)),
       st.floats(0.0, 3.0))
def test_box_grid_finds_exactly_the_overlapping_pairs(stored, queries, size):
    """Every overlapping (query, box) pair once, and nothing else, against a brute-force comparison; the
    grid path (more than 16 boxes) and wide queries (covering more cells than there are boxes) included."""
    boxes = np.column_stack([np.minimum(stored[:, 0], stored[:, 1]), np.maximum(stored[:, 0], stored[:, 1]),
                             np.minimum(stored[:, 2], stored[:, 3]), np.maximum(stored[:, 2], stored[:, 3])])
    boxes[:, [1, 3]] = np.minimum(boxes[:, [1, 3]], boxes[:, [0, 2]] + size)
    lo = np.column_stack([queries[:, 0], queries[:, 2]])
    hi = lo + np.abs(queries[:, [1, 3]] - queries[:, [0, 2]]) * np.array([[size, 1.0]])
    q, e = BoxGrid(boxes).pairs(lo, hi)
    expected = {(i, j) for i in range(len(lo)) for j in range(len(boxes))
                if lo[i, 0] <= boxes[j, 1] and hi[i, 0] >= boxes[j, 0] and lo[i, 1] <= boxes[j, 3]
                and hi[i, 1] >= boxes[j, 2]}
    got = list(zip(q.tolist(), e.tolist()))
    assert len(got) == len(set(got))
    assert set(got) == expected


@pytest.mark.parametrize("backend", BACKENDS)
def test_within_is_the_distance_test(backend):
    """within (through pieces_violate) answers what the distance says: distance <= margin."""
    rng = np.random.default_rng(4)
    obstacles = [{"kind": "circle", "center": [3.0, 3.0], "radius": 1.0},
                 {"kind": "rectangle", "x": [6.0, 8.0], "y": [1.0, 3.0]},
                 {"kind": "polygon", "vertices": [[2.0, 6.0], [5.0, 6.5], [3.0, 9.0]]}]
    model = build(obstacles, backend).model
    pts = rng.uniform(0.0, 10.0, (3, 400, 2))
    d = model.distance(pts, pts)
    got = model.within(pts, 0.3)
    clear = np.abs(d - 0.3) > TOLERANCE[backend]
    assert np.array_equal(got[clear], (d <= 0.3)[clear])
    assert 0 < got.sum() < got.size
