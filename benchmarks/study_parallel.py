"""Issue 13's goal for parallel studies: 1,000 paper-budget runs with ``--jobs 2`` finish within
1.5 x (sum of the runs' solver times) / 2 on this machine's kind.

A study of paper/combination-2 (cubic Bezier, analytic checker, population 20, 25 iterations), GA and GWO x
500 seeds each, run into a fresh folder serially and with two worker processes; the runs' own solver times
are summed from runs.csv (``search_seconds + polish_seconds``; ``seconds`` is the whole run's). Prints a
markdown table (kept in docs/performance.md). Not a test.

Run:  python benchmarks/study_parallel.py [--seeds 500]
"""

from __future__ import annotations

import argparse
import csv
import datetime
import os
import platform
import tempfile
import time
from pathlib import Path

import curveplan


def study_file(seeds: int) -> dict:
    return {"scenario": {"name": "paper/combination-2"}, "path": {"family": "bezier", "samples": 700},
            "checker": {"backend": "analytic"}, "objective": {"constraint": "death"},
            "optimizer": {"name": "ga", "population": 20, "iterations": 25},
            "study": {"seeds": seeds, "grid": {"optimizer.name": ["ga", "gwo"]}}}


def measure(seeds: int, jobs: int) -> tuple[float, float, int]:
    """Wall time, the sum of the runs' solver times and the number of runs of one study."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study"
        start = time.perf_counter()
        curveplan.study(study_file(seeds), out, jobs=jobs, report=False)
        wall = time.perf_counter() - start
        with open(out / "runs.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    return wall, sum(float(r["search_seconds"]) + float(r["polish_seconds"]) for r in rows), len(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=500, help="seeds per optimizer (default 500: 1,000 runs)")
    args = parser.parse_args()
    print(f"{datetime.date.today().isoformat()}; {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {os.getloadavg()[0]:.1f} at the start\n")
    print("| mode | runs | wall (s) | sum of solver times (s) | goal: 1.5 x sum / jobs (s) | wall / goal |")
    print("|---|---:|---:|---:|---:|---:|")
    for jobs in (1, 2):
        wall, solver, runs = measure(args.seeds, jobs)
        goal = 1.5 * solver / jobs
        print(f"| {'serial' if jobs == 1 else f'--jobs {jobs}'} | {runs} | {wall:.1f} | {solver:.1f} | {goal:.1f} | "
              f"{wall / goal:.2f} |")


if __name__ == "__main__":
    main()
