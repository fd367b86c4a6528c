"""Plugin: the obstacle kinds of 3-D scenarios: ``box``, ``sphere``, ``cylinder``, ``prism`` and ``mesh``.

The four primitives carry exact membership tests and signed distances (:class:`curveplan.Solid`), which the
``analytic`` checker uses; every kind also gives a closed triangle mesh that contains it, which ``fcl`` and
``trimesh`` use. A ``mesh`` is read from a file by trimesh (STL, OBJ, PLY, GLB, ...); it must be watertight,
since otherwise inside and outside cannot be told apart.

Distances to a cylinder (a disc times an interval) and a prism (a polygon times an interval) follow from
the rule for a Cartesian product A x B: the distance to it is the root of the sum of the squared distances
to A and to B, and inside it the signed distance is the larger of the two (negative) signed distances.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from typing import TYPE_CHECKING, ClassVar

import numpy as np

import curveplan
from curveplan import ConfigError, Obstacle, Solid
from curveplan.plugin import check_point, check_positive

if TYPE_CHECKING:
    import shapely

__all__ = ["Box", "Sphere", "Cylinder", "Prism", "Mesh"]


def _product_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The signed distance to A x B from the signed distances *a* to A and *b* to B (see the module)."""
    outside = np.sqrt(np.maximum(a, 0.0) ** 2 + np.maximum(b, 0.0) ** 2)
    return outside + np.minimum(np.maximum(a, b), 0.0)


def _interval_distance(z: np.ndarray, low: float, high: float) -> np.ndarray:
    """Signed distance from z to [low, high]."""
    return np.maximum(low - z, z - high)


def _check_heights(zmin: float, zmax: float) -> None:
    if not zmin < zmax:
        raise ConfigError("zmax", f"expected zmax > zmin, got zmin = {zmin!r}, zmax = {zmax!r}")


@dataclasses.dataclass(frozen=True)
class Box(Solid):
    """A box ``min <= p <= max``, optionally rotated about its center by ``rotation`` (Euler angles in
    degrees about the fixed x, y and z axes, in that order)."""

    name: ClassVar[str] = "box"
    description: ClassVar[str] = "box: min = [x, y, z], max = [x, y, z], rotation = [ax, ay, az] degrees (optional)"
    min: tuple[float, ...]
    max: tuple[float, ...]
    rotation: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        lo, hi = check_point(self.min, "min", 3), check_point(self.max, "max", 3)
        check_point(self.rotation, "rotation", 3)
        for axis, a, b in zip("xyz", lo, hi):
            if not a < b:
                raise ConfigError("max", f"an empty box: max {axis} = {b!r} must exceed min {axis} = {a!r}")

    @functools.cached_property
    def _frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(center, half sizes, R)``: a point p is ``center + R @ q`` with q in the axis-aligned box."""
        lo, hi = np.asarray(self.min, dtype=float), np.asarray(self.max, dtype=float)
        if any(self.rotation):
            from scipy.spatial.transform import Rotation

            rotation = Rotation.from_euler("xyz", self.rotation, degrees=True).as_matrix()
        else:
            rotation = np.eye(3)
        return (lo + hi) / 2.0, (hi - lo) / 2.0, rotation

    def _local(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> list[np.ndarray]:
        """|q| per axis for the points, in the box's frame."""
        center, _, R = self._frame
        d = (np.asarray(x) - center[0], np.asarray(y) - center[1], np.asarray(z) - center[2])
        return [np.abs(R[0, j] * d[0] + R[1, j] * d[1] + R[2, j] * d[2]) for j in range(3)]

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        half = self._frame[1]
        q = self._local(x, y, z)
        return (q[0] <= half[0]) & (q[1] <= half[1]) & (q[2] <= half[2])

    def signed_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        half = self._frame[1]
        d = [q - h for q, h in zip(self._local(x, y, z), half)]
        outside = np.sqrt(sum(np.maximum(v, 0.0) ** 2 for v in d))
        return outside + np.minimum(np.maximum(np.maximum(d[0], d[1]), d[2]), 0.0)

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        import trimesh

        center, half, R = self._frame
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = R, center
        box = trimesh.creation.box(extents=2.0 * half, transform=transform)
        return np.asarray(box.vertices, dtype=float), np.asarray(box.faces)


@dataclasses.dataclass(frozen=True)
class Sphere(Solid):
    """The ball of points within ``radius`` of ``center``."""

    name: ClassVar[str] = "sphere"
    description: ClassVar[str] = "ball: center = [x, y, z], radius = r"
    center: tuple[float, ...]
    radius: float

    def __post_init__(self) -> None:
        check_point(self.center, "center", 3)
        check_positive(self.radius, "radius")

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        cx, cy, cz = self.center
        return (x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2 <= self.radius**2

    def signed_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        cx, cy, cz = self.center
        return np.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) - self.radius

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        (cx, cy, cz), r = self.center, self.radius
        return (cx - r, cx + r, cy - r, cy + r, cz - r, cz + r)

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        """An icosphere scaled out until its faces' planes keep at least ``radius`` from the center, so that
        it contains the ball; subdivided until its vertices stray by at most *tolerance*, but at most 6 times
        (81,920 faces): a finer tolerance than that gives is not met, which the ``trimesh`` checker measures
        and refuses (fcl and analytic use the exact ball)."""
        import trimesh

        for level in range(7):
            unit = trimesh.creation.icosphere(subdivisions=level, radius=1.0)
            normals, corners = unit.face_normals, unit.vertices[unit.faces[:, 0]]
            scale = 1.0 / float(np.min(np.einsum("ij,ij->i", normals, corners)))
            if (scale - 1.0) * self.radius <= tolerance:
                break
        vertices = np.asarray(unit.vertices, dtype=float) * (scale * self.radius) + np.asarray(self.center)
        return vertices, np.asarray(unit.faces)


@dataclasses.dataclass(frozen=True)
class Cylinder(Solid):
    """A vertical cylinder, a no-fly zone: the disc of ``radius`` about ``center`` (x, y) between the heights
    ``zmin`` and ``zmax``."""

    name: ClassVar[str] = "cylinder"
    description: ClassVar[str] = "vertical cylinder: center = [x, y], radius = r, zmin = z0, zmax = z1"
    center: tuple[float, ...]
    radius: float
    zmin: float
    zmax: float

    def __post_init__(self) -> None:
        check_point(self.center, "center")
        check_positive(self.radius, "radius")
        _check_heights(self.zmin, self.zmax)

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        cx, cy = self.center
        return ((x - cx) ** 2 + (y - cy) ** 2 <= self.radius**2) & (z >= self.zmin) & (z <= self.zmax)

    def signed_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        cx, cy = self.center
        disc = np.sqrt((x - cx) ** 2 + (y - cy) ** 2) - self.radius
        return _product_distance(disc, _interval_distance(z, self.zmin, self.zmax))

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        (cx, cy), r = self.center, self.radius
        return (cx - r, cx + r, cy - r, cy + r, self.zmin, self.zmax)

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        """A prism over a regular polygon whose edges touch the circle from outside (its vertices at
        r / cos(pi / n)), with n chosen so that they stray by at most *tolerance*, but at most 4,096 sides
        (a finer tolerance is not met; the ``trimesh`` checker measures it and refuses)."""
        import trimesh

        r = self.radius
        # r / cos(pi / n) - r <= tolerance  <=>  cos(pi / n) >= r / (r + tolerance)
        n = max(8, math.ceil(math.pi / math.acos(r / (r + min(tolerance, r)))))
        n = min(n, 4096)
        outer = r / math.cos(math.pi / n)
        angle = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        ring = np.column_stack([self.center[0] + outer * np.cos(angle), self.center[1] + outer * np.sin(angle)])
        solid = trimesh.creation.extrude_polygon(_shapely_polygon(ring), self.zmax - self.zmin)
        solid.apply_translation([0.0, 0.0, self.zmin])
        return np.asarray(solid.vertices, dtype=float), np.asarray(solid.faces)


@dataclasses.dataclass(frozen=True)
class Prism(Solid):
    """A simple polygon (x, y) extruded from ``zmin`` to ``zmax``: a building."""

    name: ClassVar[str] = "prism"
    description: ClassVar[str] = "polygon extruded vertically: vertices = [[x, y], ...], zmin = z0, zmax = z1"
    vertices: tuple[tuple[float, ...], ...]
    zmin: float
    zmax: float

    def __post_init__(self) -> None:
        curveplan.Polygon(self.vertices)  # the footprint is checked as a 2-D polygon is
        _check_heights(self.zmin, self.zmax)

    @functools.cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        ring = np.asarray(self.vertices, dtype=float)
        return ring, np.roll(ring, -1, axis=0)

    def _footprint_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Signed distance in the plane from (x, y) to the footprint polygon: to the nearest edge, negative
        inside (the even-odd rule over the edges)."""
        a, b = self._edges
        px, py = np.asarray(x, dtype=float)[..., None], np.asarray(y, dtype=float)[..., None]
        ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        s = np.clip(((px - a[:, 0]) * ex + (py - a[:, 1]) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
        gap = np.sqrt(((px - a[:, 0] - s * ex) ** 2 + (py - a[:, 1] - s * ey) ** 2).min(axis=-1))
        crosses = ((a[:, 1] > py) != (b[:, 1] > py)) & (
            px < a[:, 0] + (py - a[:, 1]) * ex / np.where(ey == 0.0, 1.0, ey))
        inside = crosses.sum(axis=-1) % 2 == 1
        return np.where(inside, -gap, gap)

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        return (self._footprint_distance(x, y) <= 0.0) & (z >= self.zmin) & (z <= self.zmax)

    def signed_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        return _product_distance(self._footprint_distance(x, y), _interval_distance(z, self.zmin, self.zmax))

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        ring = np.asarray(self.vertices, dtype=float)
        return (float(ring[:, 0].min()), float(ring[:, 0].max()), float(ring[:, 1].min()),
                float(ring[:, 1].max()), self.zmin, self.zmax)

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        import trimesh

        solid = trimesh.creation.extrude_polygon(_shapely_polygon(np.asarray(self.vertices, dtype=float)),
                                                 self.zmax - self.zmin)
        solid.apply_translation([0.0, 0.0, self.zmin])
        return np.asarray(solid.vertices, dtype=float), np.asarray(solid.faces)


@dataclasses.dataclass(frozen=True)
class Mesh(Solid):
    """A closed triangle mesh read from ``file`` (a path relative to the config) by trimesh, scaled by
    ``scale`` about the origin and then moved by ``translation``."""

    name: ClassVar[str] = "mesh"
    description: ClassVar[str] = ("watertight triangle mesh: file = \"part.stl\" (STL, OBJ, PLY, GLB; relative to the "
                                  "config), scale = 1, translation = [0, 0, 0]")
    path_fields: ClassVar[tuple[str, ...]] = ("file",)
    file: str
    scale: float = 1.0
    translation: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check_point(self.translation, "translation", 3)
        check_positive(self.scale, "scale")
        _load_mesh(self.file, self.scale, self.translation)  # errors name the key now, not in a checker

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        return _load_mesh(self.file, self.scale, self.translation)

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        vertices, _ = self.mesh(0.0)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2]))


#: The most triangles a mesh file may hold (a mesh beyond that is refused with its key).
MAX_TRIANGLES = 1_000_000


@functools.lru_cache(maxsize=64)
def _load_mesh(file: str, scale: float, translation: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The mesh of *file*, scaled and moved, as read-only ``(vertices, faces)``; loaded once per process.

    :raises ConfigError: naming ``file``: no such file, not a mesh trimesh reads, too many triangles, not
        watertight, or enclosing no volume.
    """
    if not os.path.isfile(file):
        raise ConfigError("file", f"no such file: {file}")
    if os.path.getsize(file) > 256 << 20:
        raise ConfigError("file", f"{file} is larger than 256 MiB")
    import trimesh

    try:
        loaded = trimesh.load(file, force="mesh", process=True)
    except Exception as err:  # trimesh raises many types for unreadable files; each is the user's file
        raise ConfigError("file", f"{file} is not a mesh trimesh can read ({type(err).__name__}: {err})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ConfigError("file", f"{file} holds no triangle mesh")
    if len(loaded.faces) > MAX_TRIANGLES:
        raise ConfigError("file", f"{file} has {len(loaded.faces)} triangles; at most {MAX_TRIANGLES}")
    if not loaded.is_watertight:
        raise ConfigError("file", f"the mesh in {file} is not watertight (it has holes or open edges), so inside "
                          "and outside cannot be decided; close it (e.g. trimesh's fill_holes) first")
    if not loaded.is_winding_consistent:
        raise ConfigError("file", f"the mesh in {file} has inconsistently oriented faces")
    if loaded.volume < 0:
        loaded.invert()
    if not loaded.volume > 1e-12 * max(float(np.ptp(loaded.vertices, axis=0).max()), 1e-300) ** 3:
        raise ConfigError("file", f"the mesh in {file} encloses no volume")
    vertices = np.asarray(loaded.vertices, dtype=float) * scale + np.asarray(translation, dtype=float)
    faces = np.asarray(loaded.faces, dtype=np.int64)
    vertices.setflags(write=False)
    faces.setflags(write=False)
    return vertices, faces


def _shapely_polygon(ring: np.ndarray) -> shapely.Polygon:
    import shapely

    return shapely.Polygon(ring)


@curveplan.hookimpl
def curveplan_register_obstacle_kinds() -> list[type[Obstacle]]:
    return [Box, Sphere, Cylinder, Prism, Mesh]
