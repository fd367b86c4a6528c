"""The analytic checker (the paper's tests) against shapely on 100,000 random points per obstacle kind."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import curveplan
from curveplan_builtins.checkers.analytic import Analytic

N = 100_000
BOX = (-1.0, 11.0, -1.0, 11.0)


def _model(obstacle: curveplan.Obstacle) -> curveplan.CollisionModel:
    scene = curveplan.Scenario(name="t", bounds=(-5, 15, -5, 15), start=(-4.0, -4.0), goal=(14.0, 14.0),
                               obstacles=(obstacle,))
    return Analytic().compile(scene)


def _compare(obstacle: curveplan.Obstacle, reference: np.ndarray, boundary: shapely.Geometry,
             points: np.ndarray, geoms: np.ndarray | None = None) -> None:
    """*geoms*: the points as shapely geometries, when the caller has them already (building 100,000 costs
    more than the rest of a comparison)."""
    got = _model(obstacle).inside(points[None])[0, 0]
    shapely.prepare(boundary)  # dwithin(d), distance <= d, on a prepared boundary: its edges by an index
    near = shapely.dwithin(boundary, shapely.points(points) if geoms is None else geoms, 1e-9)
    assert (~near).sum() > 0.99 * len(points)
    np.testing.assert_array_equal(got[~near], reference[~near])
    assert 0 < reference.sum() < len(points)  # the test sees both answers


def _points(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform([BOX[0], BOX[2]], [BOX[1], BOX[3]], size=(N, 2))


def test_rectangle_agrees_with_shapely() -> None:
    ob = curveplan.Rectangle(x=(2.0, 7.5), y=(1.0, 4.0))
    geom = shapely.box(2.0, 1.0, 7.5, 4.0)
    pts = _points(1)
    _compare(ob, shapely.intersects_xy(geom, pts[:, 0], pts[:, 1]), geom.boundary, pts)


def test_circle_agrees_with_shapely_distance() -> None:
    ob = curveplan.Circle(center=(5.0, 4.0), radius=3.0)
    centre = shapely.Point(5.0, 4.0)
    pts = _points(2)
    reference = shapely.dwithin(centre, shapely.points(pts), 3.0)
    got = _model(ob).inside(pts[None])[0, 0]
    far = np.abs(shapely.distance(centre, shapely.points(pts)) - 3.0) > 1e-9
    np.testing.assert_array_equal(got[far], reference[far])
    assert 0 < reference.sum() < N


triangles = st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=3, max_size=3).filter(
    lambda v: abs(shapely.area(shapely.Polygon(v))) > 0.5)


#: The fixed cloud of test points; hypothesis varies the shapes, so that a failure shrinks to a small shape.
CLOUD = _points(7)
#: CLOUD as shapely points, built once for all the examples.
CLOUD_GEOMS = shapely.points(CLOUD)


@settings(max_examples=25, deadline=None)
@given(vertices=triangles)
def test_triangle_angle_test_agrees_with_shapely(vertices: list[tuple[float, float]]) -> None:
    ob = curveplan.Polygon(vertices=tuple(vertices))
    geom = shapely.Polygon(vertices)
    _compare(ob, shapely.intersects_xy(geom, CLOUD[:, 0], CLOUD[:, 1]), geom.boundary, CLOUD, CLOUD_GEOMS)


#: A star-shaped (generally non-convex) polygon around (5, 5): 4 to 12 distinct angles, each with a radius.
stars = st.lists(st.tuples(st.floats(0.0, 2 * np.pi, exclude_max=True), st.floats(1.0, 5.0)), min_size=4,
                 max_size=12, unique_by=lambda v: v[0])


@settings(max_examples=25, deadline=None)
@given(stars)
def test_polygon_crossing_test_agrees_with_shapely(star: list[tuple[float, float]]) -> None:
    vertices = [(5 + r * np.cos(a), 5 + r * np.sin(a)) for a, r in sorted(star)]
    geom = shapely.Polygon(vertices)
    assume(geom.is_valid and geom.area >= 0.5)
    ob = curveplan.Polygon(vertices=tuple(vertices))
    _compare(ob, shapely.intersects_xy(geom, CLOUD[:, 0], CLOUD[:, 1]), geom.boundary, CLOUD, CLOUD_GEOMS)


def test_boundaries_and_vertices_count_as_inside() -> None:
    model = _model(curveplan.Rectangle(x=(0.0, 1.0), y=(0.0, 1.0)))
    assert model.inside(np.array([[[0.0, 0.5], [1.0, 1.0], [0.5, 1.0]]])).all()
    tri = _model(curveplan.Polygon(vertices=((0.0, 0.0), (4.0, 0.0), (0.0, 3.0))))
    assert tri.inside(np.array([[[0.0, 0.0], [4.0, 0.0], [0.0, 3.0], [2.0, 0.0], [2.0, 1.5]]])).all()
    assert not tri.inside(np.array([[[2.0, 1.51], [-1e-9, 1.0]]])).any()
    disc = _model(curveplan.Circle(center=(0.0, 0.0), radius=2.0))
    assert disc.inside(np.array([[[2.0, 0.0], [0.0, -2.0]]])).all()


def test_polygon_edges_and_vertices_count_as_inside() -> None:
    """Points exactly on the boundary, where the even-odd rule alone can go either way."""
    ell = ((1.0, 6.0), (3.0, 6.0), (3.0, 7.0), (2.0, 7.0), (2.0, 9.0), (1.0, 9.0))  # demo/five-obstacles' L
    model = _model(curveplan.Polygon(vertices=ell))
    on = np.array([*ell, (3.0, 6.05), (3.0, 6.5), (2.5, 7.0), (2.0, 8.0), (1.0, 7.5), (2.0, 6.0), (1.5, 9.0)])
    assert model.inside(on[None]).all()
    geom = shapely.Polygon(ell)
    assert shapely.intersects_xy(geom, on[:, 0], on[:, 1]).all()  # shapely agrees: all on the boundary
    off = np.array([(3.0 + 1e-12, 6.5), (2.5, 7.0 + 1e-12), (0.999999, 7.0), (2.5, 8.0)])
    assert not model.inside(off[None]).any()
    grid = np.stack(np.meshgrid(np.linspace(0, 4, 401), np.linspace(5, 10, 401)), axis=-1).reshape(-1, 2)
    np.testing.assert_array_equal(model.inside(grid[None])[0, 0], shapely.intersects_xy(geom, grid[:, 0], grid[:, 1]))


def test_triangle_vertices_count_as_inside() -> None:
    tri = ((6.0, 1.0), (8.5, 2.0), (7.0, 4.0))
    model = _model(curveplan.Polygon(vertices=tri))
    assert model.inside(np.array([tri])).all()
    geom = shapely.Polygon(tri)
    grid = np.stack(np.meshgrid(np.linspace(5, 9, 401), np.linspace(0, 5, 401)), axis=-1).reshape(-1, 2)
    got = model.inside(grid[None])[0, 0]
    ref = shapely.intersects_xy(geom, grid[:, 0], grid[:, 1])
    boundary = geom.boundary
    shapely.prepare(boundary)
    near = shapely.dwithin(boundary, shapely.points(grid), 1e-9)
    np.testing.assert_array_equal(got[~near], ref[~near])  # grid points on sloped edges round either way


def test_inside_shape_is_population_by_obstacle_by_point(mixed) -> None:
    problem = curveplan.build_problem(mixed)
    points = np.random.default_rng(0).uniform(0, 10, size=(7, 50, 2))
    assert problem.model.inside(points).shape == (7, 3, 50)


def test_an_unknown_kind_is_refused_at_compile_time_by_name() -> None:
    class Blob(curveplan.Obstacle):
        name = "blob"

    scene = curveplan.Scenario(name="t", bounds=(0, 1, 0, 1), start=(0, 0), goal=(1, 1), obstacles=(Blob(),))
    with pytest.raises(curveplan.InapplicableError, match="cannot handle obstacle kind 'blob'.*obstacles\\[0\\]"):
        Analytic().compile(scene)
