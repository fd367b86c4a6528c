"""The curve-bounded obstacle kinds (curve-two-lines, two-curves) and the analytic checker's tests for them."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import shapely
from conftest import builtin_plugins

import curveplan
from curveplan.cli import main
from curveplan_builtins.checkers.analytic import OUTLINE_TOLERANCE
from curveplan_builtins.curve_regions import CurveTwoLines, TwoCurves, polygonize

FIG5 = {"curve": "0.007*x**3*sin(x) + 0.001*x**2*cos(x) + x", "a": (4.05, 3.4), "b": (11.6, 1.135),
        "c": (4.205288, 3.741634)}
FIG6 = {"upper": "-x*sin(x)**4 + 10*sin(x) + 5", "lower": "1.5*x*sin(x)**4 - 0.008*x**2",
        "a": (12.077404, -0.285049), "b": (13.511080, 7.277802)}
CASES = {"curve-two-lines": ("paper/curve-two-lines", CurveTwoLines, FIG5),
         "two-curves": ("paper/two-curves", TwoCurves, FIG6)}


def _model(name: str) -> curveplan.CollisionModel:
    config = {"scenario": {"name": CASES[name][0]}, "optimizer": {"name": "ga"}}
    return curveplan.build_problem(curveplan.load_config(config, plugins=builtin_plugins())).model


def _record(name: str) -> curveplan.Obstacle:
    _, cls, fields = CASES[name]
    return cls(**fields)


def _by_definition(ob: curveplan.Obstacle, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Membership by the kinds' definitions, independent of the paper's angle tests (their ``contains``):
    curve-two-lines between the lower line and min(upper line, f); two-curves between the curves."""
    if isinstance(ob, CurveTwoLines):
        (ax, ay), low, high = ob.a, *ob.slopes()
        with np.errstate(invalid="ignore"):
            return ((x >= ax) & (x <= ob.b[0]) & (y >= ay + low * (x - ax)) & (y <= ay + high * (x - ax))
                    & (y <= ob.expression(x)))
    assert isinstance(ob, TwoCurves)
    return (x >= ob.a[0]) & (x <= ob.b[0]) & (y <= ob.upper_expression(x)) & (y >= ob.lower_expression(x))


def test_the_kinds_are_registered() -> None:
    kinds = curveplan.get_plugin_manager(autoload=False).obstacle_kinds
    assert kinds.get("curve-two-lines") is CurveTwoLines and kinds.get("two-curves") is TwoCurves
    # the analytic checker knows neither by name: it runs their own exact test, the paper's angle test
    checker = curveplan.get_plugin_manager(autoload=False).checkers.get("analytic")
    assert not {"curve-two-lines", "two-curves"} & set(checker.kinds) and checker.accepts_outlines
    assert CurveTwoLines.has_contains() and TwoCurves.has_contains()


@pytest.mark.parametrize("name", sorted(CASES))
def test_analytic_inside_agrees_with_shapely_on_100000_points(name) -> None:
    ob = _record(name)
    tol = 1e-5
    poly = shapely.Polygon(ob.outline(tol))
    assert poly.is_valid
    xmin, xmax, ymin, ymax = ob.bbox()
    w, h = xmax - xmin, ymax - ymin
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(xmin - 0.2 * w, xmax + 0.2 * w, 100_000),
                           rng.uniform(ymin - 0.2 * h, ymax + 0.2 * h, 100_000)])
    analytic = _model(name).inside(pts[None])[0, 0]
    reference = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
    # The band within the polygonization tolerance of the boundary may come out either way.
    band = shapely.contains_xy(poly.buffer(2 * tol), pts[:, 0], pts[:, 1]) & ~shapely.contains_xy(
        poly.buffer(-2 * tol), pts[:, 0], pts[:, 1])
    assert band.mean() < 0.01
    assert 0.05 < reference.mean() < 0.95  # the sample really tests both sides
    np.testing.assert_array_equal(analytic[~band], reference[~band])
    # The kind's definition agrees with the paper's angle tests everywhere off the boundary.
    np.testing.assert_array_equal(_by_definition(ob, pts[:, 0], pts[:, 1])[~band], analytic[~band])


@pytest.mark.parametrize("name", sorted(CASES))
def test_outline_is_within_tolerance_and_bbox_holds_it(name) -> None:
    ob = _record(name)
    fine = ob.outline(1e-7)
    for tol in (1e-2, 1e-4):
        ring = ob.outline(tol)
        assert shapely.Polygon(ring).is_valid
        # Both rings' vertices lie on the boundary; the coarse ring's edges stay within tol of the fine one's
        # vertices (a one-sided Hausdorff distance, the side that can be large).
        coarse, finer = shapely.LinearRing(ring), shapely.LinearRing(fine)
        shapely.prepare(coarse)  # dwithin(d) is distance <= d; prepared, it finds the edges by an index
        shapely.prepare(finer)
        assert shapely.dwithin(coarse, shapely.points(fine), tol + 1e-6).all()
        assert shapely.dwithin(finer, shapely.points(ring), 1e-6).all()
    xmin, xmax, ymin, ymax = ob.bbox()
    ring = ob.outline(1e-6)
    assert (ring[:, 0] >= xmin).all() and (ring[:, 0] <= xmax).all()
    assert (ring[:, 1] >= ymin).all() and (ring[:, 1] <= ymax).all()


def test_polygonize_keeps_chords_within_tolerance() -> None:
    f = np.sin
    u = polygonize(f, 0.0, 10.0, 1e-4)
    x = np.linspace(0.0, 10.0, 200_001)
    chord = np.interp(x, u, f(u))
    assert np.abs(chord - f(x)).max() <= 1e-4


@pytest.mark.parametrize("name", sorted(CASES))
def test_records_pickle_and_round_trip_through_the_scenario_table(name) -> None:
    ob = _record(name)
    again = pickle.loads(pickle.dumps(ob))
    assert again == ob
    np.testing.assert_array_equal(again.outline(1e-3), ob.outline(1e-3))
    problem = curveplan.build_problem({"scenario": {"name": CASES[name][0]}, "optimizer": {"name": "ga"}})
    table = problem.scenario.to_dict()
    assert table["obstacles"][0]["kind"] == name
    assert curveplan.build_problem({"scenario": table, "optimizer": {"name": "ga"}}).scenario == problem.scenario


def _distance(polygon: shapely.Polygon, geoms: np.ndarray) -> np.ndarray:
    """``shapely.distance(geoms, polygon)`` for a polygon of many vertices (the 1e-8 outlines: some 85,000):
    0 where a geometry meets it (prepared, by an index), else the smallest distance to its boundary's edges
    found by an STRtree (GEOS's same exact distance; shapely.distance measures every edge)."""
    ring = np.asarray(polygon.exterior.coords)
    edges = shapely.STRtree(shapely.linestrings(np.stack([ring[:-1], ring[1:]], axis=1)))
    (which, _), nearest = edges.query_nearest(geoms, return_distance=True, all_matches=False)
    out = np.empty(len(geoms))
    out[which] = nearest
    shapely.prepare(polygon)
    out[shapely.intersects(polygon, geoms)] = 0.0
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_distance_is_a_lower_bound_and_close(name) -> None:
    ob = _record(name)
    model = _model(name)
    fine = shapely.Polygon(ob.outline(1e-8))
    xmin, xmax, ymin, ymax = ob.bbox()
    rng = np.random.default_rng(1)
    a = np.column_stack([rng.uniform(xmin - 2, xmax + 2, 300), rng.uniform(ymin - 2, ymax + 2, 300)])
    b = a + rng.normal(scale=0.5, size=a.shape)
    got = model.distance(a[None], b[None])[0, 0]
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    ref = _distance(fine, lines)
    # The fine polygon strays from the true boundary by at most its tolerance (1e-8). The model's polygon
    # strays by at most tau either way (chords cut inside convex pieces and outside concave ones), and tau is
    # subtracted: its distance lies in [true - 2 tau, true].
    tau = OUTLINE_TOLERANCE * float(np.hypot(xmax - xmin, ymax - ymin))
    assert (got <= ref + 1e-7).all()
    assert (got >= ref - 2 * tau - 1e-7).all()
    assert (got < ref - 1e-9).any()  # the slack is really subtracted, so this test can tell
    pts = model.distance(a[None], a[None])[0, 0]
    assert (pts <= _distance(fine, shapely.points(a)) + 1e-7).all()


def test_the_two_curves_test_uses_the_lower_curve_below_the_chord() -> None:
    # Just below the chord near A the absolute angle |theta_p - theta_1| is small but negative: the paper's
    # second range (below the chord). A point between chord and lower curve is inside, one under the lower
    # curve is outside.
    ob = _record("two-curves")
    model = _model("two-curves")
    x = 12.3
    chord = ob.a[1] + (ob.b[1] - ob.a[1]) / (ob.b[0] - ob.a[0]) * (x - ob.a[0])
    low = float(ob.lower_expression(np.array([x]))[0])
    pts = np.array([[[x, 0.5 * (chord + low)], [x, low - 0.01], [x, chord + 0.01]]])
    assert model.inside(pts)[0, 0].tolist() == [True, False, True]


# ------------------------------------------------------------------------------------------------------------
# Bad input: `curveplan run FILE` exits 2 with one line naming the key.

GOOD = """
[scenario]
bounds = [-5, 20, -5, 20]
start = [9, 0]
goal = [8, 12]
[[scenario.obstacles]]
kind = "curve-two-lines"
curve = "0.007*x**3*sin(x) + 0.001*x**2*cos(x) + x"
a = [4.05, 3.4]
b = [11.6, 1.135]
c = [4.205288, 3.741634]
[[scenario.obstacles]]
kind = "two-curves"
upper = "-x*sin(x)**4 + 10*sin(x) + 5"
lower = "1.5*x*sin(x)**4 - 0.008*x**2"
a = [12.077404, -0.285049]
b = [13.511080, 7.277802]
[optimizer]
name = "gwo"
population = 5
iterations = 1
"""

BAD = {
    "does not parse": (GOOD.replace('x**2*cos(x) + x"', 'x**2*cos(x) +"'),
                       "scenario.obstacles[0].curve: expression", "does not parse"),
    "not finite": (GOOD.replace('lower = "1.5*x*sin(x)**4 - 0.008*x**2"', 'lower = "log(x - 100)"'),
                   "scenario.obstacles[1].lower: 'log(x - 100)' is not finite over the obstacle's x-range", ""),
    "malicious": (GOOD.replace('upper = "-x*sin(x)**4', 'upper = "__import__(0)*x*sin(x)**4'),
                  "scenario.obstacles[1].upper: '__import__' is not allowed", ""),
    "A not on curves": (GOOD.replace("a = [12.077404, -0.285049]", "a = [12.0, -0.285049]"),
                        "scenario.obstacles[1].a: A = [12.0, -0.285049] does not lie on the upper curve", ""),
    "B not on curves": (GOOD.replace("b = [13.511080, 7.277802]", "b = [13.511080, 7.5]"),
                        "scenario.obstacles[1].b: B = [13.51108, 7.5] does not lie on the", ""),
    "C not on curve": (GOOD.replace("c = [4.205288, 3.741634]", "c = [4.205288, 4.0]"),
                       "scenario.obstacles[0].c: C = [4.205288, 4.0] does not lie on the curve", ""),
    "A above curve": (GOOD.replace("a = [4.05, 3.4]", "a = [4.05, 5.0]"),
                      "scenario.obstacles[0].a: A = [4.05, 5.0] lies above the curve", ""),
    "curve below lower line": (GOOD.replace("b = [11.6, 1.135]", "b = [11.6, 2.5]"),
                               "scenario.obstacles[0].curve: the curve dips below the lower line", ""),
    "B left of A": (GOOD.replace("b = [11.6, 1.135]", "b = [3.0, 1.135]"),
                    "scenario.obstacles[0].b: B must lie right of A", ""),
    "not a point": (GOOD.replace("c = [4.205288, 3.741634]", "c = [4.205288]"),
                    "scenario.obstacles[0].c: expected a point", ""),
    "missing key": (GOOD.replace('lower = "1.5*x*sin(x)**4 - 0.008*x**2"\n', ""),
                    "scenario.obstacles[1].lower: missing required key", ""),
    "self-intersecting polygon": (GOOD.replace('kind = "curve-two-lines"\ncurve = "0.007*x**3*sin(x) + '
                                               '0.001*x**2*cos(x) + x"\na = [4.05, 3.4]\nb = [11.6, 1.135]\n'
                                               'c = [4.205288, 3.741634]',
                                               'kind = "polygon"\nvertices = [[2, 2], [4, 4], [4, 2], [2, 4]]'),
                                  "scenario.obstacles[0].vertices: the polygon intersects itself", ""),
}


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_the_good_config_runs(tmp_path) -> None:
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_with_one_line_naming_the_key(case, rejects) -> None:
    rejects(*BAD[case])


def test_outline_keeps_the_curve_when_c_falls_on_a_probe() -> None:
    """C halfway between A and B lands on a probe point of the outline's crossing search (a review found the
    curve dropped there, so polygon-based checkers saw a far larger region)."""
    ob = CurveTwoLines(curve="2 + sin(x)", a=(1.0, 0.5), b=(3.0, 0.5), c=(2.0, 2.0 + float(np.sin(2.0))))
    tolerance = 1e-4
    ring = ob.outline(tolerance)
    geom = shapely.Polygon(ring)
    grid = np.stack(np.meshgrid(np.linspace(0.5, 3.5, 301), np.linspace(0.0, 6.0, 301)), axis=-1).reshape(-1, 2)
    boundary = geom.boundary
    shapely.prepare(boundary)
    far = ~shapely.dwithin(boundary, shapely.points(grid), 2 * tolerance)  # distance > 2 tolerance, by an index
    scene = curveplan.Scenario(name="t", bounds=(0, 5, -1, 7), start=(0.0, 6.5), goal=(5.0, 6.5), obstacles=(ob,))
    for backend in ("analytic", "shapely"):
        model = curveplan.get_plugin_manager(autoload=False).checkers.get(backend)().compile(scene)
        got = model.inside(grid[None])[0, 0]
        np.testing.assert_array_equal(got[far], _by_definition(ob, grid[far, 0], grid[far, 1]))
    assert not shapely.intersects_xy(geom, 2.9, 3.5)  # above the curve (f(2.9) = 2.24), the review's point


@pytest.mark.parametrize("name", ["curve-two-lines", "two-curves"])
def test_culled_distance_is_a_lower_bound_with_the_exact_minimum(name) -> None:
    """The analytic checker computes exactly only the segments that can be a route's closest; the rest get a
    lower bound. Against the full computation: never larger, and the same minimum (the clearance)."""
    from curveplan.geometry import segment_ring_distance
    from curveplan_builtins.checkers._distances import culled_segment_ring_distance

    ob = _record(name)
    ring = ob.outline(1e-5)
    xmin, xmax, ymin, ymax = ob.bbox()
    rng = np.random.default_rng(3)
    pts = rng.uniform([xmin - 3, ymin - 3], [xmax + 3, ymax + 3], size=(8, 2, 2))
    t = np.linspace(0, 1, 400)[:, None]
    polylines = pts[:, :1] + t * (pts[:, 1:] - pts[:, :1])  # 8 straight routes of 400 points
    a, b = polylines[:, :-1], polylines[:, 1:]
    inside_a = shapely.intersects_xy(shapely.Polygon(ring), a[..., 0], a[..., 1])
    full = segment_ring_distance(a[..., 0], a[..., 1], b[..., 0], b[..., 1], ring, inside_a)
    culled = culled_segment_ring_distance(a[..., 0], a[..., 1], b[..., 0], b[..., 1], ring, inside_a)
    assert (culled <= full + 1e-12).all()
    np.testing.assert_allclose(culled.min(axis=1), full.min(axis=1), rtol=0, atol=1e-12)
    assert (culled < full - 1e-6).any()  # the cull did replace some far segments by their bound
    model = _model(name)  # the model's clearance uses the cull; the base class's measures every segment
    np.testing.assert_allclose(model.clearance(polylines), curveplan.CollisionModel.clearance(model, polylines),
                               rtol=0, atol=1e-12)
