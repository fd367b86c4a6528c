"""Differential test of the continuous feasibility test against an independent dense reference.

For every obstacle kind and checker, random cubic Bezier routes (700 samples, the paper's setting) are decided
by ``RouteProblem.evaluate`` (``test = "continuous"``) and compared with a reference that shares no code with
curveplan's checkers: shapely's distance from a very fine polyline of the curve (20,001 points) to shapely
geometries of the obstacles (rectangles and polygons exact, a circle by its centre and radius, the curved kinds
as their outline at 1e-5 of the scene's extent), and the fine polyline's vertices against the bounds.

Every route gets its own required clearance c = max(0, D + u tau), u uniform in [-3, 3], D its reference
clearance and tau the test's tolerance, so that most routes lie within a few tolerances of the decision
boundary; in the ``bounds`` scene (no obstacle) the bounds are moved instead, so that the route's lowest point
lies within a few tolerances of the wall, inside or out. The ``thin-wall`` scene is a wall 0.004 wide, thinner
than the spacing of the samples (about 0.02), which the samples test misses. Counted per kind and checker:

- accepted below required: accepted although the reference says the clearance is below c, or the route leaves
  the bounds (beyond the reference's own error): must be 0 (conservative);
- rejected with more than tolerance to spare: rejected although the reference clearance exceeds c + tau and the
  route keeps more than tau inside the bounds: must be 0 (tight);
- accepted but not verified (``RouteProblem.verify``, the finer independent check): must be 0.

Run:  python benchmarks/continuous_differential.py [--routes 10000] [--fcl-routes N] > out.md
(the output goes into docs/checkers.md). tests/test_continuous.py runs the same harness on fewer routes.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from typing import Any

import numpy as np
import shapely

import curveplan

CHECKERS = ("analytic", "shapely", "fcl")
FINE = 20_001
CURVED = ("curve-two-lines", "two-curves")
SQUARE = {"bounds": [0.0, 10.0, 0.0, 10.0], "start": [0.5, 0.5], "goal": [9.5, 9.5]}

#: name -> (scenario table, box (xmin, xmax, ymin, ymax) the free control points are drawn from)
SCENES: dict[str, tuple[dict[str, Any], tuple[float, float, float, float]]] = {
    "rectangle": ({**SQUARE, "obstacles": [{"kind": "rectangle", "x": [4.0, 6.0], "y": [4.0, 6.5]}]},
                  (0.5, 9.5, 0.5, 9.5)),
    "thin-wall": ({**SQUARE, "obstacles": [{"kind": "rectangle", "x": [5.0, 5.004], "y": [2.0, 8.0]}]},
                  (0.5, 9.5, 0.5, 9.5)),
    "circle": ({**SQUARE, "obstacles": [{"kind": "circle", "center": [5.0, 5.0], "radius": 1.5}]},
               (0.5, 9.5, 0.5, 9.5)),
    "triangle": ({**SQUARE, "obstacles": [{"kind": "polygon", "vertices": [[3.5, 3.5], [7.0, 4.0], [4.5, 7.0]]}]},
                 (0.5, 9.5, 0.5, 9.5)),
    "polygon (non-convex)": ({**SQUARE, "obstacles": [{"kind": "polygon", "vertices": [
        [3.0, 3.0], [7.0, 3.0], [7.0, 4.5], [4.5, 4.5], [4.5, 7.0], [3.0, 7.0]]}]}, (0.5, 9.5, 0.5, 9.5)),
    "curve-two-lines": ({"name": "paper/curve-two-lines"}, (-4.0, 19.0, -4.0, 19.0)),
    "two-curves": ({"name": "paper/two-curves"}, (6.0, 19.0, -4.0, 14.0)),
    "bounds": ({"bounds": [0.0, 10.0, 0.0, 10.0], "start": [1.0, 1.0], "goal": [9.0, 1.0]}, (1.0, 9.0, -1.0, 3.0)),
}


@dataclasses.dataclass
class Counts:
    """The outcome for one kind and checker."""

    routes: int = 0
    accepted: int = 0
    accepted_below_required: int = 0
    rejected_with_tolerance_to_spare: int = 0
    accepted_not_verified: int = 0
    samples_accepted_below_required: int = 0
    seconds: float = 0.0


def _reference_geometry(ob: curveplan.Obstacle, extent: float) -> tuple[shapely.Geometry, float, float]:
    """``(geometry, radius, error)``: the distance to *ob* is ``distance(geometry) - radius`` within *error*."""
    if isinstance(ob, curveplan.Circle):
        return shapely.Point(ob.center), ob.radius, 0.0
    if isinstance(ob, curveplan.Rectangle):
        return shapely.box(ob.x[0], ob.y[0], ob.x[1], ob.y[1]), 0.0, 0.0
    if isinstance(ob, curveplan.Polygon):
        return shapely.Polygon(ob.vertices), 0.0, 0.0
    tol = 1e-5 * extent
    return shapely.Polygon(ob.outline(tol)), 0.0, tol


def reference(problem: curveplan.RouteProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(clearance D (R,), lowest distance to the bounds W (R,), error (R,))`` of routes X from the fine
    polyline; W < 0 where the route leaves the bounds. The true values lie within *error* of these."""
    scenario = problem.scenario
    fine = problem.family.points(X, np.linspace(0.0, 1.0, FINE))
    chord = problem.family._acceleration_bound(X) / (8.0 * (FINE - 1) ** 2)  # the fine polyline's own error
    xmin, xmax, ymin, ymax = scenario.bounds
    x, y = fine[..., 0], fine[..., 1]
    wall = np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y)).min(axis=1)
    clearance = np.full(len(X), np.inf)
    error = chord.copy()
    lines = shapely.linestrings(fine)
    for ob in scenario.obstacles:
        geom, radius, err = _reference_geometry(ob, scenario.extent)
        clearance = np.minimum(clearance, np.maximum(shapely.distance(geom, lines) - radius, 0.0))
        error = np.maximum(error, chord + err)
    return clearance, wall, error


def routes(problem: curveplan.RouteProblem, box: tuple[float, float, float, float], n: int,
           rng: np.random.Generator) -> np.ndarray:
    """*n* cubic Bezier routes whose two free control points are uniform in *box*; at least three quarters of
    them (where enough are drawn) have no sample inside an obstacle, so that most miss it, many narrowly."""
    xmin, xmax, ymin, ymax = box
    X = rng.uniform([xmin, ymin, xmin, ymin], [xmax, ymax, xmax, ymax], (8 * n, 4))
    free = ~problem.violations(X, "samples").any(axis=(1, 2))
    keep = np.concatenate([X[free][: n - n // 4], X[~free], X[free][n - n // 4:]])[:n]
    return keep[rng.permutation(len(keep))]


def run(kind: str, checker: str, n: int, seed: int = 0) -> Counts:
    """Decide *n* random routes of scene *kind* with *checker* and count the disagreements with the reference."""
    table, box = SCENES[kind]
    base = curveplan.build_problem({"scenario": table, "checker": {"backend": checker},
                                    "optimizer": {"name": "ga"}})
    rng = np.random.default_rng(seed)
    X = routes(base, box, n, rng)
    started = time.perf_counter()
    clearance, wall, error = reference(base, X)
    u = rng.uniform(-3.0, 3.0, n)
    tau = base.test_tolerance
    out = Counts(routes=n)
    for p in range(n):
        scenario, c = base.scenario, 0.0
        if base.model.n_obstacles:
            c = max(0.0, float(clearance[p] + u[p] * tau))
            true_wall = wall[p]
        else:  # move the lowest wall so that the route's lowest point lies u tau inside it (outside for u < 0)
            xmin, xmax, ymin, ymax = scenario.bounds
            low = ymin + wall[p] - u[p] * tau
            scenario = dataclasses.replace(scenario, bounds=(xmin, xmax, low, ymax))
            true_wall = u[p] * tau
        problem = curveplan.RouteProblem(scenario, base.family, base.model, base.constraint, clearance=c,
                                         test_tolerance=tau)
        accepted = bool(problem.evaluate(X[p]).feasible[0])
        below = bool(clearance[p] + error[p] < c or true_wall + error[p] < 0.0)
        spare = bool(clearance[p] - error[p] > c + tau and true_wall - error[p] > tau)
        out.accepted += accepted
        out.accepted_below_required += accepted and below
        out.rejected_with_tolerance_to_spare += (not accepted) and spare
        out.accepted_not_verified += accepted and not bool(problem.verify(X[p])[0][0])
        samples = not problem.violations(X[p], "samples").any()
        out.samples_accepted_below_required += samples and bool(clearance[p] + error[p] < c)
    out.seconds = time.perf_counter() - started
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--routes", type=int, default=10_000, help="routes per kind and checker")
    parser.add_argument("--fcl-routes", type=int, default=None, help="routes per kind for fcl (default: --routes)")
    parser.add_argument("--curved-routes", type=int, default=None,
                        help="routes per checker for the curved kinds (default: as the others)")
    parser.add_argument("--kinds", help="comma-separated subset of the scenes (default: all)")
    parser.add_argument("--checkers", help="comma-separated subset of the checkers (default: all three)")
    args = parser.parse_args()
    kinds = args.kinds.split(",") if args.kinds else list(SCENES)
    checkers = args.checkers.split(",") if args.checkers else list(CHECKERS)
    print(f"Made by `python benchmarks/continuous_differential.py {' '.join(sys.argv[1:])}` (curveplan "
          f"{curveplan.__version__}): cubic Bezier, 700 samples, each checker at its default tolerance tau.\n")
    print("| kind | checker | routes | accepted | accepted below required | rejected with > tau to spare | "
          "accepted, not verified | samples test: accepted below required | seconds |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for kind in kinds:
        for checker in checkers:
            n = args.fcl_routes if checker == "fcl" and args.fcl_routes else args.routes
            if kind in CURVED and args.curved_routes:
                n = args.curved_routes
            c = run(kind, checker, n)
            print(f"| {kind} | {checker} | {c.routes} | {c.accepted} | {c.accepted_below_required} | "
                  f"{c.rejected_with_tolerance_to_spare} | {c.accepted_not_verified} | "
                  f"{c.samples_accepted_below_required} | {c.seconds:.0f} |", flush=True)
            print(f"progress: {kind} {checker} done", file=sys.stderr)


if __name__ == "__main__":
    main()
