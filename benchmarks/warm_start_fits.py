"""The warm start's curve fits (``curveplan.fit.fit``): their time and quality per case.

For every case of ``warm_start_goals.py`` (its quick subset by default, the slow ones with ``--cases``) and
demo/circles with the 6-point B-spline (the scene where 16 fits through least_squares took 11 s): the
shortest polylines the warm start fits (``curveplan.warm_start.start_paths``; computed first and not timed),
then the fits, timed, and the whole warm start (``curveplan.warm_start.starts``: fits, wraps, repairs), timed.
Quality: the fits' length over their polyline's (median and largest), their share that is collision-free
(the continuous test), and the largest distance of a target (the polyline at 101 equal shares of its length)
from the fitted curve at its parameter, over the extent (median).

    OPENBLAS_NUM_THREADS=1 python benchmarks/warm_start_fits.py [--cases NAMES] [--repeat N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import cKDTree
from warm_start_goals import _PROBE, Case, _select

import curveplan
import curveplan.fit
import curveplan.warm_start

EXTRA = (Case("demo/circles", {"name": "demo/circles"}, {"family": "bspline", "control_points": 6}),)


def _gap(family: curveplan.PathFamily, x: np.ndarray, polyline: np.ndarray) -> float:
    """The largest distance from a point of *polyline* (at 1,001 shares of its length) to the fitted curve
    (at 20,001 parameters), over the extent."""
    targets = curveplan.fit.arc_length_points(polyline, np.linspace(0.0, 1.0, 1001), family.scenario.dim)
    curve = family.points(x, np.linspace(0.0, 1.0, 20001))[0]
    return float(cKDTree(curve).query(targets)[0].max()) / family.scenario.extent


def measure(case: Case, repeat: int) -> dict[str, float]:
    problem = curveplan.build_problem(case.config([_PROBE]))
    paths = curveplan.warm_start.start_paths(problem)
    lines = [p.polyline for p in paths]
    best = np.inf
    for _ in range(repeat):
        started = time.perf_counter()
        fits = np.array([curveplan.fit.fit(problem.family, line) for line in lines])
        best = min(best, time.perf_counter() - started)
    started = time.perf_counter()
    curveplan.warm_start.starts(problem)
    whole = time.perf_counter() - started
    ev = problem.evaluate(fits)
    ratio = ev.length / np.array([p.length for p in paths])
    gaps = [_gap(problem.family, x, line) for x, line in zip(fits, lines)]
    return {"fits": len(fits), "fit_seconds": best, "starts_seconds": whole, "ratio_median": float(np.median(ratio)),
            "ratio_max": float(ratio.max()), "free": float(ev.feasible.mean()), "gap_median": float(np.median(gaps))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", help="as warm_start_goals.py --cases, or demo/circles (default: its quick subset "
                        "and demo/circles)")
    parser.add_argument("--repeat", type=int, default=1, help="time the fits this many times, keep the best (1)")
    args = parser.parse_args()
    wanted = None if args.cases is None else [w.strip() for w in args.cases.split(",")]
    extra = [c for c in EXTRA if wanted is None or c.name in wanted]
    rest = None if wanted is None else ",".join(w for w in wanted if w not in {c.name for c in EXTRA})
    chosen = [*(_select(rest) if rest is None or rest else []), *extra]
    print("| case | family | fits | fit s | warm start s | length / polyline (median, max) | collision-free | "
          "target gap / extent (median) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for case in chosen:
        r = measure(case, args.repeat)
        print(f"| {case.name} | {case.family} | {r['fits']:.0f} | {r['fit_seconds']:.2f} | {r['starts_seconds']:.2f} | "
              f"{r['ratio_median']:.4f}, {r['ratio_max']:.4f} | {r['free']:.0%} | {r['gap_median']:.2e} |", flush=True)


if __name__ == "__main__":
    main()
