"""Issue 12's measurements in 3-D: a paper-budget run, and a study comparing curve families.

1. A run at the paper's budget (population 20, 25 iterations, 700 samples) on demo/city with the analytic
   checker: cubic Bezier, GA and GWO, with the samples test and the continuous test. Each call is one
   ``curveplan.run`` of a one-optimizer config (building the problem, the lower bound and verification
   included; figures excluded), repeated with seeds 0, 1, ...; the table gives the median wall time, the
   median of the runs' solver seconds, and how many of the repeats found a verified route.
2. examples/study-3d.toml (Bezier of degree 3 and 5, B-spline of 4 and 6 free control points x GA and GWO x
   5 seeds on demo/city) run serially into a temporary folder, report included: wall time, and per family
   (over both optimizers) success, verified routes and the median ratio, from runs.csv.

Prints markdown (kept in docs/performance.md, section "3-D"). Not a test.

Run:  python benchmarks/run_3d.py [--repeat 7] [--jobs 1]
"""

from __future__ import annotations

import argparse
import csv
import datetime
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import curveplan

STUDY = Path(__file__).resolve().parent.parent / "examples" / "study-3d.toml"


def config(optimizer: str, test: str, seed: int) -> dict:
    return {"scenario": {"name": "demo/city"}, "path": {"family": "bezier", "samples": 700},
            "checker": {"backend": "analytic", "test": test}, "objective": {"constraint": "death"},
            "optimizer": {"name": optimizer, "population": 20, "iterations": 25, "seed": seed}}


def paper_budget(optimizer: str, test: str, repeat: int) -> tuple[float, float, int]:
    """Median wall time per curveplan.run call, median solver seconds, verified routes out of *repeat*."""
    walls, solver, verified = [], [], 0
    for seed in range(repeat):
        start = time.perf_counter()
        report = curveplan.run(curveplan.load_config(config(optimizer, test, seed)))
        walls.append(time.perf_counter() - start)
        run = report.runs[0]
        solver.append(run.search_seconds + run.polish_seconds)
        verified += bool(run.to_dict()["verified"]) and bool(run.result.success)
    return statistics.median(walls), statistics.median(solver), verified


def family(label: str) -> str:
    return label.split("/")[0]


def study(jobs: int) -> tuple[float, list[dict[str, str]]]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        start = time.perf_counter()
        curveplan.study(STUDY, out, jobs=jobs)
        wall = time.perf_counter() - start
        assert (out / "report.md").exists()
        with open(out / "runs.csv", newline="") as fh:
            return wall, list(csv.DictReader(fh))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="calls per optimizer and test (default 7)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes of the study (default 1)")
    args = parser.parse_args()
    print(f"{datetime.date.today().isoformat()}; {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, curveplan {curveplan.__version__}; load average "
          f"{os.getloadavg()[0]:.1f} at the start\n")
    curveplan.run(curveplan.load_config(config("gwo", "samples", 0)))  # imports and caches warm
    print(f"Paper-budget run on demo/city (cubic Bezier, analytic, death penalty, population 20, 25 iterations, "
          f"700 samples); median of {args.repeat} calls (seeds 0 .. {args.repeat - 1}):\n")
    print("| optimizer | test | wall per curveplan.run (s) | solver (s) | verified routes |")
    print("|---|---|---:|---:|---:|")
    for optimizer in ("ga", "gwo"):
        for test in ("samples", "continuous"):
            wall, solver, verified = paper_budget(optimizer, test, args.repeat)
            print(f"| {optimizer} | {test} | {wall:.3f} | {solver:.3f} | {verified}/{args.repeat} |")
    wall, rows = study(args.jobs)
    print(f"\n{STUDY.name}: {len(rows)} runs, {'serial' if args.jobs == 1 else f'--jobs {args.jobs}'}, report "
          f"included: {wall:.1f} s wall, {sum(float(r['seconds']) for r in rows):.1f} s of solver time.\n")
    print("| family | runs | success | verified | median ratio (successful runs) | median ratio, ga | "
          "median ratio, gwo |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in dict.fromkeys(family(r["label"]) for r in rows):
        runs = [r for r in rows if family(r["label"]) == name]
        ok = [r for r in runs if r["feasible"] == "true" and r["verified"] != "false"]  # studies.success

        def median(items: list[dict[str, str]]) -> str:
            ratios = [float(r["ratio"]) for r in items if r["ratio"]]
            return f"{statistics.median(ratios):.3f}" if ratios else "-"

        by = {o: [r for r in ok if r["optimizer"] == o] for o in ("ga", "gwo")}
        print(f"| {name} | {len(runs)} | {len(ok)}/{len(runs)} | "
              f"{sum(r['verified'] == 'true' for r in runs)}/{len(runs)} | {median(ok)} | {median(by['ga'])} | "
              f"{median(by['gwo'])} |")


if __name__ == "__main__":
    main()
