"""Obstacle kind ``capsule`` (3-D): the points within ``radius`` of the segment from ``a`` to ``b``, e.g. a
pipe or a power line with its safety margin, written in a config as::

    [[scenario.obstacles]]
    kind = "capsule"
    a = [2.0, 5.0, 0.0]
    b = [8.0, 5.0, 6.0]
    radius = 0.8
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from curveplan import ConfigError, Solid
from curveplan.plugin import check_point


@dataclasses.dataclass(frozen=True)
class Capsule(Solid):
    """The closed set of points within ``radius`` of the segment a -> b (a ball when a == b)."""

    name: ClassVar[str] = "capsule"
    description: ClassVar[str] = "capsule: a = [x, y, z], b = [x, y, z] (the axis), radius = r"
    a: tuple[float, ...]
    b: tuple[float, ...]
    radius: float

    def __post_init__(self) -> None:
        check_point(self.a, "a", 3)
        check_point(self.b, "b", 3)
        if not self.radius > 0:
            raise ConfigError("radius", f"expected a number > 0, got {self.radius!r}")

    def _axis_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The distance from each point to the segment a -> b."""
        a, d = np.asarray(self.a, dtype=float), np.subtract(self.b, self.a, dtype=float)
        px, py, pz = np.asarray(x) - a[0], np.asarray(y) - a[1], np.asarray(z) - a[2]
        dd = float(d @ d)
        s = np.clip((px * d[0] + py * d[1] + pz * d[2]) / dd, 0.0, 1.0) if dd > 0 else np.zeros_like(px)
        return np.sqrt((px - s * d[0]) ** 2 + (py - s * d[1]) ** 2 + (pz - s * d[2]) ** 2)

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        return self._axis_distance(x, y, z) <= self.radius

    def signed_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        # exact: the capsule is the segment grown by r, so the distance to it is the distance to the axis less r
        return self._axis_distance(x, y, z) - self.radius

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        lo, hi = np.minimum(self.a, self.b) - self.radius, np.maximum(self.a, self.b) + self.radius
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2]))

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        # The convex hull of two polyhedra that contain the balls at a and b contains the capsule (their hull),
        # and strays from it no more than they stray from their balls. Each polyhedron is an icosphere whose
        # faces' planes are pushed out to the radius (scale >= 1), subdivided until it strays by <= tolerance.
        import trimesh

        for level in range(7):
            unit = trimesh.creation.icosphere(subdivisions=level, radius=1.0)
            scale = 1.0 / float(np.min(np.einsum("ij,ij->i", unit.face_normals, unit.vertices[unit.faces[:, 0]])))
            if (scale - 1.0) * self.radius <= tolerance:
                break
        ball = np.asarray(unit.vertices) * (scale * self.radius)
        hull = trimesh.convex.convex_hull(np.vstack([ball + self.a, ball + self.b]))
        return np.asarray(hull.vertices, dtype=float), np.asarray(hull.faces)

