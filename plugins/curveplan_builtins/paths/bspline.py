"""Plugin: the clamped B-spline path family, from the scenario's start to its goal.

A B-spline of degree p with m + 2 control points C0 ... C(m+1): C0 is the start, C(m+1) the goal and the
m = ``control_points`` inner ones are the decision variables, x then y (then z; q0 ... q(d-1) in a d-D
configuration space) of each (C1x, C1y, C2x, ...), each bounded by the scenario's control-point search box.
The knot vector is clamped (p + 1 zeros and p + 1 ones,
so the curve starts at C0 and ends at C(m+1)) with m + 1 - p equally spaced interior knots. Unlike a Bezier
curve of high degree, a B-spline keeps the degree low and each control point moves the curve only over
p + 1 knot spans, which is what a route through several passages (``demo/slalom``) needs.

Evaluation uses scipy.interpolate's B-spline machinery: ``BSpline.design_matrix`` gives the basis at the
samples, and the r-th derivative is the B-spline of degree p - r on the inner knots whose control points are
the r-th scaled differences of C (the knots and coefficients ``BSpline.derivative`` builds). Both are folded
into one dense matrix per derivative order, cached for the default samples, so that a whole population
evaluates in one matrix product.

By the convex-hull property, |P''(t)| never exceeds the largest norm of the second-derivative spline's
control points: the bound :meth:`PathFamily.polyline` needs to verify routes. A degree-1 spline is a polyline
with kinks at the knots, where that bound does not apply; its verification polyline therefore samples every
knot, which makes it exact, and the continuous test needs samples that include every knot.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

import curveplan
from curveplan import ConfigError, PathFamily
from curveplan.plugin import ANY_DIMS, axis_names, fit_control_points, require_range


def clamped_knots(n_control: int, degree: int) -> np.ndarray:
    """The clamped, uniform knot vector on [0, 1] for *n_control* control points: length n_control + degree + 1."""
    interior = np.linspace(0.0, 1.0, n_control - degree + 1)[1:-1]
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def derivative_operator(knots: np.ndarray, degree: int, order: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The r-th derivative of a B-spline as a B-spline: ``(D, knots_r, degree - r)``.

    D (n - r, n) maps the control points c (n, ...) to those of the derivative, ``D @ c``; the derivative
    lives on ``knots[r:-r]``. One step is c'_i = p (c_(i+1) - c_i) / (t_(i+p+1) - t_(i+1)).
    """
    n = len(knots) - degree - 1
    D = np.eye(n)
    t, p = knots, degree
    for _ in range(order):
        span = t[p + 1: p + 1 + D.shape[0] - 1] - t[1: D.shape[0]]
        step = (np.eye(D.shape[0])[1:] - np.eye(D.shape[0])[:-1]) * (p / span)[:, None]
        D = step @ D
        t, p = t[1:-1], p - 1
    return D, t, p


class BSplinePath(PathFamily):
    """Clamped B-spline from start to goal whose inner control points are the decision variables."""

    name = "bspline"
    dims = ANY_DIMS  # the plane, space and the configuration space of an arm (one coordinate per joint)
    description = "clamped uniform B-spline (cubic, 4 free control points by default) whose control points are searched"

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: the number m of free control points (besides start and goal); at least degree - 1 and at least 1.
        control_points: int = 4
        #: degree p of the spline (3: cubic, C2 at the knots).
        degree: int = 3

        def __post_init__(self) -> None:
            require_range(self.degree, "degree", 1, 25)
            require_range(self.control_points, "control_points", high=1000)
            need = max(1, self.degree - 1)
            if self.control_points < need:
                raise ConfigError("control_points", f"a degree-{self.degree} B-spline needs at least {need} free "
                                  f"control points (degree + 1 in all, with start and goal), got "
                                  f"{self.control_points}")

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.knots = clamped_knots(self.options.control_points + 2, self.options.degree)
        self._cache: dict[int, np.ndarray] = {}

    def _variables(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        box, d = self.scenario.search_box, self.scenario.dim
        count = self.options.control_points
        axes = axis_names(d)
        names = [f"C{1 + j // d}{axes[j % d]}" for j in range(d * count)]
        return names, np.tile(box[0::2], count), np.tile(box[1::2], count)

    def _control_points(self, params: np.ndarray) -> np.ndarray:
        d = self.scenario.dim
        inner = params.reshape(len(params), self.options.control_points, d)
        out = np.empty((len(params), self.options.control_points + 2, d))
        out[:, 0], out[:, -1], out[:, 1:-1] = self.scenario.start, self.scenario.goal, inner
        return out

    def basis(self, t: np.ndarray | None, order: int = 0) -> np.ndarray:
        """The dense matrix B (n_t, m + 2) with ``B @ C`` the *order*-th derivative at *t* (cached for None)."""
        if t is None and order in self._cache:
            return self._cache[order]
        x = self.t if t is None else np.clip(np.asarray(t, dtype=float), 0.0, 1.0)
        from scipy.interpolate import BSpline  # here, not at the top: scipy.interpolate costs 0.2 s to import

        D, knots, degree = derivative_operator(self.knots, self.options.degree, order)
        design = BSpline.design_matrix(x, knots, degree)
        # D is the identity for the points; otherwise sparse (degree + 1 nonzeros a row) times D costs
        # n_t (p + 1) (m + 2) operations, not the n_t (m + 2)^2 of a dense product
        basis = design.toarray() if order == 0 else np.asarray(design @ D)
        if t is None:
            self._cache[order] = basis
        return basis

    def _points(self, params: np.ndarray, t: np.ndarray | None) -> np.ndarray:
        return self._combine(self.basis(t), self._control_points(params))

    def _fit(self, t: np.ndarray, target: np.ndarray, guess: np.ndarray | None) -> np.ndarray:
        return fit_control_points(self.basis(t), target, self.scenario.start, self.scenario.goal)

    def _derivative(self, params: np.ndarray, t: np.ndarray | None, order: int) -> np.ndarray:
        if order > self.options.degree:
            return np.zeros((params.shape[0], self.samples if t is None else len(t), self.scenario.dim))
        return self._combine(self.basis(t, order), self._control_points(params))

    def _length(self, params: np.ndarray) -> np.ndarray:
        if self.options.degree > 1:
            return super()._length(params)
        # a degree-1 spline is its control polygon: its speed jumps at the knots, where Simpson's rule over
        # the samples errs by up to 1e-3 of the length; the sum of the segments is exact
        return np.linalg.norm(np.diff(self._control_points(params), axis=1), axis=-1).sum(axis=1)

    def _acceleration_bound(self, params: np.ndarray) -> np.ndarray:
        if self.options.degree < 2:
            return np.zeros(params.shape[0])  # straight pieces; polyline() samples every kink
        D, _, _ = derivative_operator(self.knots, self.options.degree, 2)
        second = np.einsum("ij,pjd->pid", D, self._control_points(params))
        return np.linalg.norm(second, axis=-1).max(axis=1)

    def _chord_acceleration_bounds(self, params: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Per interval [t_j, t_(j+1)], the largest norm of the second-derivative spline's control points that
        act on a knot span the interval meets (on a span of the degree-q spline P'', q = p - 2, only control
        points s - q ... s are nonzero: the convex-hull property span by span). At most the whole curve's
        bound; much less where the curve bends in a few spans only. For a cubic (P'' piecewise linear) the
        exact maximum of |P''| over the interval where that is less."""
        if self.options.degree < 2:
            return np.zeros((params.shape[0], len(t) - 1))
        D, knots, q = derivative_operator(self.knots, self.options.degree, 2)
        norms = np.linalg.norm(np.einsum("ij,pjd->pid", D, self._control_points(params)), axis=-1)  # (P, n - 2)
        n = norms.shape[1]
        # each knot span s (q <= s < n) of P'' bounded by its q + 1 control points
        span = np.lib.stride_tricks.sliding_window_view(norms, q + 1, axis=1).max(axis=-1)  # (P, n - q): s = q..n-1
        lo = np.clip(np.searchsorted(knots, t[:-1], side="right") - 1, q, n - 1)  # the span holding t_j
        hi = np.clip(np.searchsorted(knots, t[1:], side="left") - 1, q, n - 1)  # the span reaching t_(j+1)
        s = np.arange(q, n)
        meets = (s[None, :] >= lo[:, None]) & (s[None, :] <= np.maximum(hi, lo)[:, None])  # (J - 1, spans)
        bound = np.where(meets[None], span[:, None, :], 0.0).max(axis=-1)
        if q != 1:
            return bound
        # a cubic's P'' is piecewise linear (its control points its values at the knots), so |P''| is convex on
        # each knot span and at most its largest value at the interval's ends and the knots inside it: the
        # exact maximum (the ends' values, computed, raised by 1e-9 of themselves for rounding), never above
        # the spans' bound
        ends = np.linalg.norm(self._derivative(params, t, 2), axis=-1) * (1.0 + 1e-9)  # (P, J)
        where = knots[1:n + 1]  # the knot at which each control point of P'' is its value
        inside = (where[None, :] >= t[:-1, None]) & (where[None, :] <= t[1:, None])  # (J - 1, n)
        knots_inside = np.where(inside[None], norms[:, None, :], 0.0).max(axis=-1)
        exact = np.maximum(np.maximum(ends[:, :-1], ends[:, 1:]), knots_inside)
        return np.minimum(bound, exact)

    def _chord_issue(self) -> str | None:
        spans = self.options.control_points + 1
        if self.options.degree >= 2 or (self.samples - 1) % spans == 0:
            return None
        fit = 1 + spans * -(-(self.samples - 1) // spans)
        return (f"a degree-1 B-spline has kinks at its knots, which its {self.samples} samples miss; the continuous "
                f"test needs samples - 1 to be a multiple of {spans} (e.g. {fit})")

    def _chord_breaks(self) -> np.ndarray:
        if self.options.degree >= 2:
            return super()._chord_breaks()
        spans = self.options.control_points + 1
        return np.arange(spans + 1) * ((self.samples - 1) // spans)  # the knots' samples (see _chord_issue)

    def polyline(self, params: Any, tolerance: float) -> np.ndarray:
        """As :meth:`PathFamily.polyline`; for degree 1 the equally spaced t include every knot, so the
        polyline is the curve itself."""
        if self.options.degree >= 2:
            return super().polyline(params, tolerance)
        spans = self.options.control_points + 1
        n = 1 + spans * max(1, -(-(self.samples - 1) // spans))
        return self.points(params, np.linspace(0.0, 1.0, n))



@curveplan.hookimpl
def curveplan_register_path_families() -> list[type[PathFamily]]:
    return [BSplinePath]
