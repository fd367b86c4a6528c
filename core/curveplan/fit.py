"""Curve fitting: the decision variables of a family's curve closest to a polyline (the warm start's fits).

:func:`fit` is the algorithm, written once for every family against its public methods (``points``,
``derivative`` and :meth:`~curveplan.PathFamily.fit_at`, the family's fit at fixed curve parameters). A family
overrides only the hook behind ``fit_at``, ``PathFamily._fit``: a family whose curve is linear in its
decision variables with the exact linear solve (:func:`fit_control_points` for the Bezier and B-spline, the
polynomial's own), any other keeps the default, :func:`least_squares_at`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .interfaces import PathFamily

__all__ = ["fit", "least_squares_at", "fit_control_points", "arc_length_points", "shifted_copies", "FIT_POINTS",
           "REFINE_EVALUATIONS"]

#: How many points of a polyline :func:`fit` fits the curve to.
FIT_POINTS = 101

#: The most steps (tried or taken) of one joint refinement in :func:`fit` (:func:`_refine`).
REFINE_EVALUATIONS = 100


def fit(family: PathFamily, polyline: Any) -> np.ndarray:
    """The decision variables (k,) of *family*'s curve closest to *polyline* (V, d), a route from the start
    to the goal, in the least-squares sense; within the bounds.

    The targets Q_i are the polyline's points at :data:`FIT_POINTS` equal shares of its arc length. First
    ``family.fit_at`` matches the curve's points at as many equally spaced parameters t to them: linear least
    squares at fixed parameters, an exact solve for the linear families. :func:`_start` then re-parameterizes
    a few times (each target's nearest point on the curve, and the targets' arc-length shares of the curve),
    solving at fixed parameters again each time. Last the decision variables x and one curve parameter u_i per
    target are refined together, minimizing sum_i |C_x(u_i) - Q_i|^2 (x within the bounds, u in [0, 1]) by
    :func:`_refine`, from that start and, unless it fits every target, also from u = t; the better end is
    kept. Refining u makes the fit independent of how the family parametrizes its curves, so a curve of the
    family sampled as a polyline is fitted back to itself; re-parameterizing alone (Hoschek's parameter
    correction) converges far more slowly: on demo/circles its sum of squares stalled 300 times above the
    joint minimum after 30 rounds (docs/warm-start.md, 2026-12-21).

    :raises ValueError: *polyline* is not (V, d) with V >= 2 finite points and a positive length.
    """
    n = FIT_POINTS
    t = np.linspace(0.0, 1.0, n)
    target = arc_length_points(polyline, t, family.scenario.dim)
    lower, upper = family.lower, family.upper
    free = lower < upper  # a variable with lower == upper stays there
    x0 = np.where(free, np.clip(family.fit_at(t, target), lower, upper), lower)
    # from the corrected start (_start) and, unless that fits every target to 1e-5 of the extent, also from
    # the plain one (targets at equal arc-length shares matched to equal steps of t); the better end wins:
    # each start alone has cases where it ends in a poor local minimum at the bounds
    best = _refine(family, *_start(family, x0, t.copy(), target, free), target, free)
    if best[0] > 1e-5 * family.scenario.extent:
        best = min(best, _refine(family, x0, t, target, free), key=lambda r: r[0])
    return np.clip(best[1], lower, upper)


def _refine(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray,
            free: np.ndarray) -> tuple[float, np.ndarray]:
    """x and the inner u_i of *u* refined together from *x*, *u* by Levenberg-Marquardt on the residuals
    C_x(u_i) - Q_i: ``(largest residual, x)``.

    Each step is a linear least-squares problem in the free decision variables and the parameters. Residual i
    depends on x and on u_i alone, so the parameters' block of the normal equations is diagonal and is
    eliminated (the Schur complement): each step solves m x m equations (m free variables) instead of a
    factorization of the whole (d n) x (m + n - 2) Jacobian, which is what scipy.optimize.least_squares does
    (trf takes an SVD of it every iteration: 1,427 SVDs for the 16 fits of demo/circles, most of their 11 s;
    its lsmr solver on the sparse Jacobian took four times longer still, measured here). x's columns come
    from forward differences (one population of m shifted copies, :func:`shifted_copies`), u's from dC/du.
    A step is clipped to the bounds and taken when it lowers the sum of squares (then the damping falls,
    else it grows and the step is tried again); the refinement ends when a step lowers it by less than 1e-6
    of itself (the largest residual then moves by less than 1e-4 of itself: on demo/circles it was the same to
    four digits after 20 trials as after 300), when no step does, or after :data:`REFINE_EVALUATIONS` trials."""
    lower, upper = family.lower, family.upper
    free_at = np.flatnonzero(free)
    x, u = x.copy(), u.copy()
    at = family.points(x[None], u)  # (1, n, d)
    r = at[0] - target
    error = float((r * r).sum())
    damping = 1e-3
    trials = 0
    while trials < REFINE_EVALUATIONS:
        shifted, h = shifted_copies(x, free)
        by_x = ((family.points(shifted, u) - at) / h[:, None, None]).transpose(1, 2, 0)  # (n, d, m)
        by_u = family.derivative(x[None], u, 1)[0]  # (n, d): residual i's derivative by u_i
        by_u[[0, -1]] = 0.0  # u_0 = 0 and u_(n-1) = 1: the curve's ends are the polyline's
        xx = np.einsum("nda,ndb->ab", by_x, by_x)
        xu = np.einsum("nda,nd->an", by_x, by_u)  # (m, n)
        uu = (by_u * by_u).sum(axis=1)
        gx, gu = np.einsum("nda,nd->a", by_x, r), (by_u * r).sum(axis=1)
        improved = False
        while trials < REFINE_EVALUATIONS and damping < 1e12:
            trials += 1
            uu_damped = uu * (1.0 + damping) + 1e-300
            schur = xx + damping * np.diag(np.diag(xx)) - (xu / uu_damped) @ xu.T
            dx = np.linalg.lstsq(schur, xu @ (gu / uu_damped) - gx, rcond=None)[0]
            du = -(gu + xu.T @ dx) / uu_damped
            x_new, u_new = x.copy(), np.clip(u + du, 0.0, 1.0)
            x_new[free_at] = np.clip(x[free_at] + dx, lower[free_at], upper[free_at])
            u_new[[0, -1]] = 0.0, 1.0
            at_new = family.points(x_new[None], u_new)
            r_new = at_new[0] - target
            error_new = float((r_new * r_new).sum())
            if error_new < error:
                damping, improved = max(damping / 3.0, 1e-12), True
                break
            damping *= 4.0
        if not improved:
            break
        done = error - error_new <= 1e-6 * error
        x, u, at, r, error = x_new, u_new, at_new, r_new, error_new
        if done:
            break
    return float(np.abs(r).max()), x


def _start(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray,
           free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint refinement's starting point: a few rounds from *x*, each trying two sets of parameters u (the
    targets' nearest points on the curve, by a k-d tree over 2,001 of its points, kept in order along it:
    Hoschek's correction; and the parameters at the targets' arc-length shares of the curve), fitting x at
    each; the best residual so far is kept and the next round starts from it.

    Without it the refinement starts from targets at equal arc-length shares matched to equally spaced t,
    which for a curve whose speed varies a lot (a wiggly polynomial, control points bunched together) is far
    from the answer and ended in poor local minima at the bounds."""
    from scipy.spatial import cKDTree

    grid = np.linspace(0.0, 1.0, 2001)
    lower, upper = family.lower, family.upper

    def error(x: np.ndarray, u: np.ndarray) -> float:
        return float(((family.points(x[None], u)[0] - target) ** 2).sum())

    shares = np.linspace(0.0, 1.0, len(target))  # the targets' arc-length shares (see fit)
    best = (error(x, u), x, u)
    for _ in range(6):
        curve = family.points(x[None], grid)[0]
        walked = np.concatenate([[0.0], np.cumsum(np.sqrt((np.diff(curve, axis=0) ** 2).sum(axis=1)))])
        candidates = [np.maximum.accumulate(grid[cKDTree(curve).query(target)[1]])]
        if walked[-1] > 0.0:
            candidates.append(np.interp(shares, walked / walked[-1], grid))  # the same shares on the curve
        for u in candidates:
            u[0], u[-1] = 0.0, 1.0
            fitted = np.where(free, np.clip(family.fit_at(u, target, x), lower, upper), lower)
            best = min(best, (error(fitted, u), fitted, u), key=lambda item: item[0])
        x = best[1]
    return best[1].copy(), best[2].copy()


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
