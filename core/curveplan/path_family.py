"""The path-family contract: curves from a scenario's start to its goal, parametrized by k decision variables.

Re-exported by :mod:`curveplan.interfaces` with the other contracts; see there for the array layout.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .contract import Contract, as_population
from .fit import fit as fit_polyline
from .fit import least_squares_at
from .options import require_dims

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["PathFamily", "simpson_weights"]


class PathFamily(Contract, abc.ABC):
    """A family of curves from a scenario's start to its goal, parametrized by k decision variables.

    Built once per problem: ``Family(scenario, options, samples=700)``. It may raise
    :class:`~curveplan.errors.InapplicableError` when the scenario does not suit it.

    A subclass implements the hooks under "to override" below: :meth:`_variables`, :meth:`_points` and
    :meth:`_derivative` always; :meth:`_control_points`, :meth:`_acceleration_bound`,
    :meth:`_chord_acceleration_bounds`, :meth:`_chord_issue`,
    :meth:`_chord_breaks` and :meth:`_fit` where it can do better than the default. Everything else calls the
    hooks through the public methods, which check shapes (as pymoo's ``evaluate`` calls ``_evaluate``). The
    curve parameter t runs over [0, 1]; ``t=None`` means the family's ``samples`` equally spaced values, for
    which subclasses should cache what they can.

    :param scenario: start, goal and the control-point search box.
    :param options: an instance of the family's ``Options``.
    :param samples: the number n of curve points checked and used for the length (the paper: 700).
    :cvar has_acceleration_bound: whether the family implements :meth:`_acceleration_bound`, which
        :meth:`polyline` and so the verification of its routes need; set by the class itself.
    :cvar dims: the scenario dimensions the family handles, ``(2,)`` by default; ``(2, 3)`` for a family
        whose points have the scenario's ``dim`` coordinates; :data:`curveplan.plugin.ANY_DIMS` for one that
        also works in an arm's configuration space (one coordinate per joint).
    """

    has_acceleration_bound: ClassVar[bool] = False
    #: the dimensions of the scenarios the family draws curves in: (2,) unless the family says (2, 3); a
    #: scenario of another dimension makes it inapplicable (checked before the family is built for a run).
    dims: ClassVar[tuple[int, ...]] = (2,)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.has_acceleration_bound = cls._acceleration_bound is not PathFamily._acceleration_bound

    def __init__(self, scenario: Scenario, options: Any = None, samples: int = 700) -> None:
        require_dims("path family", self.name, self.dims, scenario.dim)
        super().__init__(options)
        self.scenario = scenario
        self.samples = int(samples)
        self.t = np.linspace(0.0, 1.0, self.samples)
        names, lower, upper = self._variables()
        self.variables: tuple[str, ...] = tuple(names)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self._simpson_weights = simpson_weights(self.t)

    @property
    def n_var(self) -> int:
        """The number k of decision variables."""
        return len(self.variables)

    def points(self, params: Any, t: np.ndarray | None = None) -> np.ndarray:
        """Curve points, shape (P, n, d), for decision variables (P, k) or (k,) at parameters *t* (n,)."""
        return self._points(as_population(params, self.n_var, self.name), t)

    def derivative(self, params: Any, t: np.ndarray | None = None, order: int = 1) -> np.ndarray:
        """The *order*-th derivative dP/dt, shape (P, n, d), at parameters *t*."""
        return self._derivative(as_population(params, self.n_var, self.name), t, order)

    def length(self, params: Any) -> np.ndarray:
        """Arc length of each curve, shape (P,): by default Simpson's rule over |P'(t)| at the ``samples``
        points (a family with kinks between its samples gives its exact length instead: :meth:`_length`)."""
        return self._length(as_population(params, self.n_var, self.name))

    def control_points(self, params: Any) -> np.ndarray | None:
        """The control polygon of each curve, shape (P, m, d), for plots; None when the family has none."""
        return self._control_points(as_population(params, self.n_var, self.name))

    def curvature(self, params: Any, t: np.ndarray | None = None) -> np.ndarray:
        """Unsigned curvature |P' x P''| / |P'|^3 of each curve, shape (P, n), at parameters *t* (in the plane
        |x'y'' - y'x''| / |P'|^3).

        Where the speed |P'| vanishes the curvature is undefined and returned as inf.
        """
        d1, d2 = self.derivative(params, t, 1), self.derivative(params, t, 2)
        if d1.shape[-1] == 2:
            cross = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
        elif d1.shape[-1] == 3:
            cross = np.sqrt((np.cross(d1, d2) ** 2).sum(axis=-1))
        else:  # |P' x P''| in any dimension, by Lagrange's identity |a|^2 |b|^2 - (a . b)^2
            gram = (d1**2).sum(axis=-1) * (d2**2).sum(axis=-1) - (d1 * d2).sum(axis=-1) ** 2
            cross = np.sqrt(np.maximum(gram, 0.0))
        speed3 = (d1**2).sum(axis=-1) ** 1.5
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(speed3 > 0.0, cross / np.where(speed3 > 0.0, speed3, 1.0), np.inf)

    def acceleration_bound(self, params: Any) -> np.ndarray:
        """An upper bound (P,) of |P''(t)| over [0, 1] for each curve (:meth:`_acceleration_bound`).

        :raises TypeError: the family gives no bound (``has_acceleration_bound`` is False).
        :raises ValueError: the hook's answer is not one number per route.
        """
        X = as_population(params, self.n_var, self.name)
        bound = np.asarray(self._acceleration_bound(X), dtype=float)
        if bound.shape != (len(X),):
            raise ValueError(f"{self.name}: _acceleration_bound must give shape ({len(X)},), got {bound.shape}")
        return bound

    def chord_acceleration_bounds(self, params: Any, t: Any) -> np.ndarray:
        """Upper bounds (P, J - 1) of |P''| over each interval [t_j, t_(j+1)] of the sorted parameters *t* (J,)
        (:meth:`_chord_acceleration_bounds`): never above :meth:`acceleration_bound`, and below it where the
        family knows where its curves bend (a B-spline's knot spans). The continuous test refines a chord by
        its own bound (:meth:`~curveplan.RouteProblem.violations`).

        :raises ValueError: the hook's answer is not one number per route and interval.
        """
        X = as_population(params, self.n_var, self.name)
        t = np.asarray(t, dtype=float)
        bound = np.asarray(self._chord_acceleration_bounds(X, t), dtype=float)
        if bound.shape != (len(X), len(t) - 1):
            raise ValueError(f"{self.name}: _chord_acceleration_bounds must give shape ({len(X)}, {len(t) - 1}), "
                             f"got {bound.shape}")
        return bound

    def chord_issue(self) -> str | None:
        """Why the chords between the ``samples`` do not stay within h^2 / 8 x :meth:`acceleration_bound` of
        the curves (:meth:`_chord_issue`), or None; the continuous test refuses the family when there is one."""
        issue = self._chord_issue()
        if issue is not None and not isinstance(issue, str):
            raise TypeError(f"{self.name}: _chord_issue must give a str or None, got {type(issue).__name__}")
        return issue

    def chord_breaks(self) -> np.ndarray:
        """The sorted, distinct indices (b,) of the samples at which the curve may have a kink
        (:meth:`_chord_breaks`), where the continuous test's chords end.

        :raises ValueError: the hook's answer is not integers in [0, samples - 1].
        """
        breaks = np.asarray(self._chord_breaks())
        if breaks.ndim != 1 or (breaks.size and (breaks.dtype.kind not in "iu" or breaks.min() < 0
                                                 or breaks.max() >= self.samples)):
            raise ValueError(f"{self.name}: _chord_breaks must give sample indices in [0, {self.samples - 1}], got "
                             f"{breaks!r}")
        return np.unique(breaks)

    def fit_at(self, t: Any, target: Any, guess: Any = None) -> np.ndarray:
        """The decision variables (k,) whose curve's points at the parameters *t* (n,) come closest to
        *target* (n, d) in the least-squares sense (:meth:`_fit`), from *guess* (k,) where the hook iterates.
        Not clipped to the bounds. What :func:`curveplan.fit.fit` fits a polyline with.

        :raises ValueError: the shapes disagree.
        """
        t, target = np.asarray(t, dtype=float), np.asarray(target, dtype=float)
        d = self.scenario.dim
        if t.ndim != 1 or target.shape != (len(t), d):
            raise ValueError(f"{self.name}: fit_at expected parameters (n,) and targets (n, {d}), got {t.shape} and "
                             f"{target.shape}")
        if guess is not None:
            guess = as_population(guess, self.n_var, self.name)[0]
        x = np.asarray(self._fit(t, target, guess), dtype=float)
        if x.shape != (self.n_var,):
            raise ValueError(f"{self.name}: _fit must give shape ({self.n_var},), got {x.shape}")
        return x

    def fit(self, polyline: Any) -> np.ndarray:
        """The decision variables (k,) of the family's curve closest to *polyline* (V, d), within the bounds:
        :func:`curveplan.fit.fit`, where the algorithm is described."""
        return fit_polyline(self, polyline)

    def polyline_size(self, params: Any, tolerance: float) -> np.ndarray:
        """The number of points (P,) :meth:`polyline` needs for each curve to stay within *tolerance*.

        Between t0 and t0 + h a chord deviates from a C2 curve by at most h^2 / 8 max|P''| (the error of
        linear interpolation), so the count follows from :meth:`acceleration_bound`; at least ``samples``.
        """
        X = as_population(params, self.n_var, self.name)
        with np.errstate(invalid="ignore", over="ignore"):
            need = 1.0 + np.ceil(np.sqrt(self.acceleration_bound(X) / (8.0 * tolerance)))
        return np.maximum(np.nan_to_num(need, nan=np.inf), self.samples)

    def polyline(self, params: Any, tolerance: float) -> np.ndarray:
        """Points (P, N, d) at equally spaced t whose chords stay within *tolerance* of each curve (N the
        largest :meth:`polyline_size` of the population, which callers bound). A route whose polyline keeps a
        distance d from an obstacle keeps at least d - tolerance: the basis of a conservative verification.
        """
        X = as_population(params, self.n_var, self.name)
        n = int(np.max(self.polyline_size(X, tolerance)))
        return self._points(X, None if n == self.samples else np.linspace(0.0, 1.0, n))  # None: the samples' t

    # -- to override ----------------------------------------------------------------------------------------
    # Required: _variables, _points, _derivative. Optional, with the defaults below: _length, _control_points,
    # _acceleration_bound, _chord_acceleration_bounds, _chord_issue, _chord_breaks, _fit. Called only through
    # the public methods above; _combine is a helper for families linear in their control points.

    @abc.abstractmethod
    def _variables(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Names of the k decision variables, their lower and upper bounds (k,) each."""

    @abc.abstractmethod
    def _points(self, params: np.ndarray, t: np.ndarray | None) -> np.ndarray:
        """(P, k) -> (P, n, d) at *t*, or at ``self.t`` when *t* is None."""

    @abc.abstractmethod
    def _derivative(self, params: np.ndarray, t: np.ndarray | None, order: int) -> np.ndarray:
        """(P, k) -> (P, n, d), the *order*-th derivative with respect to t."""

    def _length(self, params: np.ndarray) -> np.ndarray:
        """(P, k) -> arc lengths (P,). The default is Simpson's rule over |P'(t)| at the samples.

        The rule is scipy.integrate.simpson's (Cartwright's correction for an even count), applied as a
        fixed weight vector so that a population costs one matrix product. The speed is summed per
        coordinate rather than with ``np.linalg.norm`` or ``np.hypot``, which are several times slower
        on these shapes here (benchmarks/), from one array of squares. It is exact to the rule's order only
        where |P'| is smooth; a family whose speed jumps between samples (a polyline) overrides it.
        """
        squares = np.square(self._derivative(params, None, 1))  # (P, n, d), d >= 2; each plane contiguous
        speed = squares[..., 0] + squares[..., 1]
        for j in range(2, squares.shape[-1]):
            speed += squares[..., j]
        return np.sqrt(speed, out=speed) @ self._simpson_weights

    def _control_points(self, params: np.ndarray) -> np.ndarray | None:
        """(P, k) -> the control polygons (P, m, d) for plots; None (the default) when the family has none."""
        return None

    def _acceleration_bound(self, params: np.ndarray) -> np.ndarray:
        """(P, k) -> an upper bound (P,) of |P''(t)| over [0, 1] for each curve, needed by :meth:`polyline` and
        by the continuous test (:meth:`~curveplan.RouteProblem.violations`).

        A family that cannot bound it leaves this as is (``has_acceleration_bound`` is then False), and
        routes of that family can be neither verified nor tested continuously.
        """
        raise TypeError(f"path family {self.name!r} gives no bound of |P''(t)|; its routes cannot be verified")

    def _chord_acceleration_bounds(self, params: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(P, k), t (J,) -> upper bounds (P, J - 1) of |P''| over each [t_j, t_(j+1)]; by default
        :meth:`_acceleration_bound` for every interval."""
        return np.repeat(self._acceleration_bound(params)[:, None], len(t) - 1, axis=1)

    def _chord_issue(self) -> str | None:
        """Why the chords between this family's ``samples`` do not stay within h^2 / 8 x
        :meth:`_acceleration_bound` of its curves (e.g. kinks between samples), or None (the default)."""
        return None

    def _chord_breaks(self) -> np.ndarray:
        """Indices of the samples at which the curve may have a kink (|P''| unbounded there, as at a degree-1
        B-spline's knots): the continuous test's chords, which may join samples several steps apart
        (:attr:`~curveplan.RouteProblem.chord_stride`), end at each of them. None by default."""
        return np.empty(0, dtype=np.int64)

    def _fit(self, t: np.ndarray, target: np.ndarray, guess: np.ndarray | None) -> np.ndarray:
        """The decision variables (k,) minimizing the squared distances between the curve's points at *t*
        (n,) and *target* (n, d), starting from *guess* (k,) when given (else the middle of the bounds).

        The default is scipy.optimize.least_squares within the bounds
        (:func:`curveplan.fit.least_squares_at`); a family whose points are linear in its decision variables
        overrides it with the exact linear solve (:func:`curveplan.fit.fit_control_points` for control points).
        """
        return least_squares_at(self, t, target, guess)

    @staticmethod
    def _combine(basis: np.ndarray, control: np.ndarray) -> np.ndarray:
        """Control points (P, m, d) weighted by a basis (n, m): points (P, n, d), for families that are
        linear in their control points (Bezier, B-spline).

        Computed coordinate-plane first, as one matrix product (d P, m) @ (m, n) (a third faster than the
        batched (d, P, m) @ (m, n) at the paper's sizes), and returned as a (P, n, d) view, so that each
        coordinate ``points[..., j]`` is contiguous for the checkers.
        """
        P, m, d = control.shape
        planes = control.transpose(2, 0, 1).reshape(d * P, m) @ np.ascontiguousarray(basis.T)
        return planes.reshape(d, P, -1).transpose(1, 2, 0)


def simpson_weights(t: np.ndarray) -> np.ndarray:
    """w such that ``y @ w == scipy.integrate.simpson(y, x=t)`` for every y sampled at the equally spaced t.

    Written out rather than taken from ``simpson(np.eye(n), x=t)``: importing scipy.integrate costs a third
    of a second at start-up, and the identity matrix is n x n. With spacing h: the composite rule
    h/3 (1, 4, 2, 4, ..., 4, 1) over an odd number of points; for an even number, that rule over all but the
    last point plus Cartwright's correction of the last interval, which for equal spacing weighs the last
    three points -h/12, 2h/3, 5h/12 (scipy >= 1.11). Two points: the trapezoid.
    """
    n = len(t)
    h = (t[-1] - t[0]) / (n - 1)
    w = np.zeros(n)
    if n == 2:
        w[:] = h / 2.0
        return w
    odd = n if n % 2 else n - 1
    w[:odd:2] = 2.0 * h / 3.0
    w[1:odd:2] = 4.0 * h / 3.0
    w[0] = w[odd - 1] = h / 3.0
    if odd < n:
        w[-3:] += (-h / 12.0, 2.0 * h / 3.0, 5.0 * h / 12.0)
    return w
