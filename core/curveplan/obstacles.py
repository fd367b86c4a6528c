"""Backend-neutral obstacle records: what a scenario's ``[[scenario.obstacles]]`` entries parse into.

An obstacle kind is a frozen dataclass deriving from :class:`Obstacle`, with a class attribute ``name`` (the
``kind`` written in the config) and typed fields (the keys of its table, checked as plugin options are, see
:mod:`curveplan.options`). Records are plain data: they pickle, and every checker backend compiles them into
its own collision model. A plugin adds a kind through the ``curveplan_register_obstacle_kinds`` hook; the
three kinds here are registered by the built-in plugin ``curveplan_builtins.basic_obstacles`` exactly like that.

Obstacles are closed sets: a point on the boundary is inside. Kinds of 2-D scenarios derive from
:class:`Obstacle`, kinds of 3-D scenarios from :class:`Solid`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from .errors import ConfigError
from .options import check_interval, check_point, check_positive

__all__ = ["Obstacle", "Solid", "Rectangle", "Circle", "Polygon"]


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """Base class of obstacle records.

    Subclasses set ``name`` and ``description`` and implement :meth:`outline`; :meth:`bbox` follows from it
    unless a subclass knows better. A kind that has an exact membership test also implements
    ``contains(x, y) -> bool array`` (coordinate arrays of one shape; True inside, boundary included); checkers
    that take outlines use it where they can (:meth:`has_contains`) and the polygonized outline otherwise.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    #: the dimension of the scenarios the kind belongs to (a scenario refuses a kind of another dimension).
    dim: ClassVar[int] = 2
    #: the fields that name files, resolved against the folder of the config (or of a plugin's scenario
    #: file) before the record is built, so that a record always holds an absolute path.
    path_fields: ClassVar[tuple[str, ...]] = ()
    #: the optional exact membership test ``contains(x, y) -> bool array``, declared, not defined: a kind that
    #: has one implements it as a method (see :meth:`has_contains`).
    contains: ClassVar[Callable[..., np.ndarray]]

    def outline(self, tolerance: float) -> np.ndarray:
        """The boundary as a closed ring of vertices, shape (N, 2), first vertex not repeated.

        The ring deviates from the true boundary by at most *tolerance*; its vertices lie on the boundary, so
        for a convex piece the ring is inside the obstacle (the inscribed polygon).
        """
        raise NotImplementedError

    def interiors(self, tolerance: float) -> tuple[np.ndarray, ...]:
        """The boundaries of the obstacle's holes (free courtyards inside :meth:`outline`), each a closed ring
        (N, 2) as the outline is, first vertex not repeated; none by default.

        The obstacle is the region inside the outline and outside every hole, its boundary included (the
        hole's ring belongs to the obstacle). Rings are pairwise disjoint but may touch at points, as in a
        valid shapely polygon; ``shapely.Polygon(outline(t), interiors(t))`` is the obstacle. Checkers and
        the lower bound read both; a kind without holes need not implement this.
        """
        return ()

    @classmethod
    def has_outline(cls) -> bool:
        """Whether the kind implements :meth:`outline` (so polygon-based checkers can handle it)."""
        return cls.outline is not Obstacle.outline

    @classmethod
    def has_contains(cls) -> bool:
        """Whether the kind implements the exact test ``contains(x, y)`` (a :class:`Solid`'s test is 3-D:
        :meth:`Solid.has_exact`)."""
        return callable(getattr(cls, "contains", None))

    def bbox(self) -> tuple[float, ...]:
        """``(xmin, xmax, ymin, ymax)`` of the obstacle (a :class:`Solid`'s adds ``zmin, zmax``)."""
        ring = self.outline(1e-3)
        return (float(ring[:, 0].min()), float(ring[:, 0].max()),
                float(ring[:, 1].min()), float(ring[:, 1].max()))


@dataclasses.dataclass(frozen=True)
class Rectangle(Obstacle):
    """Axis-aligned rectangle ``a <= x <= b``, ``c <= y <= d`` (the paper's Fig. 2)."""

    name: ClassVar[str] = "rectangle"
    description: ClassVar[str] = "axis-aligned rectangle: x = [a, b], y = [c, d]"
    x: tuple[float, ...]
    y: tuple[float, ...]

    def __post_init__(self) -> None:
        check_interval(self.x, "x")
        check_interval(self.y, "y")

    def outline(self, tolerance: float) -> np.ndarray:
        (a, b), (c, d) = self.x, self.y
        return np.array([[a, c], [b, c], [b, d], [a, d]], dtype=float)

    def bbox(self) -> tuple[float, float, float, float]:
        return (self.x[0], self.x[1], self.y[0], self.y[1])


@dataclasses.dataclass(frozen=True)
class Circle(Obstacle):
    """Disc of points within ``radius`` of ``center`` (the paper's Fig. 3)."""

    name: ClassVar[str] = "circle"
    description: ClassVar[str] = "disc: center = [x, y], radius = r"
    center: tuple[float, ...]
    radius: float

    def __post_init__(self) -> None:
        check_point(self.center, "center")
        check_positive(self.radius, "radius")

    def outline(self, tolerance: float) -> np.ndarray:
        # A chord of angle h deviates from the arc by r (1 - cos(h / 2)); choose h so that is <= tolerance.
        r = self.radius
        half = math.acos(max(-1.0, 1.0 - min(tolerance, r) / r))
        n = max(8, math.ceil(math.pi / half))
        angle = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        return np.column_stack([self.center[0] + r * np.cos(angle), self.center[1] + r * np.sin(angle)])

    def bbox(self) -> tuple[float, float, float, float]:
        (cx, cy), r = self.center, self.radius
        return (cx - r, cx + r, cy - r, cy + r)


@dataclasses.dataclass(frozen=True)
class Polygon(Obstacle):
    """Simple polygon given by its vertices in order, either orientation; a triangle has three. It may have
    holes (``holes``: rings of three or more vertices each, inside the outer ring, pairwise disjoint but for
    touching points; a hole's boundary belongs to the obstacle), as a shapely polygon does."""

    name: ClassVar[str] = "polygon"
    description: ClassVar[str] = ("simple polygon: vertices = [[x, y], ...] (three or more; a triangle has three), "
                                  "holes = [[[x, y], ...], ...] (optional)")
    vertices: tuple[tuple[float, ...], ...]
    holes: tuple[tuple[tuple[float, ...], ...], ...] = ()

    def __post_init__(self) -> None:
        for i, v in enumerate(self.vertices):
            check_point(v, f"vertices[{i}]")
        if len(self.vertices) < 3:
            raise ConfigError("vertices", f"expected at least 3 vertices, got {len(self.vertices)}")
        for h, hole in enumerate(self.holes):
            for i, v in enumerate(hole):
                check_point(v, f"holes[{h}][{i}]")
            if len(hole) < 3:
                raise ConfigError(f"holes[{h}]", f"expected at least 3 vertices, got {len(hole)}")
        import shapely  # here, not at the top: `import curveplan` would spend 0.07 s on it

        ring = shapely.linearrings(self.vertices)
        if not shapely.is_simple(ring):
            raise ConfigError("vertices", "the polygon intersects itself")
        if shapely.area(shapely.polygons(ring)) <= 0.0:
            raise ConfigError("vertices", "the polygon has no area")
        if self.holes:
            polygon = shapely.Polygon(self.vertices, self.holes)
            if not shapely.is_valid(polygon):
                raise ConfigError("holes", f"the holes do not fit the polygon: {shapely.is_valid_reason(polygon)} "
                                  "(each hole must lie inside it, apart from the others but for touching points)")

    def outline(self, tolerance: float) -> np.ndarray:
        return np.asarray(self.vertices, dtype=float)

    def interiors(self, tolerance: float) -> tuple[np.ndarray, ...]:
        return tuple(np.asarray(hole, dtype=float) for hole in self.holes)


@dataclasses.dataclass(frozen=True)
class Solid(Obstacle):
    """Base class of the obstacle kinds of 3-D scenarios: closed sets in space (the surface is inside).

    A subclass sets ``name`` and ``description`` and implements :meth:`bbox` and :meth:`mesh`, which every 3-D
    checker can use (fcl builds BVH models of it, the ``trimesh`` checker queries it); a kind with exact
    formulas also implements :meth:`contains` and :meth:`signed_distance`, which the ``analytic`` checker
    needs (:meth:`has_exact`). Coordinates come as separate arrays of one shape, as in 2-D.
    """

    dim: ClassVar[int] = 3

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        """``(xmin, xmax, ymin, ymax, zmin, zmax)`` of the solid."""
        vertices, _ = self.mesh(1e-3)
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2]))

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        """A closed (watertight), outward-oriented triangle mesh ``(vertices (V, 3), faces (F, 3))`` that
        contains the solid and strays from its surface by at most *tolerance* (exact for polyhedra)."""
        raise NotImplementedError

    def contains(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """True where the point (x, y, z) lies in the solid, surface included (arrays of one shape)."""
        raise NotImplementedError

    def signed_distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The exact signed distance from each point to the surface: positive outside (the Euclidean
        distance to the solid), negative inside, 0 on it. It changes by at most the distance between two
        points (it is 1-Lipschitz), which is what a segment's distance is bounded with."""
        raise NotImplementedError

    @classmethod
    def has_exact(cls) -> bool:
        """Whether the kind gives exact :meth:`contains` and :meth:`signed_distance`."""
        return cls.contains is not Solid.contains and cls.signed_distance is not Solid.signed_distance

    @classmethod
    def has_outline(cls) -> bool:
        return False

    @classmethod
    def has_contains(cls) -> bool:
        return False
