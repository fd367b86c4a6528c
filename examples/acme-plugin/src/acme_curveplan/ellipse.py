"""Obstacle kind ``ellipse``: a rotated ellipse, written in a config as::

    [[scenario.obstacles]]
    kind = "ellipse"
    center = [3.0, 5.0]
    axes = [1.5, 0.8]       # semi-axes a, b
    angle = 30.0            # degrees from the x axis to axis a
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from curveplan import ConfigError, Obstacle
from curveplan.plugin import check_point


@dataclasses.dataclass(frozen=True)
class Ellipse(Obstacle):
    """The closed region ``(u / a)^2 + (v / b)^2 <= 1`` in the frame of the ellipse's axes."""

    name: ClassVar[str] = "ellipse"
    description: ClassVar[str] = "rotated ellipse: center = [x, y], axes = [a, b] (semi-axes), angle (degrees)"
    center: tuple[float, ...]
    axes: tuple[float, ...]
    angle: float = 0.0

    def __post_init__(self) -> None:
        check_point(self.center, "center")
        if len(self.axes) != 2 or not min(self.axes) > 0:
            raise ConfigError("axes", f"expected two semi-axes [a, b] > 0, got {list(self.axes)}")

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether each point (x, y) lies in the ellipse (boundary included); arrays of one shape."""
        c, s = math.cos(math.radians(self.angle)), math.sin(math.radians(self.angle))
        dx, dy = x - self.center[0], y - self.center[1]
        (a, b) = self.axes
        return ((dx * c + dy * s) / a) ** 2 + ((dy * c - dx * s) / b) ** 2 <= 1.0

    def outline(self, tolerance: float) -> np.ndarray:
        # Vertices at equal steps h of the parameter: a chord strays from the curve by at most h^2 / 8 max|P''|,
        # and |P''| <= max(a, b); so h = sqrt(8 tolerance / max(a, b)). The vertices lie on the boundary.
        a, b = self.axes
        n = max(8, math.ceil(2 * math.pi / math.sqrt(8 * tolerance / max(a, b))))
        theta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        c, s = math.cos(math.radians(self.angle)), math.sin(math.radians(self.angle))
        u, v = a * np.cos(theta), b * np.sin(theta)
        return np.column_stack([self.center[0] + u * c - v * s, self.center[1] + u * s + v * c])

    def bbox(self) -> tuple[float, float, float, float]:
        (a, b), t = self.axes, math.radians(self.angle)
        half_x, half_y = math.hypot(a * math.cos(t), b * math.sin(t)), math.hypot(a * math.sin(t), b * math.cos(t))
        (cx, cy) = self.center
        return (cx - half_x, cx + half_x, cy - half_y, cy + half_y)
