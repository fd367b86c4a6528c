"""Plugin: the Bezier path family (the paper's Eqs. 1 and 2), cubic by default, any degree n >= 2.

Decision variables are the free control points B1 ... B(n-1), x then y (then z, in 3-D) of each (B1x, B1y,
B2x, B2y for the cubic, as the paper's tables print them; B1q0 ... B1q6 in the 7-D configuration space of an
arm), each bounded by the scenario's control-point search box. B0 is the start and Bn the goal.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from math import comb, factorial

import numpy as np

import curveplan
from curveplan import PathFamily
from curveplan.plugin import ANY_DIMS, axis_names, fit_control_points, require_range


@lru_cache(maxsize=32)
def _basis_cached(degree: int, samples: int) -> np.ndarray:
    return bernstein(degree, np.linspace(0.0, 1.0, samples))


@lru_cache(maxsize=128)
def _exponents(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C(n, i), i and n - i for i = 0 ... n (read-only: shared by every call of :func:`bernstein`)."""
    i = np.arange(degree + 1)
    out = (np.array([comb(degree, j) for j in range(degree + 1)], dtype=float), i, degree - i)
    for a in out:
        a.flags.writeable = False
    return out


#: the bases :func:`_basis_remembered` keeps: at least 64 parameters t (a few points' basis costs less than the
#: key) and at most 100,000 entries (t times degree + 1: 16 of them at most 13 MB). The warm start's fits
#: evaluate their curves at the same 2,001-point grid, arc-length samples and parameters u again and again
#: (on paper/rectangle 208 of its 540 bases were repeats, at 2,001-2,424 points mostly); the search's own t
#: is None (cached above).
_REMEMBERED = (64, 100_000)


@lru_cache(maxsize=16)
def _basis_remembered(degree: int, raw: bytes) -> np.ndarray:
    """:func:`bernstein` at the t whose float64 bytes are *raw*, remembered (read-only) for the last 16
    (degree, t): the same values, computed once."""
    out = bernstein(degree, np.frombuffer(raw, dtype=float))
    out.flags.writeable = False
    return out


def bernstein(degree: int, t: np.ndarray) -> np.ndarray:
    """Bernstein basis J_{n,i}(t) = C(n, i) t^i (1 - t)^(n - i), shape (len(t), n + 1).

    The powers stay numpy's ``pow`` of each entry: cumulative products would be cheaper but round
    differently in the last bits, and every run's curves would change with them."""
    t = np.asarray(t, dtype=float)[:, None]
    binomial, i, rest = _exponents(degree)
    return binomial * t**i * (1.0 - t) ** rest


def _blossoms(degree: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(J, q + 1, q + 1): row i of matrix j the weights of a degree-q Bezier curve's control points in its
    blossom at (a_j repeated q - i times, b_j repeated i times), i.e. the control points of the curve on
    [a_j, b_j] (de Casteljau's steps, one parameter each)."""
    out = np.empty((len(a), degree + 1, degree + 1))
    for i in range(degree + 1):
        weights = np.broadcast_to(np.eye(degree + 1), out.shape).copy()  # [j, point, control point]
        for u in [a] * (degree - i) + [b] * i:
            weights = (1.0 - u)[:, None, None] * weights[:, :-1] + u[:, None, None] * weights[:, 1:]
        out[:, i] = weights[:, 0]
    return out


class Bezier(PathFamily):
    """Bezier curve from start to goal whose inner control points are the decision variables."""

    name = "bezier"
    dims = ANY_DIMS  # the plane, space and the configuration space of an arm (one coordinate per joint)
    description = "Bezier curve (cubic by default) whose free control points are searched"

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: degree n of the curve: n + 1 control points, n - 1 of them free; at most 100 (beyond, the
        #: Bernstein basis's binomials and powers lose their precision; use a B-spline).
        degree: int = 3

        def __post_init__(self) -> None:
            require_range(self.degree, "degree", 2, 100)

    def _variables(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        free, box, d = self.options.degree - 1, self.scenario.search_box, self.scenario.dim
        names = [f"B{i}{axis}" for i in range(1, free + 1) for axis in axis_names(d)]
        return names, np.tile(box[0::2], free), np.tile(box[1::2], free)

    def _control_points(self, params: np.ndarray) -> np.ndarray:
        P, d = params.shape[0], self.scenario.dim
        out = np.empty((P, self.options.degree + 1, d))
        out[:, 0], out[:, -1], out[:, 1:-1] = self.scenario.start, self.scenario.goal, params.reshape(P, -1, d)
        return out

    def _basis(self, degree: int, t: np.ndarray | None) -> np.ndarray:
        if t is None:
            return _basis_cached(degree, self.samples)
        t = np.asarray(t, dtype=float)
        if _REMEMBERED[0] <= len(t) and len(t) * (degree + 1) <= _REMEMBERED[1]:
            return _basis_remembered(degree, t.tobytes())
        return bernstein(degree, t)

    def _points(self, params: np.ndarray, t: np.ndarray | None) -> np.ndarray:
        return self._combine(self._basis(self.options.degree, t), self._control_points(params))

    def _acceleration_bound(self, params: np.ndarray) -> np.ndarray:
        # P'' is a Bezier curve of degree n - 2 with control points n (n - 1) times the second differences;
        # by the convex-hull property its norm never exceeds theirs.
        n = self.options.degree
        second = np.diff(self._control_points(params), n=2, axis=1) * (n * (n - 1))
        return np.sqrt((second**2).sum(axis=-1)).max(axis=1)

    def _chord_acceleration_bounds(self, params: np.ndarray, t: np.ndarray) -> np.ndarray:
        # the second derivative restricted to [t_j, t_(j+1)] is a Bezier curve of degree n - 2 whose control
        # points are its blossom at (t_j, ..., t_(j+1)): the convex-hull bound of each interval (subdivision)
        n = self.options.degree
        second = np.diff(self._control_points(params), n=2, axis=1) * (n * (n - 1))
        restricted = np.einsum("jik,pkd->pjid", _blossoms(n - 2, t[:-1], t[1:]), second)
        return np.sqrt((restricted**2).sum(axis=-1)).max(axis=-1)

    def _fit(self, t: np.ndarray, target: np.ndarray, guess: np.ndarray | None) -> np.ndarray:
        return fit_control_points(bernstein(self.options.degree, t), target, self.scenario.start, self.scenario.goal)

    def _derivative(self, params: np.ndarray, t: np.ndarray | None, order: int) -> np.ndarray:
        n = self.options.degree
        if order > n:
            shape = (params.shape[0], self.samples if t is None else len(t), self.scenario.dim)
            return np.zeros(shape)
        diffs = np.diff(self._control_points(params), n=order, axis=1) * (factorial(n) / factorial(n - order))
        return self._combine(self._basis(n - order, t), diffs)



@curveplan.hookimpl
def curveplan_register_path_families() -> list[type[PathFamily]]:
    return [Bezier]
