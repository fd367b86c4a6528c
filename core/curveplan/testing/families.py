"""The path families' contract: :func:`check_path_family`."""

from __future__ import annotations

import numpy as np

from ..interfaces import PathFamily
from ..scenario import Scenario
from ._common import CONTRACT_SCENARIO, CONTRACT_SCENARIO_3D, check_identity, fail, random_population


def check_path_family(cls: type[PathFamily], scenario: Scenario | None = None, samples: int = 101) -> None:
    """Shapes (P, n, d); the curve runs from start to goal; the length is at least the straight distance and
    matches the sum of chords of a fine sampling; the first and second derivatives match central differences
    of the points; the curvature is finite and non-negative; evaluation is deterministic and the same for a row
    alone as within a population; where the family has an acceleration bound (``has_acceleration_bound``),
    it is never below |P''| sampled finely on random routes; ``fit`` of one of its routes gives that route
    back.

    :param scenario: the scenario to check on; default: :data:`CONTRACT_SCENARIO`, and also
        :data:`CONTRACT_SCENARIO_3D` for a family whose ``dims`` include 3.
    """
    who = check_identity(cls, "path family")
    if scenario is not None:
        _check_family_on(who, cls, scenario, samples)
        return
    _check_family_on(who, cls, CONTRACT_SCENARIO, samples)
    if 3 in cls.dims:
        _check_family_on(who, cls, CONTRACT_SCENARIO_3D, samples)


def _check_family_on(who: str, cls: type[PathFamily], scenario: Scenario, samples: int) -> None:
    family = cls(scenario, cls.Options(), samples=samples)
    k, d = family.n_var, scenario.dim
    if family.lower.shape != (k,) or family.upper.shape != (k,) or not np.all(family.lower <= family.upper):
        fail(who, f"bounds must be two arrays of shape ({k},) with lower <= upper")
    X = random_population(family.lower, family.upper, 7, 0)
    pts = family.points(X)
    if pts.shape != (7, samples, d):
        fail(who, f"points of 7 routes at {samples} samples in {d}-D: expected shape (7, {samples}, {d}), got "
              f"{pts.shape}")
    if not np.allclose(pts[:, 0], scenario.start, atol=1e-9) or not np.allclose(pts[:, -1], scenario.goal, atol=1e-9):
        fail(who, "every route must start at the scenario's start and end at its goal")
    if not np.array_equal(family.points(X), pts) or not np.allclose(family.points(X[3]), pts[3:4], rtol=1e-12):
        fail(who, "points must be deterministic and the same for a row alone as within a population")
    length = family.length(X)
    straight = float(np.linalg.norm(np.subtract(scenario.goal, scenario.start)))
    if length.shape != (7,) or np.any(length < straight * (1 - 1e-9)):
        fail(who, "lengths must be (P,) and at least the straight start-goal distance")
    fine = family.points(X, np.linspace(0.0, 1.0, 20001))
    chords = np.sqrt((np.diff(fine, axis=1) ** 2).sum(axis=-1)).sum(axis=1)
    if not np.allclose(length, chords, rtol=1e-3):
        fail(who, f"length (Simpson at {samples} samples) strays from the chord length of a fine sampling "
              f"by more than 0.1%: {length} against {chords}")
    t = np.linspace(0.1, 0.9, 9)
    for order, h, differences in ((1, 1e-5, _first_differences), (2, 1e-4, _second_differences)):
        reference = differences(family.points(X, np.concatenate([t - h, t, t + h])), h)
        if not np.allclose(family.derivative(X, t, order), reference, rtol=1e-4, atol=1e-4 * straight):
            fail(who, f"the {'first' if order == 1 else 'second'} derivative disagrees with central differences "
                  "of the points")
    kappa = family.curvature(X, t)
    if kappa.shape != (7, t.size) or np.any(kappa < 0) or np.any(np.isnan(kappa)):
        fail(who, "curvature must be (P, n), non-negative and never NaN")
    if cls.has_acceleration_bound:
        _check_acceleration_bound(who, family, X, straight)
    _check_fit(who, family, straight)


def _check_fit(who: str, family: PathFamily, straight: float) -> None:
    """``fit`` (what ``init = "shortest-path"`` uses) gives back decision variables within the bounds whose
    curve is the family's own route it was given, sampled as a polyline: within 1e-3 of the start-goal
    distance in the (discrete, dense) Hausdorff distance. The route is a moderate one: the shortest of 64
    random routes."""
    from scipy.spatial import cKDTree

    X = random_population(family.lower, family.upper, 64, 1)
    x = X[int(np.argmin(family.length(X)))]
    t = np.linspace(0.0, 1.0, 2001)
    route = family.points(x, t)[0]
    fitted = np.asarray(family.fit(route), dtype=float)
    if fitted.shape != (family.n_var,) or np.any(fitted < family.lower) or np.any(fitted > family.upper):
        fail(who, f"fit must return ({family.n_var},) decision variables within the bounds, got {fitted.shape}")
    again = family.points(fitted, t)[0]
    gap = max(np.max(cKDTree(route).query(again)[0]), np.max(cKDTree(again).query(route)[0]))
    if gap > 1e-3 * straight:
        fail(who, f"fit of the family's own route strays {gap:.3g} from it (Hausdorff; more than 1e-3 of the "
              "start-goal distance)")


def _first_differences(points: np.ndarray, h: float) -> np.ndarray:
    """Central first differences at the middle third of points (P, 3n, d) taken at t - h, t, t + h."""
    before, _, after = np.split(points, 3, axis=1)
    return (after - before) / (2 * h)


def _second_differences(points: np.ndarray, h: float) -> np.ndarray:
    """Central second differences at the middle third of points (P, 3n, d) taken at t - h, t, t + h."""
    before, at, after = np.split(points, 3, axis=1)
    return (after - 2 * at + before) / h**2


def _check_acceleration_bound(who: str, family: PathFamily, X: np.ndarray, straight: float) -> None:
    """The bound (P,) is at least |P''| everywhere on [0, 1]. The reference is second differences of the points
    on a fine grid: each is a weighted mean of P'' over its two steps, so it never exceeds the true maximum."""
    try:
        bound = family.acceleration_bound(X)
    except ValueError as err:  # not one number per route
        fail(who, str(err))
    if not np.all(np.isfinite(bound)):
        fail(who, f"_acceleration_bound must be finite, got {bound}")
    steps = 4000
    pts = family.points(X, np.linspace(0.0, 1.0, steps + 1))
    second = (pts[:, 2:] - 2 * pts[:, 1:-1] + pts[:, :-2]) * steps**2
    sampled = np.sqrt((second**2).sum(axis=-1)).max(axis=1)
    low = np.flatnonzero(bound * (1 + 1e-6) + 1e-6 * straight < sampled)
    if low.size:
        p = int(low[0])
        fail(who, f"_acceleration_bound {bound[p]:.6g} is below |P''| = {sampled[p]:.6g} sampled on route {p} "
              "(it must bound |P''(t)| over all of [0, 1]: verification relies on it)")
