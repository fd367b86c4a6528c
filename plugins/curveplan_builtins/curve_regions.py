"""Plugin: the paper's two curve-bounded obstacle kinds (Section III.C, Figs. 5 and 6).

- ``curve-two-lines`` (Fig. 5): the region bounded by two straight lines AB and AC from a common tip A and
  a curve y = f(x) (``curve``). A point P is inside iff ``a.x <= x <= b.x`` AND P lies in the closed wedge
  at A between the rays AB and AC AND ``y <= f(x)``. Both rays go right from A (``b.x, c.x > a.x``), so on
  ``[a.x, b.x]`` the region is the set between the lower line and ``min(upper line, f)``; the right side is
  the vertical cut x = b.x (the paper's x2). C is where AC meets the curve, so it must lie on it.
- ``two-curves`` (Fig. 6): the region between an upper curve and a lower curve from their intersection
  point A to their intersection point B: inside iff ``a.x <= x <= b.x`` AND ``lower(x) <= y <= upper(x)``.
  A and B must lie on both curves, and the chord AB must run between them (then the paper's angle test, an
  upper-curve test above the chord and a lower-curve test below it, is exactly this set).

Both are closed sets. Expressions are parsed by :mod:`curveplan.expressions` and must be finite over the
obstacle's x-range. A point "lies on a curve" when ``|f(p.x) - p.y| <= 1e-4 (1 + |p.y|)``: the published
coordinates are rounded to 6 decimals, and a point off by more than that is a mistake in the config.

``outline(tolerance)`` polygonizes each curve piece adaptively: starting from 64 equal pieces, an interval is
halved while the curve at its midpoint or quarter points is farther than *tolerance* / 2 (vertically, which
bounds the Euclidean distance) from the chord; at most 20 rounds. This is a numerical criterion, not a proof:
a curve that oscillates entirely between three probes of an interval can be missed. Vertices lie on the
curves, so the ring deviates from the boundary by at most about *tolerance*.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import ClassVar

import numpy as np

import curveplan
from curveplan import ConfigError, Obstacle
from curveplan.plugin import Expression, check_point, in_angle

__all__ = ["CurveTwoLines", "TwoCurves", "polygonize", "on_curve"]

#: The probes used to check that an expression is finite and that a curve stays on its side.
_PROBES = 4097


def on_curve(f: Expression, point: tuple[float, ...]) -> bool:
    """Whether *point* lies on y = f(x), within 1e-4 (1 + |y|)."""
    x, y = point
    value = float(f(np.array([x]))[0])
    return bool(np.isfinite(value) and abs(value - y) <= 1e-4 * (1.0 + abs(y)))


#: The most vertices the polygonization of one curve may take: a curve that needs more at the tolerance
#: asked for (``5 + 0.5*sin(1000000*(x-4))``, say) is refused rather than built until memory runs out.
MAX_OUTLINE_VERTICES = 100_000


def polygonize(f: Callable[[np.ndarray], np.ndarray], x0: float, x1: float, tolerance: float,
               key: str = "curve", start: int = 64, rounds: int = 20) -> np.ndarray:
    """Abscissae x0 = u_0 < ... < u_N = x1 such that the chords of y = f(x) stay within *tolerance*.

    An interval is halved while f at its quarter, middle or three-quarter point differs from the chord by
    more than half the *tolerance* (the factor 2 covers a largest deviation between the probes); vectorized
    per round over all intervals, for at most *rounds* rounds (then an interval is 2^-20 of its first width:
    across a jump of f, which floor or sign can make, its chord is the jump's vertical side).

    :raises ConfigError: naming *key* when that takes more than :data:`MAX_OUTLINE_VERTICES` vertices.
    """
    u = np.linspace(x0, x1, start + 1)
    tolerance = max(float(tolerance), 1e-12 * (1.0 + abs(x1 - x0)))
    for _ in range(rounds):
        left, right = u[:-1], u[1:]
        fl, fr = f(left), f(right)
        bad = np.zeros(left.size, dtype=bool)
        for s in (0.25, 0.5, 0.75):
            xm = left + s * (right - left)
            bad |= np.abs(f(xm) - (fl + s * (fr - fl))) > 0.5 * tolerance
        if not bad.any():
            break
        if u.size + np.count_nonzero(bad) > MAX_OUTLINE_VERTICES:
            raise ConfigError(key, f"the curve needs more than {MAX_OUTLINE_VERTICES} vertices to be "
                                   f"polygonized within {tolerance:.3g} over [{x0:g}, {x1:g}]; smooth it or "
                                   "use a larger checker tolerance")
        mids = 0.5 * (left[bad] + right[bad])
        u = np.sort(np.concatenate([u, mids]))
    return u


def _finite(f: Expression, x0: float, x1: float, key: str) -> np.ndarray:
    """f on _PROBES points of [x0, x1]; ConfigError naming *key* where it is not finite."""
    xs = np.linspace(x0, x1, _PROBES)
    ys = f(xs)
    bad = ~np.isfinite(ys)
    if bad.any():
        raise ConfigError(key, f"{f.text!r} is not finite over the obstacle's x-range [{x0:g}, {x1:g}] "
                               f"(e.g. at x = {xs[np.argmax(bad)]:.6g})")
    return ys


#: The outline tolerance checked when a record is built, relative to its bounding box's diagonal: the finest
#: the built-in checkers use by default (the analytic checker's), so that a curve too wild for it is refused
#: with the config's key before anything runs.
CHECKED_TOLERANCE = 1e-5


def _check_outline(ob: Obstacle) -> None:
    """Polygonize *ob* at :data:`CHECKED_TOLERANCE`; ConfigError naming the curve's key if that is too big."""
    xmin, xmax, ymin, ymax = ob.bbox()
    ob.outline(CHECKED_TOLERANCE * float(np.hypot(xmax - xmin, ymax - ymin)))


def _bbox_of(ring: np.ndarray, tolerance: float) -> tuple[float, float, float, float]:
    """The ring's bounds grown by *tolerance*: a box that surely holds the region the ring approximates."""
    return (float(ring[:, 0].min() - tolerance), float(ring[:, 0].max() + tolerance),
            float(ring[:, 1].min() - tolerance), float(ring[:, 1].max() + tolerance))


@dataclasses.dataclass(frozen=True)
class CurveTwoLines(Obstacle):
    """The region of two straight lines AB, AC and one curve (Fig. 5); see the module docstring."""

    name: ClassVar[str] = "curve-two-lines"
    description: ClassVar[str] = ("two lines AB, AC and a curve (Fig. 5): curve = \"f(x)\", a, b, c; inside iff "
                                  "a.x <= x <= b.x, in the wedge at A between AB and AC, and y <= f(x)")
    curve: str
    a: tuple[float, ...]
    b: tuple[float, ...]
    c: tuple[float, ...]

    def __post_init__(self) -> None:
        f = Expression.parse(self.curve, "curve")
        (ax, ay), (bx, by), (cx, cy) = check_point(self.a, "a"), check_point(self.b, "b"), check_point(self.c, "c")
        if not bx > ax:
            raise ConfigError("b", f"B must lie right of A (b.x > a.x = {ax:g}), got b.x = {bx:g}")
        if not cx > ax:
            raise ConfigError("c", f"C must lie right of A (c.x > a.x = {ax:g}), got c.x = {cx:g}")
        sab, sac = (by - ay) / (bx - ax), (cy - ay) / (cx - ax)
        if sab == sac:
            raise ConfigError("c", "A, B and C are collinear: the wedge between AB and AC is empty")
        ys = _finite(f, ax, bx, "curve")
        if not on_curve(f, self.c):
            raise ConfigError("c", f"C = {list(self.c)} does not lie on the curve {self.curve!r} "
                                   f"(f({cx:g}) = {float(f(np.array([cx]))[0]):.6g})")
        fa = float(f(np.array([ax]))[0])
        if ay > fa + 1e-4 * (1.0 + abs(ay)):
            raise ConfigError("a", f"A = {list(self.a)} lies above the curve (f({ax:g}) = {fa:.6g}); the "
                                   "region is below the curve")
        xs = np.linspace(ax, bx, _PROBES)
        low = ay + min(sab, sac) * (xs - ax)
        gap = ys - low
        if (gap[1:] < -1e-4 * (1.0 + np.abs(low[1:]))).any():
            x_bad = xs[1:][np.argmax(gap[1:] < -1e-4 * (1.0 + np.abs(low[1:])))]
            raise ConfigError("curve", f"the curve dips below the lower line at x = {x_bad:.6g}: the region "
                                       "would fall apart; move B or A so the lower line runs under the curve")
        object.__setattr__(self, "_f", f)
        _check_outline(self)

    # geometry ---------------------------------------------------------------------------------------------

    @property
    def expression(self) -> Expression:
        """The parsed curve."""
        return self._f  # type: ignore[attr-defined]

    def slopes(self) -> tuple[float, float]:
        """Slopes (lower, upper) of the two lines from A (for x > a.x)."""
        (ax, ay), (bx, by), (cx, cy) = self.a, self.b, self.c
        sab, sac = (by - ay) / (bx - ax), (cy - ay) / (cx - ax)
        return min(sab, sac), max(sab, sac)

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The paper's test (Fig. 5): free if x < a.x or x > b.x or the direction A->P lies outside the angle
        between A->B and A->C (:func:`curveplan.geometry.in_angle`); otherwise inside iff y <= f(x)."""
        a, b, c = (np.asarray(p, dtype=float) for p in (self.a, self.b, self.c))
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        inside = (x >= a[0]) & (x <= b[0]) & in_angle(x, y, a, b, c)
        inside[inside] = y[inside] <= self.expression(x[inside])
        return inside

    def outline(self, tolerance: float) -> np.ndarray:
        from scipy.optimize import brentq  # here, not at the top: scipy.optimize costs 0.1 s to import

        (ax, ay), bx = self.a, self.b[0]
        low, high = self.slopes()
        f = self.expression
        upper_line = lambda x: ay + high * (np.asarray(x, dtype=float) - ax)  # noqa: E731
        # Breakpoints where the curve crosses the upper line: there the upper boundary switches piece.
        # C is on both by definition, so it is always one; so is every probe where they meet exactly (a sign
        # test between neighbouring probes misses a crossing that lands on a probe).
        xs = np.linspace(ax, bx, _PROBES)
        d = f(xs) - upper_line(xs)
        found = {ax, bx, *xs[1:-1][d[1:-1] == 0.0]}
        if ax < self.c[0] < bx:
            found.add(self.c[0])
        for i in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0):
            found.add(brentq(lambda s: float(f(np.array([s]))[0] - upper_line(s)), xs[i], xs[i + 1], xtol=1e-13))
        cuts = sorted(float(u) for u in found)
        top: list[np.ndarray] = []
        for u0, u1 in zip(cuts[:-1], cuts[1:]):
            mid = 0.5 * (u0 + u1)
            if float(f(np.array([mid]))[0]) >= float(upper_line(mid)):
                piece = np.array([[u0, upper_line(u0)], [u1, upper_line(u1)]])
            else:
                us = polygonize(f, u0, u1, tolerance, "curve")
                piece = np.column_stack([us, f(us)])
            top.append(piece if not top else piece[1:])
        upper = np.concatenate(top)
        upper[0] = (ax, ay)
        # The right side is the cut x = b.x from the upper boundary down to the lower line, then back to A.
        bottom = np.array([[bx, ay + low * (bx - ax)]])
        ring = np.concatenate([upper, bottom])
        if np.allclose(ring[-1], ring[-2], rtol=0.0, atol=1e-12):
            ring = ring[:-1]
        return ring

    def bbox(self) -> tuple[float, float, float, float]:
        tol = 1e-4 * (1.0 + abs(self.b[0] - self.a[0]))
        return _bbox_of(self.outline(tol), tol)


@dataclasses.dataclass(frozen=True)
class TwoCurves(Obstacle):
    """The region between two curves from their intersection A to their intersection B (Fig. 6)."""

    name: ClassVar[str] = "two-curves"
    description: ClassVar[str] = ("between two curves (Fig. 6): upper = \"f(x)\", lower = \"g(x)\", a, b (their "
                                  "intersections); inside iff a.x <= x <= b.x and g(x) <= y <= f(x)")
    upper: str
    lower: str
    a: tuple[float, ...]
    b: tuple[float, ...]

    def __post_init__(self) -> None:
        fu, fl = Expression.parse(self.upper, "upper"), Expression.parse(self.lower, "lower")
        (ax, ay), (bx, by) = check_point(self.a, "a"), check_point(self.b, "b")
        if not bx > ax:
            raise ConfigError("b", f"B must lie right of A (b.x > a.x = {ax:g}), got b.x = {bx:g}")
        yu, yl = _finite(fu, ax, bx, "upper"), _finite(fl, ax, bx, "lower")
        for key, point in (("a", self.a), ("b", self.b)):
            for name, f in (("upper", fu), ("lower", fl)):
                if not on_curve(f, point):
                    value = float(f(np.array([point[0]]))[0])
                    raise ConfigError(key, f"{key.upper()} = {list(point)} does not lie on the {name} curve "
                                           f"{f.text!r} ({name}({point[0]:g}) = {value:.6g}); A and B are the "
                                           "curves' intersection points")
        xs = np.linspace(ax, bx, _PROBES)
        slack = 1e-4 * (1.0 + np.abs(yu))
        if (yu < yl - slack).any():
            raise ConfigError("upper", f"the upper curve falls below the lower one at x = "
                                       f"{xs[np.argmax(yu < yl - slack)]:.6g}: A and B must be consecutive "
                                       "intersections with upper above lower between them")
        chord = ay + (by - ay) / (bx - ax) * (xs - ax)
        off = (chord > yu + slack) | (chord < yl - slack)
        if off.any():
            raise ConfigError("b", f"the chord AB leaves the region at x = {xs[np.argmax(off)]:.6g}; the "
                                   "paper's angle test needs it between the curves")
        object.__setattr__(self, "_fu", fu)
        object.__setattr__(self, "_fl", fl)
        _check_outline(self)

    @property
    def upper_expression(self) -> Expression:
        """The parsed upper curve."""
        return self._fu  # type: ignore[attr-defined]

    @property
    def lower_expression(self) -> Expression:
        """The parsed lower curve."""
        return self._fl  # type: ignore[attr-defined]

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The paper's test (Fig. 6): free if x < a.x or x > b.x; otherwise theta, the angle of A->P
        counterclockwise from the chord A->B in [0, 2 pi) (measuring from the chord, not from the x-axis,
        removes the wrap-around the paper's |theta_p - theta_1| leaves implicit): on or above the chord
        (theta <= pi) inside iff y <= upper(x), below it inside iff y >= lower(x). The record guarantees the
        chord runs between the curves, so this is exactly the region between them."""
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        e = b - a
        dx, dy = x - a[0], y - a[1]
        theta = np.arctan2(e[0] * dy - e[1] * dx, e[0] * dx + e[1] * dy)
        theta = np.where(theta < 0.0, theta + 2.0 * np.pi, theta)
        inside = (x >= a[0]) & (x <= b[0])
        above = inside & (theta <= np.pi)
        below = inside & ~above
        out = np.zeros(x.shape, dtype=bool)
        out[above] = y[above] <= self.upper_expression(x[above])
        out[below] = y[below] >= self.lower_expression(x[below])
        return out

    def outline(self, tolerance: float) -> np.ndarray:
        (ax, ay), (bx, by) = self.a, self.b
        xu = polygonize(self.upper_expression, ax, bx, tolerance, "upper")
        xl = polygonize(self.lower_expression, ax, bx, tolerance, "lower")
        top = np.column_stack([xu, self.upper_expression(xu)])
        bottom = np.column_stack([xl, self.lower_expression(xl)])[::-1]
        top[0], top[-1] = (ax, ay), (bx, by)
        return np.concatenate([top, bottom[1:-1]])

    def bbox(self) -> tuple[float, float, float, float]:
        tol = 1e-4 * (1.0 + abs(self.b[0] - self.a[0]))
        return _bbox_of(self.outline(tol), tol)


@curveplan.hookimpl
def curveplan_register_obstacle_kinds() -> list[type[Obstacle]]:
    return [CurveTwoLines, TwoCurves]
