"""The analytic checker's convex parts of polygons (plugins/curveplan_builtins/checkers/_convex.py), against
shapely: the parts are convex, do not overlap and make up the polygon; their half-planes give the signed
distances of points from the edge lines."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from curveplan_builtins.checkers._convex import ConvexParts, convex_parts, is_convex

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def star_polygons(draw) -> np.ndarray:
    """Simple polygons, star-shaped about a centre: vertices at increasing angles, radii drawn freely (so
    convex ones, reflex corners and collinear runs all occur), either orientation."""
    k = draw(st.integers(3, 16))
    angles = np.sort(draw(st.lists(st.floats(0.0, 2.0 * math.pi, exclude_max=True), min_size=k, max_size=k,
                                   unique=True)))
    if np.diff(np.r_[angles, angles[0] + 2.0 * math.pi]).min() < 0.05:  # vertices too close: spread them
        angles = np.arange(k) * 2.0 * math.pi / k
    radii = np.asarray(draw(st.lists(st.sampled_from([0.5, 1.0, 1.5, 2.0]) | st.floats(0.3, 2.0),
                                     min_size=k, max_size=k)))
    ring = np.column_stack([5.0 + radii * np.cos(angles), 5.0 + radii * np.sin(angles)])
    return ring[::-1] if draw(st.booleans()) else ring


def _check_parts(ring: np.ndarray) -> list[np.ndarray]:
    polygon = shapely.Polygon(ring)
    parts = convex_parts(ring)
    geoms = [shapely.Polygon(p) for p in parts]
    for g in geoms:
        assert g.is_valid and g.area > 0.0
        assert g.area == pytest.approx(g.convex_hull.area, rel=1e-9)  # convex
    # no overlaps (the areas add up) and nothing missing or extra (the union is the polygon)
    assert sum(g.area for g in geoms) == pytest.approx(polygon.area, rel=1e-9)
    assert shapely.union_all(geoms).symmetric_difference(polygon).area <= 1e-9 * polygon.area
    assert len(parts) <= len(ring) - 2
    return parts


@SETTINGS
@given(star_polygons())
def test_convex_parts_make_up_the_polygon(ring):
    assume(shapely.Polygon(ring).is_valid)  # a star with vertices on one ray can touch itself; not simple
    _check_parts(ring)


def test_an_l_shape_is_two_parts_and_a_convex_ring_one():
    ell = np.array([[1.0, 6.0], [3.0, 6.0], [3.0, 7.0], [2.0, 7.0], [2.0, 9.0], [1.0, 9.0]])
    assert not is_convex(ell) and len(_check_parts(ell)) == 2
    square = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])  # clockwise
    assert is_convex(square) and len(_check_parts(square)) == 1
    comb = np.array([[0, 0], [7, 0], [7, 3], [6, 3], [6, 1], [5, 1], [5, 3], [4, 3], [4, 1], [3, 1], [3, 3],
                     [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]], dtype=float)
    assert len(_check_parts(comb)) <= 8  # four teeth and a base need at least five


@SETTINGS
@given(star_polygons(), st.lists(st.tuples(st.floats(2.0, 8.0), st.floats(2.0, 8.0)), min_size=1, max_size=20))
def test_half_planes_are_signed_distances_from_the_edge_lines(ring, points):
    assume(shapely.Polygon(ring).is_valid)
    parts = convex_parts(ring)
    half = ConvexParts(parts)
    xy = np.asarray(points)
    s = half.nx[:, None] * xy[:, 0] + half.ny[:, None] * xy[:, 1] - half.c[:, None]  # (edges, points)
    lines = shapely.linestrings(np.stack([half.start, half.start + half.vec], axis=1))
    for q, part in enumerate(parts):
        rows = slice(half.first[q], half.first[q + 1])
        geom = shapely.Polygon(part)
        # |s| is the distance from the edge's line, at most the distance from the edge
        assert np.all(np.abs(s[rows]) <= shapely.distance(lines[rows, None], shapely.points(xy)[None]) + 1e-9)
        inside = (s[rows] <= 1e-12).all(axis=0)
        strictly = shapely.contains_xy(geom.buffer(-1e-9), xy[:, 0], xy[:, 1])
        outside = ~shapely.intersects_xy(geom.buffer(1e-9), xy[:, 0], xy[:, 1])
        assert np.all(inside[strictly]) and not np.any(inside[outside])
        # the largest signed distance never exceeds the distance from the part (a lower bound outside)
        assert np.all(s[rows].max(axis=0) <= shapely.distance(geom, shapely.points(xy)) + 1e-9)
