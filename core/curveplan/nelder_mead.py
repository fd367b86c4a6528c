"""Nelder-Mead as a generator: scipy.optimize's bounded method step for step, one point asked for at a time.

scipy's ``minimize(method="Nelder-Mead")`` calls its function once per point, so each minimization is a
sequence of single evaluations. :func:`nelder_mead` is the same algorithm (scipy 1.17's
``_minimize_neldermead`` with ``bounds`` and an ``initial_simplex``, the standard coefficients, ``xatol =
fatol = 0``) written as a generator that yields each point and is sent its value, so that a caller can
advance many minimizations together and evaluate their points in one batch
(:func:`curveplan.warm_start.starts`' repairs: one ``violations`` call for every colliding fit's next
point, where each route's test alone costs several times its share of a batch's). It asks for the same
points in the same order as scipy (tests/test_nelder_mead.py, against scipy itself).
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

__all__ = ["nelder_mead"]

# scipy's standard (non-adaptive) coefficients: reflection, expansion, contraction, shrink
_RHO, _CHI, _PSI, _SIGMA = 1.0, 2.0, 0.5, 0.5


def nelder_mead(simplex: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Generator[np.ndarray, float, None]:
    """Minimize within [lower, upper] from the first simplex *simplex* (k + 1, k): yields each point (k,) to
    evaluate and expects its value sent back; stops (returns) where scipy's method converges with ``xatol =
    fatol = 0``, that is when the simplex has collapsed to one point of one value. There is no limit on the
    points asked for: the caller stops asking (scipy's ``maxfev`` is the number of values sent).

    The simplex's vertices above an upper bound are reflected into the box and then clipped, as scipy does;
    every point yielded is within the bounds."""
    sim = np.asarray(simplex, dtype=float).copy()
    N = sim.shape[1]
    sim = np.clip(np.where(sim > upper, 2 * upper - sim, sim), lower, upper)
    fsim = np.full((N + 1,), np.inf, dtype=float)
    for k in range(N + 1):
        fsim[k] = yield sim[k].copy()
    for _ in range(2):  # scipy sorts twice here (argsort is not stable: the same calls give the same order)
        ind = np.argsort(fsim)
        sim, fsim = np.take(sim, ind, 0), np.take(fsim, ind, 0)
    while True:
        if np.max(np.ravel(np.abs(sim[1:] - sim[0]))) <= 0.0 and np.max(np.abs(fsim[0] - fsim[1:])) <= 0.0:
            return
        xbar = np.add.reduce(sim[:-1], 0) / N
        xr = np.clip((1 + _RHO) * xbar - _RHO * sim[-1], lower, upper)
        fxr = yield xr
        if fxr < fsim[0]:
            xe = np.clip((1 + _RHO * _CHI) * xbar - _RHO * _CHI * sim[-1], lower, upper)
            fxe = yield xe
            sim[-1], fsim[-1] = (xe, fxe) if fxe < fxr else (xr, fxr)
        elif fxr < fsim[-2]:
            sim[-1], fsim[-1] = xr, fxr
        else:
            shrink = False
            if fxr < fsim[-1]:  # the outside contraction
                xc = np.clip((1 + _PSI * _RHO) * xbar - _PSI * _RHO * sim[-1], lower, upper)
                fxc = yield xc
                if fxc <= fxr:
                    sim[-1], fsim[-1] = xc, fxc
                else:
                    shrink = True
            else:  # the inside contraction
                xcc = np.clip((1 - _PSI) * xbar + _PSI * sim[-1], lower, upper)
                fxcc = yield xcc
                if fxcc < fsim[-1]:
                    sim[-1], fsim[-1] = xcc, fxcc
                else:
                    shrink = True
            if shrink:
                for j in range(1, N + 1):
                    sim[j] = np.clip(sim[0] + _SIGMA * (sim[j] - sim[0]), lower, upper)
                    fsim[j] = yield sim[j].copy()
        ind = np.argsort(fsim)
        sim, fsim = np.take(sim, ind, 0), np.take(fsim, ind, 0)
