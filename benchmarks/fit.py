"""Benchmark: :func:`curveplan.fit.fit` on the fits the warm start makes (issue 22), time and residual.

``collect`` writes the polylines ``curveplan.warm_start.start_paths(problem)`` gives (what
``warm_start.starts`` fits, the fits themselves not needed for them) on the cases :data:`CASES` to a pickle
(``--cases-file``, /tmp/fit-cases.pkl by default); ``time`` fits each with ``warm_start.FIT_EVALUATIONS``
evaluations, in this process (the code on ``PYTHONPATH``: run it once per tree to compare), and prints per
case the fits' count, their median and total seconds (wall and CPU) and their residual, the root mean square
of the targets' distances to the fitted curve (the targets: the polyline's ``fit.FIT_POINTS`` points at equal
arc-length shares; the distance: to the nearest of 20,001 points of the curve), with ``--save FILE`` the fits
too, and with ``--against FILE`` (another tree's saved fits) the largest change of a decision variable (relative
to its range) and the largest change of residual.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/fit.py collect
      OPENBLAS_NUM_THREADS=1 PYTHONPATH=OLD/core:OLD/plugins python benchmarks/fit.py time --save /tmp/old.pkl
      OPENBLAS_NUM_THREADS=1 python benchmarks/fit.py time --against /tmp/old.pkl
(the output goes into docs/performance.md, "Fits")
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import time
from typing import Any

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

#: The cases: the 14 of docs/warm-start.md (``warm_start_goals.cases()``, with their family and clearance) and
#: a field of 100 circles with the cubic Bezier (``visibility_scale.field("circles", 0, seed=1, count=100)``).
CASES = ("demo/slalom", "paper/rectangle", "paper/circle", "paper/triangle", "paper/combination-1",
         "paper/combination-2", "paper/curve-two-lines", "paper/two-curves", "gen/field-4", "gen/field-8",
         "gen/gaps-1", "gen/gaps-2", "gen/corridor-1", "gen/corridor-2", "gen:circles:100")


def _problem(name: str) -> Any:
    import warm_start_goals as goals
    from visibility_scale import field

    import curveplan

    if name.startswith("gen:"):
        _, kind, count = name.split(":")
        config = curveplan.load_config({"scenario": field(kind, 0, seed=1, count=int(count)),
                                        "path": {"family": "bezier", "samples": 700},
                                        "optimizer": [{"name": "gwo"}]})
    else:
        case = next(c for c in goals.cases() if c.name == name)
        config = case.config([{"name": "gwo"}])
    return curveplan.build_problem(config)


def collect(path: str) -> None:
    from curveplan import warm_start

    out = {}
    for name in CASES:
        problem = _problem(name)
        out[name] = [np.asarray(p.polyline, dtype=float) for p in warm_start.start_paths(problem)]
        print(f"{name}: {len(out[name])} polylines", file=sys.stderr, flush=True)
    with open(path, "wb") as f:
        pickle.dump(out, f)


def residual(family: Any, x: np.ndarray, polyline: np.ndarray) -> float:
    """The root mean square of the fit's targets' distances to the curve of *x* (to the nearest of 20,001
    of its points)."""
    from scipy.spatial import cKDTree

    from curveplan.fit import FIT_POINTS, arc_length_points

    target = arc_length_points(polyline, np.linspace(0.0, 1.0, FIT_POINTS), family.scenario.dim)
    curve = family.points(x[None], np.linspace(0.0, 1.0, 20001))[0]
    return float(np.sqrt(np.mean(cKDTree(curve).query(target)[0] ** 2)))


def timing(path: str, save: str | None, against: str | None, together: bool = False) -> None:
    import scipy.optimize  # noqa: F401 (imported before the clock starts: the warm start imports both anyway)
    import scipy.spatial  # noqa: F401

    from curveplan import fit as fitting
    from curveplan.warm_start import FIT_EVALUATIONS

    with open(path, "rb") as f:
        cases = pickle.load(f)
    before = None
    if against:
        with open(against, "rb") as f:
            before = pickle.load(f)
    print("| case | fits | median s | total s (CPU) | median residual | largest residual |"
          + (" largest change of x / range | largest residual change |" if before else ""))
    print("|---|---:|---:|---:|---:|---:|" + ("---:|---:|" if before else ""))
    saved = {}
    for name, lines in cases.items():
        family = _problem(name).family
        seconds, fits, residuals = [], [], []
        cpu = time.process_time()
        if together:  # one fit_all of the case's polylines, as the warm start fits them (a median of the mean)
            started = time.perf_counter()
            fits = list(fitting.fit_all(family, lines, FIT_EVALUATIONS))
            seconds = [(time.perf_counter() - started) / len(lines)] * len(lines)
        for line in [] if together else lines:
            started = time.perf_counter()
            fits.append(fitting.fit(family, line, FIT_EVALUATIONS))
            seconds.append(time.perf_counter() - started)
        cpu = time.process_time() - cpu
        residuals = [residual(family, x, line) for x, line in zip(fits, lines)]
        saved[name] = {"x": fits, "residual": residuals}
        row = (f"| {name} | {len(lines)} | {np.median(seconds):.3f} | {sum(seconds):.2f} ({cpu:.2f}) | "
               f"{np.median(residuals):.4f} | {max(residuals):.4f} |")
        if before:
            span = family.upper - family.lower
            change = max(float(np.max(np.abs(a - b) / span)) for a, b in zip(fits, before[name]["x"]))
            worse = max(r - b for r, b in zip(residuals, before[name]["residual"]))
            row += f" {change:.2e} | {worse:+.2e} |"
        print(row, flush=True)
    if save:
        with open(save, "wb") as f:
            pickle.dump(saved, f)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("collect", "time"))
    parser.add_argument("--cases-file", default="/tmp/fit-cases.pkl")
    parser.add_argument("--save", help="write the fits and residuals to this pickle (time)")
    parser.add_argument("--against", help="compare with the fits another tree saved (time)")
    parser.add_argument("--together", action="store_true",
                        help="time: each case's polylines in one fit.fit_all (median s: the mean of one)")
    args = parser.parse_args()
    sys.path.insert(0, HERE)
    if args.what == "collect":
        collect(args.cases_file)
    else:
        timing(args.cases_file, args.save, args.against, args.together)


if __name__ == "__main__":
    main()
