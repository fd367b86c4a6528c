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
LAMBDA0 = 1e-3

#: How many times :func:`fit` restarts a joint refinement from the targets' global foot points
#: (:func:`_recovered`) at most.
RECOVERIES = 5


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
    n = FIT_POINTS
    t = np.linspace(0.0, 1.0, n)
    target = arc_length_points(polyline, t, family.scenario.dim)
    lower, upper = family.lower, family.upper
    free = lower < upper  # least_squares wants lower < upper; a variable with lower == upper stays there
    x0 = np.where(free, np.clip(family.fit_at(t, target), lower, upper), lower)
    if evaluations <= 0:
        return np.clip(_start(family, x0, t.copy(), target, free)[0], lower, upper)

    def joint(x: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray]:
        for _ in range(RECOVERIES + 1):
            x, u = _refine(family, x, u, target, free, evaluations)
            moved = _recovered(family, x, u, target)
            if moved is None:
                break
            u = moved
        return float(np.abs(family.points(x[None], u)[0] - target).max()), x

    # from the corrected start (_start) and, unless that fits every target to 1e-5 of the extent, also from
    # the plain one (targets at equal arc-length shares matched to equal steps of t); the better end wins:
    # each start alone has cases where it ends in a poor local minimum at the bounds
    best = joint(*_start(family, x0, t.copy(), target, free))
    if best[0] > 1e-5 * family.scenario.extent:
        best = min(best, joint(x0, t), key=lambda r: r[0])
    x = best[1]
    return np.clip(x, lower, upper)


def _refine(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
            evaluations: int) -> tuple[np.ndarray, np.ndarray]:
    """The joint refinement of :func:`fit`: x (k,) and u (n,) minimizing sum_i |C_x(u_i) - Q_i|^2, x within
    the bounds (the free ones moving), u_1 ... u_(n-2) in [0, 1] (u_0 = 0 and u_(n-1) = 1 stay), from *x* and
    *u*, in at most *evaluations* evaluations of the curve's points at trial steps.

    Levenberg-Marquardt steps (the damping lambda times the diagonal of J^T J, lambda divided by 3 after a
    step that lowers the sum and multiplied by 4 after one that does not), projected onto the bounds: a
    variable at a bound whose gradient points out of the box is held there for the step (the projected
    Newton method's active set, Bertsekas 1982). Written here because of the Jacobian's structure, which
    scipy.optimize.least_squares cannot use: J = [A | T], A (d n, m) the points' derivatives by the m free x
    (forward differences, one population of shifted copies), T block-diagonal, target i's d rows depending
    on u_i alone through the tangent C'(u_i). Its normal equations eliminate the u-block exactly (a Schur
    complement: the diagonal |C'(u_i)|^2), leaving an m x m system, O(n m^2) a step, where least_squares'
    trf took an SVD of the dense (d n) x (m + n - 2) Jacobian (4.7 ms at m = 4, 93% of the fits' time), and
    its sparse variant (``tr_solver="lsmr"``) needed three times the CPU time for the same ends
    (docs/performance.md, "Fits")."""
    x, u = x.copy(), u.copy()
    lower, upper = family.lower[free], family.upper[free]
    m, inner = int(free.sum()), slice(1, -1)

    def residuals(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return family.points(x[None], u)[0] - target  # (n, d)

    r = residuals(x, u)
    cost = float((r**2).sum())
    lam, used = LAMBDA0, 1
    while used < evaluations and cost > 0.0:
        copies, h = shifted_copies(x, free)
        A = (family.points(copies, u) - r - target) / h[:, None, None]  # (m, n, d): dC(u_i)/dx_j
        tangent = family.derivative(x[None], u, 1)[0]  # (n, d)
        tangent[0] = tangent[-1] = 0.0  # the ends' parameters stay
        gx = np.einsum("jnd,nd->j", A, r)
        gu = (tangent * r).sum(axis=1)
        xf = x[free]
        # the active set: at a bound, pushed out of the box by the gradient (the step descends along -g)
        hold_x = ((xf <= lower) & (gx > 0.0)) | ((xf >= upper) & (gx < 0.0))
        hold_u = ((u <= 0.0) & (gu > 0.0)) | ((u >= 1.0) & (gu < 0.0))
        A[hold_x] = 0.0
        tangent[hold_u] = 0.0
        gx[hold_x], gu[hold_u] = 0.0, 0.0
        Hxx = np.einsum("jnd,lnd->jl", A, A)
        Hxu = np.einsum("jnd,nd->jn", A, tangent)  # (m, n)
        Huu = (tangent**2).sum(axis=1)
        scale_x = np.maximum(np.diag(Hxx), 1e-12 * max(1.0, float(np.diag(Hxx).max(initial=0.0))))
        scale_u = np.maximum(Huu, 1e-12 * max(1.0, float(Huu.max())))
        improved = False
        while used < evaluations:
            du_diag = Huu + lam * scale_u
            S = Hxx + np.diag(lam * scale_x) - (Hxu / du_diag) @ Hxu.T
            rhs = -gx + Hxu @ (gu / du_diag)
            dx = np.linalg.lstsq(S, rhs, rcond=None)[0]
            du = -(gu + Hxu.T @ dx) / du_diag
            dx[hold_x], du[hold_u] = 0.0, 0.0
            trial_x = x.copy()
            trial_x[free] = np.clip(xf + dx, lower, upper)
            trial_u = u.copy()
            trial_u[inner] = np.clip(u[inner] + du[inner], 0.0, 1.0)
            trial_r = residuals(trial_x, trial_u)
            trial = float((trial_r**2).sum())
            used += 1
            if trial < cost:
                step = max(float(np.abs(trial_x - x).max()), float(np.abs(trial_u - u).max()))
                done = cost - trial <= 1e-12 * cost or step <= 1e-12 * (1.0 + float(np.abs(x).max()))
                x, u, r, cost, improved = trial_x, trial_u, trial_r, trial, True
                lam = max(lam / 3.0, 1e-12)
                break
            lam *= 4.0
            if lam > 1e12:
                break
        if not improved or done:
            break
    return x, u


def _recovered(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """The parameters *u* (n,) with each target whose nearest point on the curve of *x* (among 2,001 points at
    equally spaced t, by a k-d tree) is nearer than its point at u_i moved there; None when there is none.

    The joint refinement moves each u_i only down its own target's distance, so a u_i that starts on the wrong
    side of a bend stays at a local foot point, and x with it (a polynomial of the paper's kind fitted 0.26
    away from itself, a B-spline 0.14 away with a control point at the bound); restarting from the global
    foot points leaves such minima."""
    from scipy.spatial import cKDTree

    grid = np.linspace(0.0, 1.0, 2001)
    near, index = cKDTree(family.points(x[None], grid)[0]).query(target)
    now = np.sqrt(((family.points(x[None], u)[0] - target) ** 2).sum(axis=1))
    better = near < now * (1.0 - 1e-3) - 1e-9 * family.scenario.extent
    better[0] = better[-1] = False
    if not better.any():
        return None
    return np.where(better, grid[index], u)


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
