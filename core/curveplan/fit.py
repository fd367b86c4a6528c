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

#: The relative decrease of the sum of squares below which :func:`_refine` adds the residuals' curvature.
_NEWTON_FROM = 1e-4

#: How many times as many points of the polyline as targets :func:`_strays` compares the curve with.
_DENSE = 8

#: How many times :func:`fit` restarts a joint refinement from the targets' global foot points
#: (:func:`_recovered`) at most.
RECOVERIES = 5


def fit(family: PathFamily, polyline: Any, evaluations: int = 300) -> np.ndarray:
    """The decision variables (k,) of *family*'s curve closest to *polyline* (V, d), a route from the start
    to the goal, in the least-squares sense; within the bounds.

    The targets Q_i are the polyline's points at :data:`FIT_POINTS` equal shares of its arc length. First
    ``family.fit_at`` matches the curve's points at as many equally spaced parameters t to them (an exact
    linear solve for the linear families); then the decision variables x and one curve parameter u_i per
    target are refined together, minimizing sum_i |C_x(u_i) - Q_i|^2 (x within the bounds, u in [0, 1], at
    most *evaluations* evaluations of the curve per refinement: :func:`_refine`, Levenberg-Marquardt on the
    Jacobian's block structure), each refinement restarted from the targets' global foot points while some
    target has a nearer one (:func:`_descend`); from the start of :func:`_start` and, unless that fits every
    target, also from u = t; the better end (the smaller largest distance) is kept, and where its curve
    strays from the polyline between two targets (:func:`_strays`) a third start is tried. Refining u makes
    the fit independent of how the family parametrizes its curves, so a curve of the family sampled as a
    polyline is fitted back to itself (tests/test_fit.py); fitting x alone, alternating with moving each u_i
    to its target's foot (Hoschek's parameter correction), converges far more slowly.

    On the 132 polylines the warm start fits on docs/warm-start.md's 14 cases and among 100 circles this
    takes 4.5x less CPU than scipy.optimize.least_squares' trf on the dense Jacobian did (3-11x per case; a
    median fit of 0.02-0.3 s where it was 0.1-1.5 s), every fit's sum of squares the same or lower
    (docs/performance.md, "Fits").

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

    def joint(x: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        x, u = _descend(family, x, u, target, free, evaluations)
        return float(np.abs(family.points(x[None], u)[0] - target).max()), x, u

    # from the corrected start (_start) and, unless that fits every target to 1e-5 of the extent, also from
    # the plain one (targets at equal arc-length shares matched to equal steps of t); the better end wins:
    # each start alone has cases where it ends in a poor local minimum
    best = joint(*_start(family, x0, t.copy(), target, free))
    if best[0] > 1e-5 * family.scenario.extent:
        best = min(best, joint(x0, t), key=lambda r: r[0])
    if best[0] > 1e-5 * family.scenario.extent and _strays(family, best[1], best[2], target, polyline):
        # the curve leaves the polyline between two targets, unseen by them: also from the targets matched
        # to parameters that move slowly at both ends (1 - cos(pi t)) / 2, as a clamped curve's do
        slow = (1.0 - np.cos(np.pi * t)) / 2.0
        start = np.where(free, np.clip(family.fit_at(slow, target), lower, upper), lower)
        best = min(best, joint(start, slow), key=lambda r: r[0])
    x = best[1]
    return np.clip(x, lower, upper)


def _descend(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
             evaluations: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_refine` from *x*, *u*, restarted from the targets' global foot points (:func:`_recovered`)
    while some target has a nearer one, at most :data:`RECOVERIES` times."""
    for _ in range(RECOVERIES + 1):
        x, u = _refine(family, x, u, target, free, evaluations)
        moved = _recovered(family, x, u, target)
        if moved is None:
            break
        u = moved
    return x, u


def _strays(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray, polyline: Any) -> bool:
    """Whether the curve of *x* strays from *polyline* between two targets: whether one of its points at 7
    equal steps between some u_i and u_(i+1) is farther from the polyline's points at :data:`_DENSE` times the
    targets' density (a k-d tree) than twice the larger distance of the two targets plus those points' spacing.

    Such a stray (a hook at an end, a loop between two targets) costs the sum of squares next to nothing: a
    6-point B-spline fitted to one of the family's own curves, whose last control points were nearly in line
    with the goal, ran on past the goal along that line and back, 0.14 beyond it, with every target within
    2e-3 (tests/test_fit.py)."""
    from scipy.spatial import cKDTree

    n = len(target)
    dense = arc_length_points(polyline, np.linspace(0.0, 1.0, _DENSE * (n - 1) + 1), family.scenario.dim)
    spacing = float(np.sqrt(((dense[1] - dense[0]) ** 2).sum()))
    between = (u[:-1, None] + np.diff(u)[:, None] * np.linspace(0.0, 1.0, 9)[1:-1]).ravel()
    away = np.asarray(cKDTree(dense).query(family.points(x[None], between)[0])[0]).reshape(n - 1, -1).max(axis=1)
    near = np.sqrt(((family.points(x[None], u)[0] - target) ** 2).sum(axis=1))
    return bool(np.any(away > 2.0 * np.maximum(near[:-1], near[1:]) + spacing))


def _refine(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
            evaluations: int) -> tuple[np.ndarray, np.ndarray]:
    """The joint refinement of :func:`fit`: x (k,) and u (n,) minimizing sum_i |C_x(u_i) - Q_i|^2, the free x
    within the bounds, u_1 ... u_(n-2) in [0, 1] (u_0 = 0 and u_(n-1) = 1 stay), from *x* and *u*, in at most
    *evaluations* evaluations of the curve at trial points.

    Levenberg-Marquardt steps (the damping lambda times the largest diagonal entry of the normal matrix's
    x-block on the x and of its u-block on the u; lambda divided by 3 after a step that lowers the sum,
    multiplied by 4 after one that does not; Marquardt's own scaling, each variable by its own diagonal entry,
    crawled along a curved valley of one of gen/field-8's fits, 2.4% above trf's end after 3,000 evaluations,
    where this scaling reaches trf's end in 300) projected onto the bounds, a
    variable at or within 1e-9 of a bound that the gradient or the step pushes out of the box held there
    for the step (:func:`_step`; Bertsekas' epsilon-active set). Stops when a step lowers the sum by at most
    1e-12 of it or moves no variable by more than 1e-12 of its scale, or when no damping up to 1e12 lowers
    it, unless it stopped at a saddle, which it leaves along the direction of negative curvature
    (:func:`_escaped`) and goes on.

    Written here, not left to scipy.optimize.least_squares, for the Jacobian's structure, which least_squares
    cannot use (:func:`_normal_equations`): its trf took an SVD of the dense (d n) x (m + n - 2) Jacobian at
    every step (4.7 ms at m = 4 free variables and n = 101; 93% of the fits' time), where a step here costs
    O(n m^2) and tens of microseconds of arithmetic; trf on the sparse Jacobian (``tr_solver="lsmr"``) took
    three times as long as on the dense one (docs/performance.md, "Fits").

    The steps are Gauss-Newton's until one lowers the sum by less than :data:`_NEWTON_FROM` of it; from then on
    (near a minimum, where Gauss-Newton converges only linearly for residuals as large as a polyline's corners
    leave) the normal matrix takes the residuals' curvature where that keeps it positive definite (Newton's
    method, which alone would be drawn to the saddle)."""
    x, u = x.copy(), u.copy()
    lower, upper = family.lower[free], family.upper[free]
    r = family.points(x[None], u)[0] - target  # (n, d)
    cost = float((r**2).sum())
    lam, used, newton = 1e-3, 1, False
    while used < evaluations and cost > 0.0:
        gx, gu, Hxx, Hxu, Huu, descent = _normal_equations(family, x, u, r, free, (lower, upper), newton)
        # the damping's scale: the largest diagonal entry of each block, x and u (see the docstring)
        scale_x = np.full(len(gx), max(1e-12, float(np.diag(Hxx).max(initial=0.0))))
        scale_u = np.full(len(gu), max(1e-12, float(Huu.max())))
        improved = done = False
        while used < evaluations and lam <= 1e12:
            # the u-block of the damped normal matrix is diagonal: eliminated, it leaves an m x m system
            dx, du = _step(gx, gu, Hxx, Hxu, Huu + lam * scale_u, lam * scale_x, x[free], u, (lower, upper))
            trial, trial_x, trial_u, trial_r = _trial(family, x, u, dx, du, target, free)
            used += 1
            if trial < cost:
                moved = max(float(np.abs(trial_x - x).max()), float(np.abs(trial_u - u).max()))
                done = cost - trial <= 1e-12 * cost or moved <= 1e-12 * (1.0 + float(np.abs(x).max()))
                newton = newton or cost - trial <= _NEWTON_FROM * cost
                x, u, r, cost, improved = trial_x, trial_u, trial_r, trial, True
                lam = max(lam / 3.0, 1e-12)
                break
            lam *= 4.0
        if not improved or done:
            if descent is None:
                break
            left, spent = _escaped(family, x, u, target, free, descent, cost)
            used += spent
            if left is None:
                break
            x, u, r, cost = left
            lam, newton = 1e-3, False
    return x, u


def _escaped(family: PathFamily, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
             descent: tuple[np.ndarray, np.ndarray], cost: float) -> tuple[tuple[Any, ...] | None, int]:
    """A point (x, u, residuals, sum) lower than *cost* along the direction *descent* (dx (m,), du (n,)) of a
    saddle's negative curvature or its opposite (the lower of the two, + on a tie), at the longest of the
    steps 1, 1/4, 1/16 ... 4^-8 of it that lowers the sum, or None when none does; and the evaluations spent.
    Without it a saddle is left, or not, by rounding: the fits of demo/slalom's symmetric polylines ended at
    the symmetric saddle or in either mirror minimum as the order of a few floating-point operations went."""
    dx, du = descent
    for k, step in enumerate(4.0 ** -np.arange(9)):
        tried = [(*_trial(family, x, u, sign * step * dx, sign * step * du, target, free), sign)
                 for sign in (1.0, -1.0)]
        best = min(tried, key=lambda item: (item[0], -item[4]))
        if best[0] < cost:
            return (best[1], best[2], best[3], best[0]), 2 * (k + 1)
    return None, 18


def _trial(family: PathFamily, x: np.ndarray, u: np.ndarray, dx: np.ndarray, du: np.ndarray, target: np.ndarray,
           free: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """The point x + dx (the free variables, clipped to their bounds), u + du (clipped to [0, 1]; du_0 =
    du_(n-1) = 0) of :func:`_refine` and :func:`_escaped`: its sum of squares, x, u and residuals (n, d)."""
    tx = x.copy()
    tx[free] = np.clip(x[free] + dx, family.lower[free], family.upper[free])
    tu = np.clip(u + du, 0.0, 1.0)
    tr = family.points(tx[None], tu)[0] - target
    return float((tr**2).sum()), tx, tu, tr


def _step(gx: np.ndarray, gu: np.ndarray, Hxx: np.ndarray, Hxu: np.ndarray, diagonal: np.ndarray,
          damping: np.ndarray, x: np.ndarray, u: np.ndarray,
          bounds: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The damped step (dx (m,), du (n,)) of :func:`_refine`: the normal equations with the u-block's diagonal
    *diagonal* (H_uu plus its damping) eliminated, an m x m system (the Schur complement) with *damping* on
    its diagonal. A variable at a bound that the step would push out of the box is held there and the step
    solved again (at most three times): clipped afterwards, it would turn the step away from its descent."""
    lower, upper = bounds
    keep_x, keep_u = np.ones(len(x), bool), np.ones(len(u), bool)
    for _ in range(4):
        H, C, g, e = Hxx * np.outer(keep_x, keep_x), Hxu * np.outer(keep_x, keep_u), gx * keep_x, gu * keep_u
        schur = H + np.diag(damping) - (C / diagonal) @ C.T
        try:
            dx = np.linalg.solve(schur, C @ (e / diagonal) - g) * keep_x
        except np.linalg.LinAlgError:
            dx = np.linalg.lstsq(schur, C @ (e / diagonal) - g, rcond=None)[0] * keep_x
        du = -(e + C.T @ dx) / diagonal * keep_u
        out_x = keep_x & _pushed_out(x, dx, lower, upper)
        out_u = keep_u & _pushed_out(u, du, 0.0, 1.0)
        if not (out_x.any() or out_u.any()):
            break
        keep_x, keep_u = keep_x & ~out_x, keep_u & ~out_u
    return dx, du


def _pushed_out(v: np.ndarray, step: np.ndarray, lower: Any, upper: Any) -> np.ndarray:
    """Which variables *v* a *step* pushes out of [lower, upper] from the bound or within 1e-9 of the range of
    it (Bertsekas' epsilon-active set: without the margin a variable approaching its bound by ever smaller
    damped steps never reaches it, and the refinement crawls through its evaluations)."""
    margin = 1e-9 * (np.asarray(upper) - np.asarray(lower))
    return ((v <= lower + margin) & (step < 0.0)) | ((v >= upper - margin) & (step > 0.0))


def _normal_equations(family: PathFamily, x: np.ndarray, u: np.ndarray, r: np.ndarray, free: np.ndarray,
                      bounds: tuple[np.ndarray, np.ndarray], newton: bool) -> tuple[Any, ...]:
    """The gradient (g_x (m,), g_u (n,)) and normal matrix (H_xx (m, m), H_xu (m, n), the diagonal H_uu (n,))
    of sum_i |r_i|^2 / 2 at x, u with the residuals *r* (n, d), for :func:`_refine`.

    The Jacobian is [A | T]: A (d n, m) the points' derivatives by the m free x (forward differences, one
    population of shifted copies), T block-diagonal, target i's d rows depending on u_i alone through the
    tangent t_i = C'(u_i); so H_uu is the diagonal |t_i|^2 and H_xu's column i is A_i^T t_i. The ends' u and
    the variables held at a bound (there, with the gradient pointing out of the box) get zero rows and
    columns. With *newton*, the residuals' curvature is added where it keeps the Schur complement of H_uu
    positive definite: r_i . C''(u_i) to H_uu and r_i . dC'(u_i)/dx to H_xu (exact for a family linear in x,
    whose d^2 C / dx^2 is zero: the Bezier, B-spline and polynomial; the Gauss-Newton part otherwise)."""
    lower, upper = bounds
    copies, h = shifted_copies(x, free)
    population = np.concatenate([x[None], copies])  # x and its copies evaluated together: one basis each
    points = family.points(population, u)
    A = (points[1:] - points[0]) / h[:, None, None]  # (m, n, d)
    speeds = family.derivative(population, u, 1)
    tangent = speeds[0].copy()
    tangent[[0, -1]] = 0.0  # u_0 = 0 and u_(n-1) = 1 stay: the curve's ends are the polyline's
    gx, gu = np.einsum("jnd,nd->j", A, r), (tangent * r).sum(axis=1)
    hold_x, hold_u = _pushed_out(x[free], -gx, lower, upper), _pushed_out(u, -gu, 0.0, 1.0)
    A[hold_x], tangent[hold_u], gx[hold_x], gu[hold_u] = 0.0, 0.0, 0.0, 0.0
    Hxx, Hxu, Huu = np.einsum("jnd,lnd->jl", A, A), np.einsum("jnd,nd->jn", A, tangent), (tangent**2).sum(axis=1)
    descent = None
    if newton:
        moving = Huu > 0.0
        bent = Huu + np.where(moving, (family.derivative(x[None], u, 2)[0] * r).sum(axis=1), 0.0)
        turned = (speeds[1:] - speeds[0]) / h[:, None, None]
        cross = Hxu + np.where(moving & ~hold_x[:, None], np.einsum("jnd,nd->jn", turned, r), 0.0)
        if np.all(bent[moving] > 0.0):
            keep = np.ix_(~hold_x, ~hold_x)
            schur = (Hxx - (cross[:, moving] / bent[moving]) @ cross[:, moving].T)[keep]
            values, vectors = np.linalg.eigh(schur)
            if values[0] > 0.0:
                Hxu, Huu = cross, bent
            elif values[0] < -1e-9 * np.abs(values).max():  # a saddle: its direction of negative curvature
                dx = np.zeros(len(gx))
                dx[~hold_x] = vectors[:, 0] * np.sign(vectors[np.abs(vectors[:, 0]).argmax(), 0])
                descent = (dx, np.where(moving, -(cross.T @ dx) / np.where(moving, bent, 1.0), 0.0))
    return gx, gu, Hxx, Hxu, Huu, descent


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
