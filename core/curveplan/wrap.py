"""The shortest curve of a family that goes round a polyline's bends: a warm start that cuts no corner.

A least-squares fit (:func:`curveplan.fit.fit`) is the family's curve *closest* to a shortest polyline. Where
the family cannot follow the polyline's bends, the closest curve can be far from the shortest one of the
same homotopy class: round the tip of the paper's curve-two-lines region the cubic Bezier that fits the
shortest polyline best overshoots the goal and is 25-29% longer than the bound, while that class's shortest
collision-free cubic is 4% longer (docs/warm-start.md). :func:`wrap` looks for the shortest curve directly:
every bend of the polyline (a vertex where it turns round an obstacle's corner) must be passed on its outer
side, which is where the polyline's homotopy class passes it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .fit import shifted_copies
from .path_family import PathFamily

__all__ = ["wrap", "bends", "WRAP_ITERATIONS", "WRAP_BENDS"]

#: The most iterations of SLSQP in :func:`wrap`.
WRAP_ITERATIONS = 200

#: The most bends :func:`wrap` constrains (the sharpest, those farthest off their chords): SLSQP's matrices
#: grow with the square of the bends and its steps with the cube, so a polyline round thousands of small
#: obstacles would otherwise cost minutes and gigabytes (3,000 vertices of a zigzag, capped: 1.8 s, 34 MB). The
#: shortest paths of the scenes in docs/warm-start.md have at most 135 (paper/two-curves).
WRAP_BENDS = 256


def wrap(family: PathFamily, polyline: Any, x0: np.ndarray) -> np.ndarray:
    """The decision variables (k,) of the shortest curve of *family*, found from *x0* (k,), that passes each
    bend of *polyline* (V, d) on the bend's outer side; within the bounds.

    A bend is an inner vertex v_j off the chord between its neighbours: its tangent t_j is the chord's
    direction and its outer normal n_j the direction of v_j - m_j across the chord, m_j the chord's midpoint
    (a shortest path turns towards the obstacle it goes round, so the chord runs on the obstacle's side).
    With one curve parameter u_j per bend, the problem is

        minimize length(x)  subject to  (C_x(u_j) - v_j) . t_j = 0  and  (C_x(u_j) - v_j) . n_j >= 0,

    that is, the curve crosses the line (the plane, in 3-D) through v_j across the polyline on the outer side.
    Solved by scipy.optimize.minimize's SLSQP (smooth objective and constraints, a handful to a few hundred
    of them, bounds on x and u), with Jacobians as in :func:`curveplan.fit.fit`: forward differences over x
    (one population of shifted copies), dC/du for u. Twice, u_j starting at v_j's nearest point on x0's curve
    and at v_j's share of the polyline's length; the shorter end that meets the constraints (to 1e-6 of the
    extent) is kept. The problem is not convex, and from either start alone SLSQP ended in local minima that
    rounding could change (on curve-two-lines 1.058 or 1.111 times the bound as OpenBLAS used one thread or
    two, from the nearest points; on combination-1 1.04 or 1.83, from the shares).

    The constraints hold at the bends only, so between them the curve may still touch an obstacle; the caller
    checks it (and repairs it, :func:`curveplan.warm_start.repair`). Returns *x0* when the polyline has no bend.
    Of more than :data:`WRAP_BENDS` bends the sharpest are kept.
    """
    from scipy.optimize import minimize

    line = np.asarray(polyline, dtype=float)
    v, outer, along, shares = bends(line, family.scenario.extent)
    if len(v) == 0:
        return x0
    lower, upper = family.lower, family.upper
    free = lower < upper
    k, j = int(free.sum()), len(v)
    rows = np.arange(j)

    def unpack(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = x0.copy()
        x[free] = z[:k]
        return x, z[k:]

    def length(z: np.ndarray) -> float:
        return float(family.length(unpack(z)[0])[0])

    def length_jacobian(z: np.ndarray) -> np.ndarray:
        x, _ = unpack(z)
        copies, h = shifted_copies(x, free)
        return np.concatenate([(family.length(copies) - family.length(x)[0]) / h, np.zeros(j)])

    # SLSQP asks for the equality and the inequality constraints (and their Jacobians) at the same z in turn:
    # the curve's points there, and their differences by x and u, are computed once for both
    memo: dict[str, Any] = {}

    def at(z: np.ndarray) -> dict[str, Any]:
        if "z" not in memo or not np.array_equal(memo["z"], z):
            memo.clear()
            memo["z"], (memo["x"], memo["u"]) = z.copy(), unpack(z)
            memo["points"] = family.points(memo["x"], memo["u"])
        return memo

    def offsets(z: np.ndarray) -> np.ndarray:
        return at(z)["points"][0] - v  # (J, d)

    def offsets_jacobian(z: np.ndarray, direction: np.ndarray) -> np.ndarray:
        m = at(z)
        if "moved" not in m:
            copies, m["h"] = shifted_copies(m["x"], free)
            m["moved"], m["tangent"] = family.points(copies, m["u"]) - m["points"], family.derivative(m["x"], m["u"])[0]
        by_x = (m["moved"] * direction).sum(axis=-1) / m["h"][:, None]  # (k, J)
        by_u = np.zeros((j, j))
        by_u[rows, rows] = (m["tangent"] * direction).sum(axis=-1)
        return np.hstack([by_x.T, by_u])

    constraints: Any = [  # SLSQP's own form: {"type", "fun", "jac"}
        {"type": "eq", "fun": lambda z: (offsets(z) * along).sum(axis=-1),
         "jac": lambda z: offsets_jacobian(z, along)},
        {"type": "ineq", "fun": lambda z: (offsets(z) * outer).sum(axis=-1),
         "jac": lambda z: offsets_jacobian(z, outer)},
    ]
    bounds = list(zip(lower[free], upper[free])) + [(0.0, 1.0)] * j
    tolerance = 1e-6 * family.scenario.extent
    grid = np.linspace(0.0, 1.0, 2001)
    curve = family.points(x0, grid)[0]
    nearest = grid[np.argmin(((curve[None] - v[:, None]) ** 2).sum(axis=-1), axis=1)]
    ends = []
    for u_start in (nearest, shares):
        z = minimize(length, np.concatenate([np.clip(x0[free], lower[free], upper[free]), u_start]),
                     jac=length_jacobian, method="SLSQP", bounds=bounds, constraints=constraints,
                     options={"maxiter": WRAP_ITERATIONS}).x
        off = offsets(z)
        missed = max(float(np.abs((off * along).sum(axis=-1)).max()), float(-(off * outer).sum(axis=-1).min()))
        ends.append((missed > tolerance, length(z), unpack(z)[0]))
    return np.clip(min(ends, key=lambda end: end[:2])[2], lower, upper)


def bends(line: np.ndarray, extent: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The bends of a polyline (V, d) that :func:`wrap` constrains (at most :data:`WRAP_BENDS`, the sharpest):
    their vertices (J, d), outer normals (J, d), tangents (J, d) and shares (J,) of the polyline's length from
    its start."""
    walked = np.concatenate([[0.0], np.cumsum(np.sqrt((np.diff(line, axis=0) ** 2).sum(axis=1)))])
    v, before, after = line[1:-1], line[:-2], line[2:]
    along = after - before
    span = np.sqrt((along ** 2).sum(axis=1))
    along = along / np.where(span > 0.0, span, 1.0)[:, None]
    outer = v - (before + after) / 2
    outer -= (outer * along).sum(axis=1, keepdims=True) * along  # across the chord: none on a straight run
    size = np.sqrt((outer ** 2).sum(axis=1))
    bend = (size > 1e-9 * extent) & (span > 0.0)
    if np.count_nonzero(bend) > WRAP_BENDS:
        sharpest = np.argsort(np.where(bend, -size, np.inf), kind="stable")[:WRAP_BENDS]
        bend = np.zeros_like(bend)
        bend[sharpest] = True
    return v[bend], outer[bend] / size[bend, None], along[bend], walked[1:-1][bend] / walked[-1]
