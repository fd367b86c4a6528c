"""Curve fitting: the decision variables of a family's curve closest to a polyline (the warm start's fits).

:func:`fit` is the algorithm, written once for every family against its public methods (``points``,
``derivative`` and :meth:`~curveplan.PathFamily.fit_at`, the family's fit at fixed curve parameters). A family
overrides only the hook behind ``fit_at``, ``PathFamily._fit``: a family whose curve is linear in its
decision variables with the exact linear solve (:func:`fit_control_points` for the Bezier and B-spline, the
polynomial's own), any other keeps the default, :func:`least_squares_at`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .refinement import Curves, feet_on, nearest, refine

if TYPE_CHECKING:
    from .path_family import PathFamily

__all__ = ["fit", "fit_all", "fit_at_all", "least_squares_at", "fit_control_points", "arc_length_points",
           "shifted_copies", "FIT_POINTS", "REPARAMETERIZATIONS"]

#: How many points of a polyline :func:`fit` fits the curve to.
FIT_POINTS = 101

#: How many rounds of re-parameterization :func:`fit` starts from (each two linear fits).
REPARAMETERIZATIONS = 6

#: How many times as many points of the polyline as targets :func:`_strays` compares the curve with.
_DENSE = 8

#: The most free variables for which :func:`fit_all` refines its third start with the first two, not after.
_TOGETHER = 16


def fit(family: PathFamily, polyline: Any, evaluations: int = 300) -> np.ndarray:
    """The decision variables (k,) of *family*'s curve closest to *polyline* (V, d), a route from the start
    to the goal, in the least-squares sense; within the bounds (:func:`fit_all` of the one polyline).

    The targets Q_i are the polyline's points at :data:`FIT_POINTS` equal shares of its arc length. First
    ``family.fit_at`` matches the curve's points at as many equally spaced parameters t to them (an exact linear
    solve for the linear families); then the decision variables x and one curve parameter u_i per target are
    refined together, minimizing sum_i |C_x(u_i) - Q_i|^2 (x within the bounds, u in [0, 1], at most
    *evaluations* evaluations of the curve per refinement: :func:`curveplan.refinement.refine`,
    Levenberg-Marquardt on the Jacobian's block structure), each refinement restarted from the targets' global
    foot points while some target has a nearer one (:func:`curveplan.refinement.recovered`); from the start of
    :func:`_start` and, unless that fits every target, also from u = t; the better end (the smaller largest
    distance) is kept, and where its curve strays from the polyline between two targets (:func:`_strays`) a
    third start is tried. Refining u makes the fit independent of how the family parametrizes its curves, so a
    curve of the family sampled as a polyline is fitted back to itself (tests/test_fit.py); fitting x alone,
    alternating with moving each u_i to its target's foot (Hoschek's parameter correction), converges far more
    slowly.

    On the 132 polylines the warm start fits on docs/warm-start.md's 14 cases and among 100 circles this
    took 4.5x less CPU than scipy.optimize.least_squares' trf on the dense Jacobian did (3-11x per case; a
    median fit of 0.02-0.3 s where it was 0.1-1.5 s), every fit's sum of squares the same or lower
    (docs/performance.md, "Fits"); fitting a problem's polylines together (:func:`fit_all`) is cheaper again
    where they take many steps.

    With ``evaluations=0`` the fit stops at that start: linear least squares at fixed parameters, then a few
    re-parameterizations (:data:`REPARAMETERIZATIONS` rounds of :func:`_start`), some 5-20 ms for the linear
    families; it does not always fit a curve of the family back to itself, and the warm start's searches
    ended in worse basins from such fits (on gen/corridor-1 and paper/combination-1; with 10 evaluations on
    corridor-1 too: docs/warm-start.md, "At scale"), so the warm start keeps the full refinement.

    :raises ValueError: *polyline* is not (V, d) with V >= 2 finite points and a positive length.
    """
    return fit_all(family, [polyline], evaluations)[0]


def fit_all(family: PathFamily, polylines: Sequence[Any], evaluations: int = 300) -> np.ndarray:
    """:func:`fit` of each of *polylines* (M of them, each (V_i, d)): the decision variables (M, k), computed
    together. Each step of the refinement is taken for every polyline still refining at once: one evaluation of
    the family for all their trial points (each curve at its own parameters u:
    :class:`curveplan.refinement.Curves`), their normal equations and damped steps stacked ((M, m, m) systems).
    A fit's own step costs tens of microseconds of arithmetic and hundreds of Python's, so the rounds cost about
    what one fit's steps do, and there are as many as the slowest fit takes steps: the warm start's fits of a
    problem took up to 2.5x less CPU than one after the other where they take many steps (paper/combination-1,
    gen/field-8), about the same on the one-obstacle scenes (docs/performance.md, "Issue 22, third pass"). Each
    polyline follows the path it follows alone (the same trials, dampings and stops, up to rounding).

    :raises ValueError: a polyline is not (V, d) with V >= 2 finite points and a positive length.
    """
    lines = list(polylines)
    n, count = FIT_POINTS, len(lines)
    t = np.linspace(0.0, 1.0, n)
    lower, upper = family.lower, family.upper
    if count == 0:
        return np.empty((0, family.n_var))
    target = np.stack([arc_length_points(line, t, family.scenario.dim) for line in lines])  # (M, n, d)
    free = lower < upper  # least_squares wants lower < upper; a variable with lower == upper stays there

    # family.fit_at's x at t, per polyline (the curves' check of affinity below needs fits to check)
    x0 = np.array([np.where(free, np.clip(family.fit_at(t, q), lower, upper), lower)
                   for q in target]).reshape(count, family.n_var)
    curves = Curves(family, free, x0, t)
    x, u = _start(curves, x0, np.tile(t, (count, 1)), target, free)
    if evaluations <= 0:
        return np.clip(x, lower, upper)
    # from the corrected start (_start) and, unless that fits every target to 1e-5 of the extent, also from
    # the plain one (targets at equal arc-length shares matched to equal steps of t); the better end wins:
    # each start alone has cases where it ends in a poor local minimum. Where the better end's curve leaves
    # the polyline between two targets, unseen by them (_strays), also from the targets matched to
    # parameters that move slowly at both ends (1 - cos(pi t)) / 2, as a clamped curve's do. The first two
    # are refined together, and for a family of at most _TOGETHER free variables the third too (in as many
    # rounds as the longest takes, not the sum: where a step's arithmetic is small, the rounds' Python is
    # the cost), each used only where it would have been tried; for more variables (an arm's B-spline, 56)
    # the arithmetic is the cost, and the third is refined only where it is tried.
    slow = (1.0 - np.cos(np.pi * t)) / 2.0
    together = 3 if free.sum() <= _TOGETHER else 2
    starts = [(x, u), (x0, np.tile(t, (count, 1))),
              (_matched(curves, np.tile(slow, (count, 1)), target, x0), np.tile(slow, (count, 1)))][:together]
    ends = _joint(curves, np.concatenate([s[0] for s in starts]), np.concatenate([s[1] for s in starts]),
                  np.concatenate([target] * together), free, evaluations)
    best = tuple(part[:count] for part in ends)
    far = 1e-5 * family.scenario.extent
    again = np.flatnonzero(best[0] > far)
    _keep_better(best, again, tuple(part[count:2 * count][again] for part in ends))
    strays = np.array([i for i in np.flatnonzero(best[0] > far)
                       if _strays(family, best[1][i], best[2][i], target[i], lines[i])], dtype=int)
    third = (tuple(part[2 * count:][strays] for part in ends) if together == 3 else
             _joint(curves, _matched(curves, np.tile(slow, (len(strays), 1)), target[strays], x0[strays]),
                    np.tile(slow, (len(strays), 1)), target[strays], free, evaluations))
    _keep_better(best, strays, third)
    return np.clip(best[1], lower, upper)


def _joint(curves: Curves, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
           evaluations: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`curveplan.refinement.refine` from *x* (M, k), *u* (M, n): each end's largest distance to its
    targets (M,), x, u."""
    if len(x) == 0:
        return np.empty(0), x, u
    x, u = refine(curves, x, u, target, free, evaluations)
    return np.abs(curves.at(x, u) - target).max(axis=(1, 2), initial=0.0), x, u


def _keep_better(best: tuple[np.ndarray, ...], chosen: np.ndarray, other: tuple[np.ndarray, ...]) -> None:
    """Replace, in *best* (far (M,), x (M, k), u (M, n)), the fits *chosen* whose end in *other* (the same,
    for the chosen ones) is nearer to the targets (strictly: on a tie the first start's end stays)."""
    nearer = other[0] < best[0][chosen]
    for kept, new in zip(best, other):
        kept[chosen[nearer]] = new[nearer]


def _strays(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray, polyline: Any) -> bool:
    """Whether the curve of *x* strays from *polyline* between two targets: whether one of its points at 7
    equal steps between some u_i and u_(i+1) is farther from the polyline's points at :data:`_DENSE` times the
    targets' density (a k-d tree) than twice the larger distance of the two targets plus those points' spacing.

    Such a stray (a hook at an end, a loop between two targets) costs the sum of squares next to nothing: a
    6-point B-spline fitted to one of the family's own curves, whose last control points were nearly in line
    with the goal, ran on past the goal along that line and back, 0.14 beyond it, with every target within
    2e-3 (tests/test_fit.py)."""
    n = len(target)
    dense = arc_length_points(polyline, np.linspace(0.0, 1.0, _DENSE * (n - 1) + 1), family.scenario.dim)
    spacing = float(np.sqrt(((dense[1] - dense[0]) ** 2).sum()))
    between = (u[:-1, None] + np.diff(u)[:, None] * np.linspace(0.0, 1.0, 9)[1:-1]).ravel()
    away = nearest(dense, family.points(x[None], between)[0])[0].reshape(n - 1, -1).max(axis=1)
    near = np.sqrt(((family.points(x[None], u)[0] - target) ** 2).sum(axis=1))
    return bool(np.any(away > 2.0 * np.maximum(near[:-1], near[1:]) + spacing))


def _start(curves: Curves, x: np.ndarray, u: np.ndarray, target: np.ndarray,
           free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint refinement's starting points (x (M, k), u (M, n)) of the fits of *x*, *u*, *target*
    (M, n, d): a few rounds from *x*, each trying two sets of parameters u (the targets' nearest points on
    the curve among 2,001 of its points, :func:`curveplan.refinement.feet_on`, kept in order along it:
    Hoschek's correction; and the parameters at the targets' arc-length shares of the curve), fitting x at
    each (all the fits together: :meth:`curveplan.refinement.Curves.matched`); the best residual so far is
    kept and the next round starts from it.

    Without it the refinement starts from targets at equal arc-length shares matched to equally spaced t,
    which for a curve whose speed varies a lot (a wiggly polynomial, control points bunched together) is far
    from the answer and ended in poor local minima at the bounds."""
    family = curves.family
    grid = np.linspace(0.0, 1.0, 2001)

    def error(x: np.ndarray, u: np.ndarray, aims: np.ndarray) -> np.ndarray:
        return ((curves.at(x, u) - aims) ** 2).sum(axis=(1, 2))

    shares = np.linspace(0.0, 1.0, target.shape[1])  # the targets' arc-length shares (see fit)
    best = [error(x, u, target), x.copy(), u.copy()]
    going = np.arange(len(x))  # a round that improves no candidate would be repeated as it is: those stop
    for _ in range(REPARAMETERIZATIONS):
        x, aims = best[1][going], target[going]
        curve = family.points(x, grid)  # (G, 2001, d)
        walked = np.concatenate([np.zeros((len(x), 1)),
                                 np.cumsum(np.sqrt((np.diff(curve, axis=1) ** 2).sum(axis=2)), axis=1)], axis=1)
        feet = grid[feet_on(curve, aims)]
        moving = walked[:, -1] > 0.0
        along = np.array([np.interp(shares, w / w[-1], grid) if w[-1] > 0.0 else shares for w in walked])
        improved = np.zeros(len(going), dtype=bool)
        for u, tried in ((np.maximum.accumulate(feet, axis=1), np.ones(len(x), dtype=bool)), (along, moving)):
            u[:, 0], u[:, -1] = 0.0, 1.0
            fitted = _matched(curves, u, aims, x)
            errors = error(fitted, u, aims)
            lower_error = tried & (errors < best[0][going])  # a tie keeps the earlier
            for kept, new in zip(best, (errors, fitted, u)):
                kept[going[lower_error]] = new[lower_error]
            improved |= lower_error
        going = going[improved]
        if len(going) == 0:
            break
    return best[1], best[2]


def fit_at_all(family: PathFamily, u: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``family.fit_at`` of each of M fits at its parameters *u* (M, n) to its *target* (M, n, d), clipped to
    the bounds (the fixed variables at theirs): (M, k), for an affine family in one stacked solve
    (:meth:`curveplan.refinement.Curves.matched`), else one by one."""
    u, target = np.asarray(u, dtype=float), np.asarray(target, dtype=float)
    free = family.lower < family.upper
    curves = Curves(family, free, np.empty((0, family.n_var)), np.linspace(0.0, 1.0, FIT_POINTS))
    return _matched(curves, u, target, np.repeat(((family.lower + family.upper) / 2.0)[None], len(u), axis=0))


def _matched(curves: Curves, u: np.ndarray, target: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """``family.fit_at`` of each fit at its *u* (M, n) to its *target* (M, n, d), from its *guess* (M, k),
    clipped to the bounds (the fixed variables at theirs): for an affine family all together
    (:meth:`curveplan.refinement.Curves.matched`), the fits it cannot solve (rank-deficient) and any other
    family's one by one."""
    family = curves.family
    lower, upper, free = family.lower, family.upper, curves.free
    if len(u) == 0:
        return np.empty((0, family.n_var))
    x, solved = curves.matched(u, target) if curves.affine else (np.empty((len(u), family.n_var)),
                                                               np.zeros(len(u), dtype=bool))
    for i in np.flatnonzero(~solved):
        x[i] = family.fit_at(u[i], target[i], guess[i])
    return np.where(free, np.clip(x, lower, upper), lower)


def least_squares_at(family: PathFamily, t: np.ndarray, target: np.ndarray,
                     guess: np.ndarray | None) -> np.ndarray:
    """``PathFamily._fit``'s default, for any family: the decision variables (k,) minimizing the squared
    distances between the curve's points at *t* (n,) and *target* (n, d), by scipy.optimize.least_squares
    within the bounds, starting from *guess* (k,) when given (else the middle of the bounds)."""
    from scipy.optimize import least_squares

    lower, upper = family.lower, family.upper
    free = lower < upper  # least_squares wants lower < upper; a variable with lower == upper stays there
    x = np.where(free, (lower + upper) / 2 if guess is None else np.clip(guess, lower, upper), lower)

    def residuals(z: np.ndarray) -> np.ndarray:
        x[free] = z
        return (family.points(x[None], t)[0] - target).ravel()

    x[free] = least_squares(residuals, x[free], bounds=(lower[free], upper[free])).x
    return x


def fit_control_points(basis: np.ndarray, target: np.ndarray, start: Any, goal: Any) -> np.ndarray:
    """``PathFamily._fit`` for a family whose curve is ``basis @ control`` with the first control point at
    *start*, the last at *goal* and the inner ones the decision variables, x then y (then z) of each (Bezier,
    B-spline): the linear least-squares solution for the inner control points, given the basis (n, m + 2) at
    the fit's parameters and the targets (n, d)."""
    ends = basis[:, :1] * np.asarray(start) + basis[:, -1:] * np.asarray(goal)
    inner, *_ = np.linalg.lstsq(basis[:, 1:-1], target - ends, rcond=None)
    return inner.ravel()


def arc_length_points(polyline: Any, shares: np.ndarray, dim: int = 2) -> np.ndarray:
    """The points (n, d) of *polyline* (V, d) at the given shares (n,) in [0, 1] of its arc length.

    :raises ValueError: *polyline* is not (V, *dim*) with V >= 2 finite points and a positive length.
    """
    line = np.asarray(polyline, dtype=float)
    if line.ndim != 2 or line.shape[0] < 2 or line.shape[1] != dim or not np.all(np.isfinite(line)):
        raise ValueError(f"fit: expected a polyline of shape (V, {dim}) with V >= 2 finite points, got "
                         f"{np.shape(polyline)}")
    s = np.concatenate([[0.0], np.cumsum(np.sqrt((np.diff(line, axis=0) ** 2).sum(axis=1)))])
    if not s[-1] > 0.0:
        raise ValueError("fit: the polyline has no length")
    at = shares * s[-1]
    return np.column_stack([np.interp(at, s, line[:, j]) for j in range(dim)])


def shifted_copies(x: np.ndarray, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward-difference copies of *x* (k,): one row per free variable (m of them), that variable shifted by
    its step h = 1e-7 max(1, |x_i|); the rows (m, k) and the steps (m,) (the x-columns of the Jacobians of
    :func:`fit` and :func:`curveplan.wrap.wrap`)."""
    h = 1e-7 * np.maximum(1.0, np.abs(x[free]))
    copies = np.repeat(x[None], len(h), axis=0)
    copies[np.arange(len(h)), np.flatnonzero(free)] += h
    return copies, h
