"""The analytic, shapely and fcl checkers against each other and against independent references (shapely's own
distance, hand-computed clearances, sample positions computed by hand)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import fcl  # noqa: F401 - required: a broken install fails here, it is not skipped
import numpy as np
import pytest
import shapely
import trimesh  # noqa: F401 - required: a broken install fails here, it is not skipped
from conftest import builtin_plugins
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import curveplan
from curveplan import Checker, InapplicableError, Obstacle, Scenario

BACKENDS = ("analytic", "shapely", "fcl")
SETTINGS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def config(obstacles: list[dict], backend: str, *, start=(0.0, 0.0), goal=(10.0, 10.0), clearance: float = 0.0,
           test: str = "continuous") -> dict:
    # bounds a unit beyond start and goal: the continuous test treats them as a wall
    return {"scenario": {"bounds": [-1, 11, -1, 11], "start": list(start), "goal": list(goal), "obstacles": obstacles},
            "checker": {"backend": backend, "test": test}, "optimizer": {"name": "ga"},
            "objective": {"clearance": clearance}}


def build(obstacles: list[dict], backend: str, **kw: Any) -> curveplan.RouteProblem:
    """The problem of :func:`config` on the built-in plugins (one manager for all: hypothesis examples build
    a problem per backend each)."""
    return curveplan.build_problem(curveplan.load_config(config(obstacles, backend, **kw), plugins=builtin_plugins()))


def reference_geometry(ob: dict) -> shapely.Geometry:
    """The obstacle as an independent shapely geometry (a circle as its centre, handled by the callers)."""
    if ob["kind"] == "rectangle":
        return shapely.box(ob["x"][0], ob["y"][0], ob["x"][1], ob["y"][1])
    if ob["kind"] == "polygon":
        return shapely.Polygon(ob["vertices"])
    return shapely.Point(ob["center"])


def reference_distance(ob: dict, geoms: np.ndarray) -> np.ndarray:
    d = shapely.distance(reference_geometry(ob), geoms)
    return np.maximum(d - ob["radius"], 0.0) if ob["kind"] == "circle" else d


def near_boundary(ob: dict, x: np.ndarray, y: np.ndarray, reach: float, geoms: np.ndarray | None = None) -> np.ndarray:
    """Whether points (x, y) lie within *reach* of the obstacle's boundary (distance <= reach: dwithin on the
    prepared boundary, which finds its edges by an index); *geoms*: the same points as shapely points, when the
    caller has them already."""
    if ob["kind"] == "circle":
        return np.abs(np.hypot(x - ob["center"][0], y - ob["center"][1]) - ob["radius"]) <= reach
    boundary = reference_geometry(ob).boundary
    shapely.prepare(boundary)
    return shapely.dwithin(boundary, shapely.points(x, y) if geoms is None else geoms, reach)


# -- strategies: obstacles inside [1, 9]^2 so that start (0, 0) and goal (10, 10) stay free ----------------

coord = st.floats(1.5, 8.5)


@st.composite
def rectangles(draw):
    x0, y0 = draw(coord), draw(coord)
    w, h = draw(st.floats(0.05, 2.0)), draw(st.floats(0.05, 2.0))
    return {"kind": "rectangle", "x": [x0, min(x0 + w, 9.0)], "y": [y0, min(y0 + h, 9.0)]}


@st.composite
def circles(draw):
    return {"kind": "circle", "center": [draw(coord), draw(coord)], "radius": draw(st.floats(0.05, 1.0))}


@st.composite
def triangles(draw):
    pts = draw(st.lists(st.tuples(st.floats(1.0, 9.0), st.floats(1.0, 9.0)), min_size=3, max_size=3))
    (ax, ay), (bx, by), (cx, cy) = pts
    if abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax)) < 0.05:
        pts = [(ax, ay), (ax + 1.0, ay), (ax, ay + 1.0) if ay < 8 else (ax, ay - 1.0)]
    return {"kind": "polygon", "vertices": [list(p) for p in pts]}


@st.composite
def star_polygons(draw):
    """Simple non-convex polygons: star-shaped, vertices at increasing angles with alternating radii."""
    k = draw(st.integers(5, 12))
    cx, cy = draw(st.floats(2.5, 7.5)), draw(st.floats(2.5, 7.5))
    radii = draw(st.lists(st.floats(0.3, 1.5), min_size=k, max_size=k))
    jitter = draw(st.lists(st.floats(0.0, 0.8), min_size=k, max_size=k))
    angles = (np.arange(k) + np.asarray(jitter)) * 2.0 * math.pi / k
    verts = [[cx + r * (0.4 if j % 2 else 1.0) * math.cos(a), cy + r * (0.4 if j % 2 else 1.0) * math.sin(a)]
             for j, (r, a) in enumerate(zip(radii, angles))]
    return {"kind": "polygon", "vertices": verts}


obstacle = st.one_of(rectangles(), circles(), triangles(), star_polygons())
scenarios = st.lists(obstacle, min_size=1, max_size=4)


def problems(obstacles: list[dict], **kw) -> dict[str, curveplan.RouteProblem]:
    return {be: build(obstacles, be, **kw) for be in BACKENDS}


# -- differential ------------------------------------------------------------------------------------------

#: The fixed cloud of test points; hypothesis varies the scenes, so that a failure shrinks to a small scene.
#: Ordered in strips of height 0.1, left to right in each, as the samples of a route come: a checker's broad
#: phase over runs of consecutive points (fcl's) then culls as it does for routes, instead of meeting every
#: obstacle with every run of a scattered cloud (which cost fcl 1.5 s per scene). The same points either way.
_cloud = np.random.default_rng(0).uniform(0.0, 10.0, (100_000, 2))
CLOUD = _cloud[np.lexsort((_cloud[:, 0], np.floor(_cloud[:, 1] * 10.0)))]
#: CLOUD as shapely points, built once.
CLOUD_GEOMS = shapely.points(CLOUD)
#: fcl answers for every FCL_STRIDE-th point of the cloud only (the other backends for all of them).
FCL_STRIDE = 10


@SETTINGS
@given(scenarios)
def test_backends_agree_on_inside(obstacles):
    pts = CLOUD
    tol = 1e-4 * math.hypot(10, 10)
    near = np.zeros(len(pts), dtype=bool)
    for ob in obstacles:
        near |= near_boundary(ob, pts[:, 0], pts[:, 1], tol, CLOUD_GEOMS)
    keep = pts[~near][None]
    # Reference: shapely's own predicate on independently built geometries (a disc by its radius).
    expected = np.stack([
        (np.hypot(keep[0, :, 0] - ob["center"][0], keep[0, :, 1] - ob["center"][1]) <= ob["radius"])
        if ob["kind"] == "circle" else shapely.intersects_xy(reference_geometry(ob), keep[0, :, 0], keep[0, :, 1])
        for ob in obstacles])
    for be, pr in problems(obstacles).items():
        # fcl, the slowest by far (a collision query per convex piece and run of points), on every tenth point:
        # 10,000 points per scene still meet every obstacle's inside, outside and boundary band
        step = FCL_STRIDE if be == "fcl" else 1
        got, want = pr.model.inside(keep[:, ::step])[0], expected[:, ::step]
        assert got.shape == want.shape
        assert np.array_equal(got, want), f"{be}: {np.count_nonzero(got != want)} points differ"


@SETTINGS
@given(scenarios, hnp.arrays(float, (12, 4), elements=st.floats(0.0, 10.0)))
def test_backends_agree_on_verify_and_clearance(obstacles, X):
    built = problems(obstacles)
    results = {be: pr.verify(X) for be, pr in built.items()}
    ok_ref, clear_ref = results["analytic"]
    for be, (ok, clear) in results.items():
        assert np.allclose(clear, clear_ref, atol=1e-4 * math.hypot(10, 10)), be
        close = np.abs(clear_ref - built[be].tolerance) < 1e-4  # on the verification threshold
        assert np.array_equal(ok[~close], ok_ref[~close]), be


@SETTINGS
@given(obstacle, hnp.arrays(float, (3, 150, 2), elements=st.floats(-1.0, 11.0)),
       hnp.arrays(float, (3, 150, 2), elements=st.floats(-3.0, 3.0)), st.booleans())
def test_segment_distance_matches_shapely(ob, a, step, points_only):
    b = a if points_only else a + step
    geoms = (shapely.points(a.reshape(-1, 2)) if points_only
             else shapely.linestrings(np.stack([a, b], axis=-2).reshape(-1, 2, 2)))
    expected = reference_distance(ob, geoms).reshape(3, 150)
    for be, pr in problems([ob]).items():
        got = pr.model.distance(a, b)
        assert got.shape == (3, 1, 150)
        assert np.allclose(got[:, 0], expected, atol=1e-9), f"{be}: max error {np.abs(got[:, 0] - expected).max()}"
        assert np.all(got[:, 0] <= expected + 1e-9), be  # never larger than the true distance


def test_analytic_clearance_is_the_smallest_of_all_segment_distances(mixed):
    """The analytic clearance measures only the (segment, obstacle) pairs whose boxes' distance can beat the
    route's best so far: it must still be the minimum over every pair, exactly. Short random polylines around
    one obstacle of each kind, many inside the obstacles' boxes but clear of them (where the box bound says
    little), others crossing them."""
    problem = curveplan.build_problem({**mixed, "checker": {"backend": "analytic"}})
    rng = np.random.default_rng(0)
    polylines = rng.uniform(1.0, 9.0, (400, 1, 2)) + np.cumsum(rng.normal(0.0, 0.3, (400, 8, 2)), axis=1)
    full = problem.model.distance(polylines[:, :-1], polylines[:, 1:]).min(axis=(1, 2))
    got = problem.model.clearance(polylines)
    assert np.count_nonzero((full > 0) & (full < 0.5)) >= 50 and np.count_nonzero(full == 0) >= 50
    np.testing.assert_array_equal(got, full)


# -- hand-built cases ---------------------------------------------------------------------------------------

def straight(start, goal) -> np.ndarray:
    """Decision variables of the cubic Bezier whose control points lie evenly on the segment: x(t) is linear."""
    s, g = np.asarray(start, float), np.asarray(goal, float)
    return np.concatenate([s + (g - s) / 3.0, s + 2.0 * (g - s) / 3.0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_thin_wall_between_samples_passes_the_samples_test_not_the_continuous_one(backend):
    start, goal = (0.0, 5.0), (10.0, 5.0)
    x = 10.0 * np.arange(700) / 699.0  # the 700 sample positions of the straight route
    j = 349
    assert x[j + 1] - x[j] > 0.012
    wall = {"kind": "rectangle", "x": [x[j] + 0.002, x[j] + 0.012], "y": [2.0, 8.0]}  # width 0.01
    X = straight(start, goal)
    samples = build([wall], backend, start=start, goal=goal, test="samples")
    assert np.allclose(samples.family.points(X)[0, :, 0], x)
    assert samples.evaluate(X).feasible[0]
    ok, clear = samples.verify(X)
    assert not ok[0] and clear[0] == 0.0
    ev = build([wall], backend, start=start, goal=goal).assess(X)
    assert ev.test == "continuous" and not ev.feasible[0] and not ev.continuous_feasible[0]
    assert ev.samples_feasible[0] and not ev.verified[0] and ev.per_obstacle[0].tolist() == [False]


@pytest.mark.parametrize("backend", BACKENDS)
def test_clearance_to_circle_and_rectangle_corner(backend):
    circle = {"kind": "circle", "center": [5.0, 7.0], "radius": 1.0}
    pr = build([circle], backend, start=(0.0, 5.0), goal=(10.0, 5.0))
    ok, clear = pr.verify(straight((0.0, 5.0), (10.0, 5.0)))
    assert ok[0] and clear[0] == pytest.approx(1.0, abs=1e-9)
    corner = {"kind": "rectangle", "x": [6.0, 8.0], "y": [1.0, 4.0]}
    pr = build([corner], backend)
    ok, clear = pr.verify(straight((0.0, 0.0), (10.0, 10.0)))
    assert ok[0] and clear[0] == pytest.approx(math.sqrt(2.0), abs=1e-9)  # corner (6, 4) to the line y = x


@pytest.mark.parametrize("backend", BACKENDS)
def test_required_clearance_is_enforced(backend):
    circle = {"kind": "circle", "center": [5.0, 7.0], "radius": 1.0}  # the route passes at distance 1
    X = straight((0.0, 5.0), (10.0, 5.0))
    for d, expect in ((0.5, True), (0.99, True), (1.01, False), (1.5, False)):
        pr = build([circle], backend, start=(0.0, 5.0), goal=(10.0, 5.0), clearance=d)
        assert pr.evaluate(X).feasible[0] == expect, d
        assert pr.verify(X)[0][0] == expect, d


# -- kinds ---------------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Ellipse(Obstacle):
    """A curve-bounded kind the backends have no special case for."""

    name: ClassVar[str] = "ellipse"
    center: tuple[float, ...] = (5.0, 5.0)
    axes: tuple[float, ...] = (2.0, 1.0)

    def outline(self, tolerance: float) -> np.ndarray:
        t = np.linspace(0.0, 2.0 * math.pi, 2000, endpoint=False)
        return np.column_stack([self.center[0] + self.axes[0] * np.cos(t), self.center[1] + self.axes[1] * np.sin(t)])


@dataclasses.dataclass(frozen=True)
class Blob(Obstacle):
    """A kind with no outline at all."""

    name: ClassVar[str] = "blob"


def checker(name: str) -> Checker:
    return curveplan.get_plugin_manager(autoload=False).checkers.get(name)()


@dataclasses.dataclass(frozen=True)
class ExactEllipse(Ellipse):
    """The ellipse with its exact test, and a coarse outline (40 vertices) that the test must beat."""

    name: ClassVar[str] = "exact-ellipse"

    def outline(self, tolerance: float) -> np.ndarray:
        t = np.linspace(0.0, 2.0 * math.pi, 40, endpoint=False)
        return np.column_stack([self.center[0] + self.axes[0] * np.cos(t), self.center[1] + self.axes[1] * np.sin(t)])

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return ((x - self.center[0]) / self.axes[0]) ** 2 + ((y - self.center[1]) / self.axes[1]) ** 2 <= 1.0


class _EllipsePlugin:
    @curveplan.hookimpl
    def curveplan_register_obstacle_kinds(self) -> list[type[Obstacle]]:
        return [Ellipse, ExactEllipse]


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_new_kind_from_a_plugin_runs_under_every_checker(backend):
    """A kind from a plugin, known to no checker by name, is checked through its outline (analytic, shapely,
    fcl) and routes around it are planned and verified."""
    plugins = curveplan.get_plugin_manager(autoload=False, extra=[_EllipsePlugin()])
    cfg = config([{"kind": "ellipse", "center": [5.0, 5.0], "axes": [2.0, 1.0]}], backend)
    cfg["optimizer"] = {"name": "gwo", "population": 20, "iterations": 20, "seed": 3}
    problem = curveplan.build_problem(curveplan.load_config(cfg, plugins=plugins))
    pts = np.array([[[5.0, 5.0], [6.9, 5.0], [5.0, 5.9], [7.1, 5.0], [5.0, 6.2], [1.0, 1.0]]])
    assert problem.model.inside(pts)[0, 0].tolist() == [True, True, True, False, False, False]
    d = problem.model.distance(pts, pts)[0, 0]
    assert d[-1] == pytest.approx(math.dist((1, 1), (5 - 2 * 0.8944, 5 - 0.4472)), abs=0.05)
    assert np.all(d[:3] == 0.0)
    report = curveplan.run(curveplan.load_config(cfg, plugins=plugins))
    row = report.runs[0].to_dict()
    assert row["feasible"] and (row["verified"] or row["best_verified"]["verified"])


def test_analytic_uses_a_kind_s_exact_test_where_it_has_one():
    """Between the exact ellipse and its inscribed 40-gon the kind's own ``contains`` decides for analytic;
    shapely, which takes outlines only, sees the 40-gon."""
    scenario = Scenario("s", (0.0, 10.0, 0.0, 10.0), (0.0, 0.0), (10.0, 10.0), (ExactEllipse(),))
    t = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False) + math.pi / 40  # midway between outline vertices
    near = np.column_stack([5.0 + 1.995 * np.cos(t), 5.0 + 0.9975 * np.sin(t)])[None]  # just inside
    exact = ExactEllipse().contains(near[0, :, 0], near[0, :, 1])
    assert exact.all()
    assert checker("analytic").compile(scenario).inside(near)[0, 0].tolist() == exact.tolist()
    assert not checker("shapely").compile(scenario).inside(near)[0, 0].all()


def test_a_kind_without_an_outline_is_refused_by_every_checker():
    blob = Scenario("s", (0.0, 10.0, 0.0, 10.0), (0.0, 0.0), (10.0, 10.0), (Blob(),))
    for name in BACKENDS:
        with pytest.raises(InapplicableError, match="blob"):
            checker(name).compile(blob)


@pytest.mark.parametrize("backend", ["shapely", "fcl"])
def test_distances_to_curved_kinds_stay_within_half_the_tolerance(backend):
    """The continuous test is tight within tau only if a backend's distance undershoots the true one by at
    most tau / 2 (docs/checkers.md): shapely and fcl polygonize curve-bounded kinds at tau / 4 for that. The
    reference is the analytic checker's, which measures to a ring 50x finer (2e-5 of the obstacle's size)."""
    for name in ("paper/curve-two-lines", "paper/two-curves"):
        config = curveplan.load_config({"scenario": {"name": name}, "checker": {"backend": backend},
                                        "optimizer": {"name": "gwo"}})
        scenario = config.scenario
        tau = config.test_tolerance
        model = curveplan.build_problem(config).model
        exact = curveplan.build_problem({**config.resolved, "checker": {"backend": "analytic"}}).model
        rng = np.random.default_rng(5)
        lo, hi = scenario.lower, scenario.upper
        points = rng.uniform(lo, hi, (1, 4000, 2))
        reference = exact.distance(points, points)
        near = reference < 0.5  # where a polygon's chords matter
        assert near.sum() > 100
        # the backend on the points near the obstacles and every tenth of the others (fcl's distance costs
        # about 0.5 ms a point)
        keep = near.any(axis=1)[0] | (np.arange(points.shape[1]) % 10 == 0)
        points, reference = points[:, keep], reference[:, :, keep]
        d = model.distance(points, points)
        assert np.all(d <= reference + 1e-9)
        assert np.all(reference - d <= tau / 2 + 4e-5 * scenario.extent), (name, float((reference - d).max()), tau)


def test_fcl_convex_pieces_of_an_invalid_ring_keep_its_polygonal_parts():
    """A ring whose repair (shapely.make_valid) leaves a polygon and a collapsed spike: the spike holds
    nothing and is dropped; the square is convex and stays one piece of the same area."""
    from curveplan_builtins.checkers._fcl_common import convex_pieces

    spiked = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [0, 1], [-1, 1], [0, 1]], dtype=float)
    assert isinstance(shapely.make_valid(shapely.Polygon(spiked)), shapely.GeometryCollection)
    pieces = convex_pieces(spiked)
    assert len(pieces) == 1
    assert shapely.Polygon(pieces[0]).area == pytest.approx(4.0)
