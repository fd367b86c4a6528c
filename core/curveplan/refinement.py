"""The joint refinement of :func:`curveplan.fit.fit_all`: Levenberg-Marquardt over each fit's decision
variables and curve parameters, many fits in one round.

:func:`refine` is the algorithm (its docstring says why it is written here and not left to scipy);
:class:`Curves` evaluates the fits' curves, each at its own parameters, and their derivatives by the
decision variables (exact for a family checked to be affine in them); :func:`recovered` gives the restarts
from the targets' global foot points.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .path_family import PathFamily

__all__ = ["Curves", "refine", "recovered", "feet_on", "nearest", "RECOVERIES"]

#: How many times :func:`refine` restarts a fit's refinement from the targets' global foot points
#: (:func:`recovered`) at most.
RECOVERIES = 5

#: The relative decrease of the sum of squares below which :func:`refine` adds the residuals' curvature.
_NEWTON_FROM = 1e-4

#: The relative change of the sum of squares, either way, at or below which a step of :func:`refine` ends its
#: fit's refinement (a rejected step too: there the sum is at its minimum to rounding).
_STILL = 1e-12

#: What :func:`refine` divides a fit's damping by after a step that lowers its sum (4 times it after one that
#: does not).
_EASED = 1.5

#: The most entries (B c n d) of one evaluation of ``Curves._each`` (a group of fits' curves at their
#: parameters).
_EACH_ENTRIES = 2_000_000

#: How many of a curve's grid points :func:`feet_on` takes as one coarse step.
_COARSE = 10

#: How many (order, u) the affine curves and Phi are remembered for (``Curves._phi``).
_RECENT = 6

class Curves:
    """The curves of B fits, each at its own parameters u (B, n), through *family*'s public methods: their
    points or derivatives (:meth:`at`) and those with their derivatives by the free decision variables
    (:meth:`slopes`).

    ``family.points`` evaluates a population at one set of parameters. For a family whose curves are affine
    in their decision variables (the Bezier, B-spline and polynomial: C_x(t) = C_mid(t) + sum_j (x_j - mid_j)
    Phi_j(t)), k + 1 curves evaluated at all the fits' parameters together (B n of them) give every fit's
    curve and its exact x-derivatives Phi_j: one call of k + 1 curves, where B fits' forward differences
    would be B (m + 1). Whether the family is affine is checked, not assumed (:meth:`affine_for`): the
    curves rebuilt from Phi at the given points must be the family's own. Any other family: each fit's
    curve and its forward-difference copies at all B n parameters, each fit's own block kept (B times the
    arithmetic, in groups of at most :data:`_EACH_ENTRIES` entries)."""

    def __init__(self, family: PathFamily, free: np.ndarray, check: np.ndarray, t: np.ndarray) -> None:
        self.family, self.free = family, free
        span = family.upper - family.lower
        self.mid, self.unit = (family.lower + family.upper) / 2.0, np.where(span > 0.0, span, 1.0)
        self.basis = np.vstack([self.mid, self.mid + np.diag(self.unit)])  # (k + 1, k)
        self._recent: dict[tuple[int, int, bytes], tuple[np.ndarray, np.ndarray]] = {}
        self.affine = False
        self.affine = self.affine_for(check, t)

    def affine_for(self, x: np.ndarray, t: np.ndarray) -> bool:
        """Whether the curves of *x* (P, k) and of the bounds, rebuilt from Phi at *t*, are the family's own
        (to 1e-9 of their size)."""
        X = np.vstack([x, self.family.lower, self.family.upper])
        own = self.family.points(X, t)
        rebuilt = self._affine(X, np.tile(t, (len(X), 1)), 0)[0]
        return bool(np.abs(rebuilt - own).max() <= 1e-9 * (1.0 + np.abs(own).max()))

    def _affine(self, x: np.ndarray, u: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        base, phi = self._phi(u, order)
        flat = phi.reshape(len(u), len(self.unit), -1)  # one stacked product (BLAS), not an einsum
        return base[0] + ((x - self.mid)[:, None, :] @ flat)[:, 0].reshape(base[0].shape), phi[:, self.free]

    def _phi(self, u: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        """The k + 1 curves' *order*-th derivatives at *u* (B, n) ((k + 1, B, n, d)) and Phi (B, k, n, d),
        remembered for the last :data:`_RECENT` (order, u): a refinement's round evaluates the curves at its
        fits' u for the slopes after its trial evaluated them there (an accepted step's u), or the round
        before did (a rejected one's), the same floats each time."""
        u = np.ascontiguousarray(u, dtype=float)
        key = (order, u.shape[0], u.tobytes())
        if key in self._recent:
            return self._recent[key]
        B, n = u.shape
        at = u.ravel()
        f = self.family
        base = f.points(self.basis, at) if order == 0 else f.derivative(self.basis, at, order)
        base = base.reshape(len(self.basis), B, n, -1)
        phi = ((base[1:] - base[0]) / self.unit[:, None, None, None]).transpose(1, 0, 2, 3)  # (B, k, n, d)
        if len(self._recent) >= _RECENT:
            del self._recent[next(iter(self._recent))]
        base.flags.writeable = phi.flags.writeable = False
        self._recent[key] = (base, phi)
        return base, phi

    def matched(self, u: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For an affine family: each fit's decision variables (B, k) whose curve's points at its *u* (B, n)
        come closest to its *target* (B, n, d) in the least-squares sense (the free ones; the others at their
        bound), not clipped, and which of them (B,) were solved: those whose free variables' columns of Phi
        have full rank. What ``family.fit_at`` gives at each fit's u, solved for all the fits together (one
        stacked QR of the (d n) x m columns and one stacked triangular solve, where ``fit_at`` takes one
        ``lstsq`` per fit: 0.1 ms of Python each, called B times per round of the fits' re-parameterization);
        the same answers to rounding."""
        base, phi = self._phi(u, 0)
        B, m = len(u), int(self.free.sum())
        x = np.repeat(self.mid[None], B, axis=0)
        if m == 0:
            return x, np.ones(B, dtype=bool)
        columns = phi[:, self.free].reshape(B, m, -1).mT  # (B, d n, m)
        q, r = np.linalg.qr(columns)
        diagonal = np.abs(np.diagonal(r, axis1=1, axis2=2))
        solved = diagonal.min(axis=1) > 1e-10 * np.maximum(diagonal.max(axis=1), 1e-300)
        rhs = (q.mT @ (target - base[0]).reshape(B, -1, 1))[..., 0]
        r[~solved] = np.eye(m)  # a rank-deficient fit: left to the family's own fit by the caller
        x[:, self.free] += np.linalg.solve(r, rhs[..., None])[..., 0]
        return x, solved

    def at(self, x: np.ndarray, u: np.ndarray, order: int = 0) -> np.ndarray:
        """The *order*-th derivative (0: the points) (B, n, d) of each curve of *x* (B, k) at its *u* (B, n):
        from Phi's k + 1 curves or from the B curves themselves, whichever are fewer."""
        if self.affine and len(x) >= len(self.basis):
            return self._affine(x, u, order)[0]
        return self._each(x[:, None], u, order)[:, 0]

    def slopes(self, x: np.ndarray, u: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`at` and its derivatives by the free variables (B, m, n, d): exact for an affine family,
        else forward differences (:func:`curveplan.fit.shifted_copies`' steps)."""
        if self.affine:
            return self._affine(x, u, order)
        m = int(self.free.sum())
        h = 1e-7 * np.maximum(1.0, np.abs(x[:, self.free]))
        population = np.repeat(x[:, None], m + 1, axis=1)  # x and its copies evaluated together
        population[:, 1 + np.arange(m), np.flatnonzero(self.free)] += h
        curves = self._each(population, u, order)
        return curves[:, 0], (curves[:, 1:] - curves[:, :1]) / h[:, :, None, None]

    def _each(self, X: np.ndarray, U: np.ndarray, order: int) -> np.ndarray:
        """The curves X (B, c, k) (c of them per fit) each at its fit's U (B, n): (B, c, n, d)."""
        B, c, k = X.shape
        n, d = U.shape[1], self.family.scenario.dim
        group = max(1, int(np.sqrt(_EACH_ENTRIES / max(1, c * n * d))))
        out = np.empty((B, c, n, d))
        for s in range(0, B, group):
            g = min(group, B - s)
            population, at = X[s:s + g].reshape(g * c, k), U[s:s + g].ravel()
            f = self.family
            curves = f.points(population, at) if order == 0 else f.derivative(population, at, order)
            out[s:s + g] = curves.reshape(g, c, g, n, d)[np.arange(g), :, np.arange(g)]
        return out


def refine(curves: Curves, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
            evaluations: int) -> tuple[np.ndarray, np.ndarray]:
    """The joint refinement of :func:`curveplan.fit.fit`, for B fits at once: each x (k,) and u (n,) of *x* (B, k), *u*
    (B, n) minimizing sum_i |C_x(u_i) - Q_i|^2 over its targets (*target* (B, n, d)), the free x within the
    bounds, u_1 ... u_(n-2) in [0, 1] (u_0 = 0 and u_(n-1) = 1 stay), in at most *evaluations* evaluations of
    the curve at trial points per refinement; each fit, when its refinement stops, restarted from its
    targets' global foot points while some target has a nearer one (:func:`recovered`), at most
    :data:`RECOVERIES` times (its u moved there once more after the last).

    Levenberg-Marquardt steps (the damping lambda times the largest diagonal entry of the normal matrix's
    x-block on the x and of its u-block on the u; lambda divided by :data:`_EASED` (1.5) after a step that
    lowers the sum, multiplied by 4 after one that does not (divided by 3, as it was, the damping fell so
    fast in the large residuals' curved valleys that every other step overshot: paper/two-curves' fits
    took 87 rounds, now 66, combination-1's 132, now 95, the same minima to 1e-8 of the range on the 14
    scenes but one of gen/field-8's fits); Marquardt's own scaling, each variable by its own diagonal entry,
    crawled along a curved valley of one of gen/field-8's fits, 2.4% above trf's end after 3,000 evaluations,
    where this scaling reaches trf's end in 300) projected onto the bounds, a
    variable at or within 1e-9 of a bound that the gradient or the step pushes out of the box held there
    for the step (:func:`_step`; Bertsekas' epsilon-active set). A fit stops when a step changes the sum by at
    most :data:`_STILL` (1e-12) of it, lowering it or not (the sum is then at its minimum to rounding: a
    rejected step there had taken some 25 more rounds, the damping raised fourfold each until it passed
    1e12; on paper/rectangle 30 of the fits' 40 rounds), or lowers it moving no variable by more than 1e-12
    of its scale, or when no damping up to 1e12 lowers it, unless it stopped at a saddle, which it leaves
    along the direction of negative curvature (:func:`_escaped`) and goes on. Every round tries one step of
    each fit still going (a fit whose step failed tries its next damping in the next round, from the same
    normal equations), a restarted fit among the others.

    Written here, not left to scipy.optimize.least_squares, for the Jacobian's structure, which least_squares
    cannot use (:func:`_normal_equations`): its trf took an SVD of the dense (d n) x (m + n - 2) Jacobian at
    every step (4.7 ms at m = 4 free variables and n = 101; 93% of the fits' time), where a step here costs
    O(n m^2) and tens of microseconds of arithmetic; trf on the sparse Jacobian (``tr_solver="lsmr"``) took
    three times as long as on the dense one (docs/performance.md, "Fits").

    The steps are Gauss-Newton's until one lowers the sum by less than :data:`_NEWTON_FROM` of it; from then on
    (near a minimum, where Gauss-Newton converges only linearly for residuals as large as a polyline's corners
    leave) the normal matrix takes the residuals' curvature where that keeps it positive definite (Newton's
    method, which alone would be drawn to the saddle)."""
    x, u, family = x.copy(), u.copy(), curves.family
    bounds = (family.lower[free], family.upper[free])
    r, cost = np.empty(target.shape), np.empty(len(x))
    lam, used, newton = np.empty(len(x)), np.empty(len(x), dtype=int), np.empty(len(x), dtype=bool)
    going, refines = np.zeros(len(x), dtype=bool), np.zeros(len(x), dtype=int)

    def begin(chosen: np.ndarray) -> None:  # a refinement of the fits *chosen* from their x and u
        r[chosen] = curves.at(x[chosen], u[chosen]) - target[chosen]
        cost[chosen] = (r[chosen] ** 2).sum(axis=(1, 2))
        lam[chosen], used[chosen], newton[chosen], refines[chosen] = 1e-3, 1, False, refines[chosen] + 1
        going[chosen] = (used[chosen] < evaluations) & (cost[chosen] > 0.0)
        again(chosen[~going[chosen]])

    def again(stopped: np.ndarray) -> None:  # the fits whose refinement stopped: restarted where that pays
        moved = list(zip(stopped, recovered(curves, x[stopped], u[stopped], target[stopped])))
        for j, new in moved:
            if new is not None:
                u[j] = new
        restart = np.array([j for j, new in moved if new is not None and refines[j] <= RECOVERIES], dtype=int)
        if len(restart):
            begin(restart)

    begin(np.arange(len(x)))
    while going.any():
        i = np.flatnonzero(going)
        gx, gu, Hxx, Hxu, Huu, descent, saddle = _normal_equations(curves, x[i], u[i], r[i], free, bounds, newton[i])
        # the damping's scale: the largest diagonal entry of each block, x and u (see the docstring)
        scale_x = np.maximum(1e-12, np.diagonal(Hxx, axis1=1, axis2=2).max(axis=1, initial=0.0))
        scale_u = np.maximum(1e-12, Huu.max(axis=1))
        # the u-block of the damped normal matrix is diagonal: eliminated, it leaves an m x m system
        dx, du = _step(gx, gu, Hxx, Hxu, Huu + (lam[i] * scale_u)[:, None],
                       np.repeat((lam[i] * scale_x)[:, None], gx.shape[1], axis=1), x[i][:, free], u[i], bounds)
        trial, trial_x, trial_u, trial_r = _trial(curves, x[i], u[i], dx, du, target[i], free)
        used[i] += 1
        before = cost[i]
        better = trial < before
        moved = np.maximum(np.abs(trial_x - x[i]).max(axis=1, initial=0.0), np.abs(trial_u - u[i]).max(axis=1))
        done = (np.abs(before - trial) <= _STILL * before) | (
            better & (moved <= 1e-12 * (1.0 + np.abs(x[i]).max(axis=1, initial=0.0))))
        newton[i] |= better & (before - trial <= _NEWTON_FROM * before)
        step = i[better]
        x[step], u[step], r[step], cost[step] = trial_x[better], trial_u[better], trial_r[better], trial[better]
        lam[step] = np.maximum(lam[step] / _EASED, 1e-12)
        lam[i[~better]] *= 4.0
        ended = done | (~better & ((used[i] >= evaluations) | (lam[i] > 1e12)))
        going[i[ended & ~saddle]] = False
        for j in np.flatnonzero(ended & saddle):  # a saddle (rare): left along its negative curvature
            left, spent = _escaped(curves, x[i[j]], u[i[j]], target[i[j]], free, (descent[0][j], descent[1][j]),
                                   float(cost[i[j]]))
            used[i[j]] += spent
            if left is None:
                going[i[j]] = False
            else:
                x[i[j]], u[i[j]], r[i[j]], cost[i[j]] = left
                lam[i[j]], newton[i[j]] = 1e-3, False
        going &= (used < evaluations) & (cost > 0.0)
        again(i[~going[i]])
    return x, u


def _escaped(curves: Curves, x: np.ndarray, u: np.ndarray, target: np.ndarray, free: np.ndarray,
             descent: tuple[np.ndarray, np.ndarray], cost: float) -> tuple[tuple[Any, ...] | None, int]:
    """A point (x, u, residuals, sum) lower than *cost* along the direction *descent* (dx (m,), du (n,)) of a
    saddle's negative curvature or its opposite (the lower of the two, + on a tie), at the longest of the
    steps 1, 1/4, 1/16 ... 4^-8 of it that lowers the sum, or None when none does; and the evaluations spent
    (two per step length tried up to that one: the 18 trials are evaluated together).
    Without it a saddle is left, or not, by rounding: the fits of demo/slalom's symmetric polylines ended at
    the symmetric saddle or in either mirror minimum as the order of a few floating-point operations went."""
    dx, du = descent
    scale = (4.0 ** -np.arange(9)[:, None] * np.array([1.0, -1.0])).ravel()  # each step length, + then -
    many = len(scale)
    trial, tx, tu, tr = _trial(curves, np.repeat(x[None], many, axis=0), np.repeat(u[None], many, axis=0),
                               scale[:, None] * dx, scale[:, None] * du, np.repeat(target[None], many, axis=0), free)
    for k in range(0, many, 2):
        pick = k if trial[k] <= trial[k + 1] else k + 1
        if trial[pick] < cost:
            return (tx[pick], tu[pick], tr[pick], float(trial[pick])), k + 2
    return None, many


def _trial(curves: Curves, x: np.ndarray, u: np.ndarray, dx: np.ndarray, du: np.ndarray, target: np.ndarray,
           free: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The points x + dx (the free variables, clipped to their bounds), u + du (clipped to [0, 1]; du_0 =
    du_(n-1) = 0) of :func:`refine` and :func:`_escaped`, B of them (*x* (B, k), *u* (B, n), *dx* (B, m),
    *du* (B, n), *target* (B, n, d)): their sums of squares (B,), x, u and residuals (B, n, d)."""
    tx, lower, upper = x.copy(), curves.family.lower, curves.family.upper
    tx[:, free] = np.clip(x[:, free] + dx, lower[free], upper[free])
    tu = np.clip(u + du, 0.0, 1.0)
    tr = curves.at(tx, tu) - target
    return (tr**2).sum(axis=(1, 2)), tx, tu, tr


def _step(gx: np.ndarray, gu: np.ndarray, Hxx: np.ndarray, Hxu: np.ndarray, diagonal: np.ndarray,
          damping: np.ndarray, x: np.ndarray, u: np.ndarray,
          bounds: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The damped steps (dx (B, m), du (B, n)) of :func:`refine`: each fit's normal equations with the
    u-block's diagonal *diagonal* (H_uu plus its damping) eliminated, an m x m system (the Schur complement)
    with *damping* on its diagonal. A variable at a bound that the step would push out of the box is held
    there and the step solved again (at most three times): clipped afterwards, it would turn the step away
    from its descent."""
    lower, upper = bounds
    keep_x, keep_u = np.ones(gx.shape, dtype=bool), np.ones(gu.shape, dtype=bool)
    settled = np.zeros(len(gx), dtype=bool)
    dx, du = np.zeros(gx.shape), np.zeros(gu.shape)
    eye = np.eye(gx.shape[1])
    for _ in range(4):
        kx, ku = keep_x.astype(float), keep_u.astype(float)
        C, g, e = Hxu * kx[:, :, None] * ku[:, None, :], gx * kx, gu * ku
        schur = Hxx * kx[:, :, None] * kx[:, None, :] + damping[:, :, None] * eye - (C / diagonal[:, None, :]) @ C.mT
        step = _solve(schur, (C @ (e / diagonal)[..., None])[..., 0] - g) * kx
        back = -(e + (C.mT @ step[..., None])[..., 0]) / diagonal * ku
        dx[~settled], du[~settled] = step[~settled], back[~settled]
        out_x = keep_x & _pushed_out(x, step, lower, upper) & ~settled[:, None]
        out_u = keep_u & _pushed_out(u, back, 0.0, 1.0) & ~settled[:, None]
        settled |= ~(out_x.any(axis=1) | out_u.any(axis=1))
        if settled.all():
            break
        keep_x, keep_u = keep_x & ~out_x, keep_u & ~out_u
    return dx, du


def _solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x (B, m) with matrix (B, m, m) @ x = rhs (B, m); the least-squares solution where a matrix is singular."""
    try:
        return np.linalg.solve(matrix, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.array([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(matrix, rhs)]).reshape(rhs.shape)


def _pushed_out(v: np.ndarray, step: np.ndarray, lower: Any, upper: Any) -> np.ndarray:
    """Which variables *v* a *step* pushes out of [lower, upper] from the bound or within 1e-9 of the range of
    it (Bertsekas' epsilon-active set: without the margin a variable approaching its bound by ever smaller
    damped steps never reaches it, and the refinement crawls through its evaluations)."""
    margin = 1e-9 * (np.asarray(upper) - np.asarray(lower))
    return ((v <= lower + margin) & (step < 0.0)) | ((v >= upper - margin) & (step > 0.0))


def _normal_equations(curves: Curves, x: np.ndarray, u: np.ndarray, r: np.ndarray, free: np.ndarray,
                      bounds: tuple[np.ndarray, np.ndarray], newton: np.ndarray) -> tuple[Any, ...]:
    """The gradients (g_x (B, m), g_u (B, n)) and normal matrices (H_xx (B, m, m), H_xu (B, m, n), the
    diagonal H_uu (B, n)) of sum_i |r_i|^2 / 2 at each fit's x (B, k), u (B, n) with the residuals *r*
    (B, n, d), for :func:`refine`; and the direction (dx (B, m), du (B, n)) of a saddle's negative
    curvature, where *saddle* (B,) says there is one.

    The Jacobian is [A | T]: A (d n, m) the points' derivatives by the m free x (:meth:`Curves.slopes`:
    exact for an affine family, else forward differences), T block-diagonal, target i's d rows depending on
    u_i alone through the tangent t_i = C'(u_i); so H_uu is the diagonal |t_i|^2 and H_xu's column i is
    A_i^T t_i. The ends' u and the variables held at a bound (there, with the gradient pointing out of the
    box) get zero rows and columns. Where *newton*, the residuals' curvature is added where it keeps the
    Schur complement of H_uu positive definite: r_i . C''(u_i) to H_uu and r_i . dC'(u_i)/dx to H_xu (exact
    for a family linear in x, whose d^2 C / dx^2 is zero: the Bezier, B-spline and polynomial; the
    Gauss-Newton part otherwise)."""
    lower, upper = bounds
    B, m = len(x), int(free.sum())
    A = curves.slopes(x, u, 0)[1].copy()  # (B, m, n, d)
    speed, turned = curves.slopes(x, u, 1)
    tangent = speed.copy()
    tangent[:, [0, -1]] = 0.0  # u_0 = 0 and u_(n-1) = 1 stay: the curve's ends are the polyline's
    flat = A.reshape(B, m, -1)  # a view: the x-block's products as stacked matrix products (BLAS)
    gx, gu = (flat @ r.reshape(B, -1, 1))[..., 0], (tangent * r).sum(axis=2)
    hold_x, hold_u = _pushed_out(x[:, free], -gx, lower, upper), _pushed_out(u, -gu, 0.0, 1.0)
    A[hold_x], tangent[hold_u], gx[hold_x], gu[hold_u] = 0.0, 0.0, 0.0, 0.0
    Hxx, Hxu = flat @ flat.mT, np.einsum("bjnd,bnd->bjn", A, tangent)
    Huu = (tangent**2).sum(axis=2)
    descent, saddle = (np.zeros((B, m)), np.zeros(u.shape)), np.zeros(B, dtype=bool)
    w = np.flatnonzero(newton)
    if len(w):
        moving, held = Huu[w] > 0.0, hold_x[w]
        bent = Huu[w] + np.where(moving, (curves.at(x[w], u[w], 2) * r[w]).sum(axis=2), 0.0)
        cross = Hxu[w] + np.where(moving[:, None, :] & ~held[:, :, None],
                                  np.einsum("bjnd,bnd->bjn", turned[w], r[w]), 0.0)
        curved = np.where(moving, bent > 0.0, True).all(axis=1)
        safe = np.where(moving, bent, 1.0)
        part = np.where(moving[:, None, :], cross, 0.0)
        values, vectors, lowest, largest = _held_eigh(Hxx[w] - (part / safe[:, None, :]) @ part.mT, held)
        positive = curved & (lowest > 0.0)
        Hxu[w[positive]], Huu[w[positive]] = cross[positive], bent[positive]
        found = np.flatnonzero(curved & (lowest < -1e-9 * largest))  # a saddle: its direction of negative curvature
        if len(found):
            dx = np.where(held[found], 0.0, vectors[found, :, 0])
            dx *= np.sign(dx[np.arange(len(found)), np.abs(dx).argmax(axis=1)])[:, None]
            descent[0][w[found]] = dx
            descent[1][w[found]] = np.where(moving[found], -np.einsum("bjn,bj->bn", cross[found], dx) / safe[found],
                                            0.0)
            saddle[w[found]] = True
    return gx, gu, Hxx, Hxu, Huu, descent, saddle


def _held_eigh(schur: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The eigen-decomposition of each matrix of *schur* (B, m, m) without the rows and columns *held* (B, m):
    eigenvalues (B, m) and vectors (B, m, m) (the first ones those of the kept rows, in order), and each kept
    matrix's lowest and largest absolute eigenvalue (B,) (the lowest +inf where every row is held).

    The held rows and columns are replaced by a diagonal entry above every eigenvalue of the rest (twice
    the sum of the absolute entries, more than Gershgorin's bound), so that one stacked ``eigh`` serves
    matrices of different sizes: their eigenvalues come after the kept matrix's, its own unchanged."""
    diagonal = np.arange(schur.shape[1])
    kept = np.where(held[:, :, None] | held[:, None, :], 0.0, schur)
    above = 2.0 * np.abs(kept).sum(axis=(1, 2)) + 1.0
    kept[:, diagonal, diagonal] = np.where(held, above[:, None], kept[:, diagonal, diagonal])
    values, vectors = np.linalg.eigh(kept)
    size = (~held).sum(axis=1)
    top = values[np.arange(len(values)), np.maximum(size - 1, 0)]
    lowest = np.where(size > 0, values[:, 0], np.inf)
    return values, vectors, lowest, np.where(size > 0, np.maximum(np.abs(values[:, 0]), np.abs(top)), 0.0)


def feet_on(curve: np.ndarray, aims: np.ndarray) -> np.ndarray:
    """For each of *aims* (M, n, d), the index of its nearest point on its fit's *curve* (M, G, d), coarse to
    fine, for all the fits at once: the nearest of every :data:`_COARSE`-th point, then the nearest of the
    points within :data:`_COARSE` of that one. That is the exact nearest point but where two parts of the
    curve come within the coarse spacing's rounding of the same distance from a target; then it may be the
    other part's foot, as near to that rounding. What the fits' re-parameterizations (``fit._start``) take
    instead of one k-d tree per fit (:func:`nearest`; 2,001 points, 101 queries): paper/rectangle's 8 fits'
    trees took 5 ms of CPU, this 1.3 ms at the same load, all the fits' in a few numpy calls. The refinement's restarts
    (:func:`recovered`) keep the exact trees: there this search missed the restart of one of gen/field-8's
    fits, which ended farther from its polyline (rms distance +4.5e-4)."""
    M, G, d = curve.shape
    coarse = np.ascontiguousarray(curve[:, ::_COARSE])  # (M, C, d); contiguous, or matmul takes a slow loop
    # |q - c|^2 less |q|^2 (the same for every c of a target): one stacked product, then in place (a new
    # array of this size per operation cost 10 times the arithmetic, in page faults)
    square = aims @ coarse.mT  # (M, n, C)
    square *= -2.0
    square += (coarse**2).sum(axis=2)[:, None, :]
    near = square.argmin(axis=2) * _COARSE  # (M, n)
    window = np.clip(near[:, :, None] + np.arange(-_COARSE, _COARSE + 1), 0, G - 1)  # (M, n, 2 _COARSE + 1)
    index = window + (G * np.arange(M))[:, None, None]  # into each coordinate's (M G,) values
    fine = sum((np.ascontiguousarray(curve[..., c]).ravel()[index] - aims[:, :, c, None]) ** 2 for c in range(d))
    return np.take_along_axis(window, np.argmin(fine, axis=2)[..., None], axis=2)[..., 0]


def nearest(points: np.ndarray, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distances and indices of the nearest of *points* (N, d) to each of *queries* (Q, d), by a k-d tree
    (scipy's cKDTree) built without the median splits and node compaction: its queries are exact as well,
    and for the fits' one query per target of a 2,001-point curve the default tree's build was most of the
    cost (0.9 ms against 0.4 ms per curve, the same answers on the 14 scenes' fits)."""
    from scipy.spatial import cKDTree

    near, index = cKDTree(points, balanced_tree=False, compact_nodes=False).query(queries)
    return np.asarray(near), np.asarray(index)


def recovered(curves: Curves, x: np.ndarray, u: np.ndarray, target: np.ndarray) -> list[np.ndarray | None]:
    """For each fit of *x* (S, k), *u* (S, n), *target* (S, n, d): its parameters u with each target whose
    nearest point on the curve (among 2,001 points at equally spaced t, by a k-d tree) is nearer than its
    point at u_i moved there; None when there is none.

    The joint refinement moves each u_i only down its own target's distance, so a u_i that starts on the wrong
    side of a bend stays at a local foot point, and x with it (a polynomial of the paper's kind fitted 0.26
    away from itself, a B-spline 0.14 away with a control point at the bound); restarting from the global
    foot points leaves such minima."""
    if len(x) == 0:
        return []
    grid = np.linspace(0.0, 1.0, 2001)
    dense = curves.family.points(x, grid)  # (S, 2001, d): the fits' curves in one call
    now = np.sqrt(((curves.at(x, u) - target) ** 2).sum(axis=2))
    out: list[np.ndarray | None] = []
    for j in range(len(x)):  # one k-d tree per curve: exact, not feet_on (see there)
        near, index = nearest(dense[j], target[j])
        better = near < now[j] * (1.0 - 1e-3) - 1e-9 * curves.family.scenario.extent
        better[0] = better[-1] = False
        out.append(np.where(better, grid[index], u[j]) if better.any() else None)
    return out
