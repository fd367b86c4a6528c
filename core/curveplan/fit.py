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
           "REPARAMETERIZATIONS"]

#: How many points of a polyline :func:`fit` fits the curve to.
FIT_POINTS = 101

#: How many rounds of re-parameterization :func:`fit` starts from (each two linear fits).
REPARAMETERIZATIONS = 6


def fit(family: PathFamily, polyline: Any, evaluations: int = 300) -> np.ndarray:
    """The decision variables (k,) of *family*'s curve closest to *polyline* (V, d), a route from the start
    to the goal, in the least-squares sense; within the bounds.

    The targets Q_i are the polyline's points at :data:`FIT_POINTS` equal shares of its arc length. First
    ``family.fit_at`` matches the curve's points at as many equally spaced parameters t to them (an exact
    linear solve for the linear families); then the decision variables x and one curve parameter u_i per
    target are refined together, minimizing sum_i |C_x(u_i) - Q_i|^2 by scipy.optimize.least_squares (x within
    the bounds, u in [0, 1]; in the Jacobian residual i depends on x and u_i alone, by dC/du; at most
    *evaluations* evaluations), from the start of :func:`_start` and, unless that fits every target, also
    from u = t; the better end is kept. Refining u makes the fit independent of how the family parametrizes
    its curves, so a curve of the family sampled as a polyline is fitted back to itself; fitting x alone,
    alternating with moving each u_i to its target's foot (Hoschek's parameter correction), converges far more slowly.

    With ``evaluations=0`` the fit stops at that start: linear least squares at fixed parameters, then a few
    re-parameterizations (:data:`REPARAMETERIZATIONS` rounds of :func:`_start`), some 5-20 ms for the linear
    families; it does not always fit a curve of the family back to itself, and the warm start's searches
    ended in worse basins from such fits (on gen/corridor-1 and paper/combination-1; with 10 evaluations on
    corridor-1 too: docs/warm-start.md, "At scale"), so the warm start keeps the full refinement.

    :raises ValueError: *polyline* is not (V, d) with V >= 2 finite points and a positive length.
    """
    from scipy.optimize import least_squares

    n = FIT_POINTS
    t = np.linspace(0.0, 1.0, n)
    target = arc_length_points(polyline, t, family.scenario.dim)
    d = target.shape[1]
    inner = slice(1, -1)  # u_0 = 0 and u_(n-1) = 1: the curve's ends are the polyline's
    lower, upper = family.lower, family.upper
    free = lower < upper  # least_squares wants lower < upper; a variable with lower == upper stays there
    x0 = np.where(free, np.clip(family.fit_at(t, target), lower, upper), lower)
    m = int(free.sum())
    if evaluations <= 0:
        return np.clip(_start(family, x0, t.copy(), target, free)[0], lower, upper)
    bounds = (np.concatenate([lower[free], np.zeros(n - 2)]), np.concatenate([upper[free], np.ones(n - 2)]))

    def joint(x: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        x, u = x.copy(), u.copy()

        def unpack(z: np.ndarray) -> None:
            x[free], u[inner] = z[:m], z[m:]

        def residuals(z: np.ndarray) -> np.ndarray:
            unpack(z)
            return (family.points(x[None], u)[0] - target).ravel()

        def jacobian(z: np.ndarray) -> Any:
            # residuals (d n,) as x0, y0, x1, y1, ...: each depends on x, by forward differences (one
            # population of m shifted copies of x); rows d i ... d i + d - 1 on u_i alone, by dC/du
            unpack(z)
            shifted, h = shifted_copies(x, free)
            by_x = ((family.points(shifted, u) - family.points(x[None], u)) / h[:, None, None]).reshape(m, -1).T
            by_u = np.zeros((n, d, n - 2))
            by_u[np.arange(1, n - 1), :, np.arange(n - 2)] = family.derivative(x[None], u, 1)[0][inner]
            return np.hstack([by_x, by_u.reshape(d * n, n - 2)])

        z0 = np.clip(np.concatenate([x[free], u[inner]]), *bounds)
        solved = least_squares(residuals, z0, jac=jacobian, bounds=bounds, xtol=1e-12, ftol=1e-12, gtol=1e-12,
                               max_nfev=evaluations)
        unpack(solved.x)
        return float(np.abs(solved.fun).max()), x

    # from the corrected start (_start) and, unless that fits every target to 1e-5 of the extent, also from
    # the plain one (targets at equal arc-length shares matched to equal steps of t); the better end wins:
    # each start alone has cases where it ends in a poor local minimum at the bounds
    best = joint(*_start(family, x0, t.copy(), target, free))
    if best[0] > 1e-5 * family.scenario.extent:
        best = min(best, joint(x0, t), key=lambda r: r[0])
    x = best[1]
    return np.clip(x, lower, upper)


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
    for _ in range(REPARAMETERIZATIONS):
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
