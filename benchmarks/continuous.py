"""Benchmark: evaluation cost of the continuous test against the samples test, per checker.

One evaluation of a population (``RouteProblem.evaluate``, the objective an optimizer calls) with
``test = "continuous"`` and with ``test = "samples"``: at the paper's settings (20 routes, 700 samples,
demo/five-obstacles: five obstacles of mixed kinds) and at 1, 10, 100 and 1,000 obstacles (the random mix of
benchmarks/checkers.py in a 10 x 10 box). The goal: continuous at most 2x samples at the paper's settings.

Random routes (uniform control points in [0, 10]^4) cross obstacles and the bounds at random; the populations
an optimizer evaluates graze them. So at the paper's settings the script also times the populations that GA
and GWO runs at the paper's budget (population 20, 25 iterations, seeds 0-2) evaluate, every fourth one:
the sum over them of the best of the repeats, per test.

Run:  python benchmarks/continuous.py [--repeat 5]   (the output goes into docs/performance.md)
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

import curveplan

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from checkers import mix  # noqa: E402  (the obstacle mix of the checker benchmark)

CHECKERS = ("analytic", "shapely", "fcl")


def seconds(problem: curveplan.RouteProblem, X: np.ndarray, repeat: int) -> float:
    """The best of *repeat* timings of one evaluation of X."""
    problem.evaluate(X)  # warm caches
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        problem.evaluate(X)
        best = min(best, time.perf_counter() - start)
    return best


def pair(scenario: dict, checker: str, X: np.ndarray, repeat: int) -> tuple[float, float]:
    """Seconds per evaluation of X with the samples test and with the continuous test."""
    out = []
    for test in ("samples", "continuous"):
        problem = curveplan.build_problem({"scenario": scenario, "checker": {"backend": checker, "test": test},
                                           "optimizer": {"name": "ga"}})
        out.append(seconds(problem, X, repeat))
    return out[0], out[1]


def run_populations() -> list[np.ndarray]:
    """Every fourth population that GA and GWO runs at the paper's budget on demo/five-obstacles evaluate
    (seeds 0-2, the continuous test), recorded through ``RouteProblem.objective``."""
    populations: list[np.ndarray] = []
    objective = curveplan.RouteProblem.objective

    def recording(self: curveplan.RouteProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        populations.append(np.array(X))
        return objective(self, X)

    curveplan.RouteProblem.objective = recording  # type: ignore[method-assign]
    try:
        for name in ("ga", "gwo"):
            for seed in range(3):
                curveplan.run({"scenario": {"name": "demo/five-obstacles"}, "optimizer": {"name": name, "seed": seed}})
    finally:
        curveplan.RouteProblem.objective = objective  # type: ignore[method-assign]
    return populations[::4]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"Made by `python benchmarks/continuous.py --repeat {args.repeat}` (curveplan {curveplan.__version__}); "
          "seconds per evaluation of a population, best of the repeats; ratio = continuous / samples.\n")
    print("| scene | checker | routes | samples (s) | continuous (s) | ratio |")
    print("|---|---|---:|---:|---:|---:|")
    paper = {"name": "demo/five-obstacles"}
    X = rng.uniform([0, 0, 0, 0], [10, 10, 10, 10], (20, 4))
    for checker in CHECKERS:
        s, c = pair(paper, checker, X, args.repeat)
        print(f"| demo/five-obstacles (paper settings) | {checker} | 20 | {s:.4f} | {c:.4f} | {c / s:.1f} |",
              flush=True)
    populations = run_populations()
    for checker in CHECKERS:
        times = np.array([pair(paper, checker, X, args.repeat) for X in populations]).sum(axis=0)
        print(f"| demo/five-obstacles, {len(populations)} populations of GA and GWO runs | {checker} | 20 | "
              f"{times[0] / len(populations):.4f} | {times[1] / len(populations):.4f} | {times[1] / times[0]:.1f} |",
              flush=True)
    for m in (1, 10, 100, 1000):
        scenario = {"bounds": [-1, 11, -1, 11], "start": [0, 0], "goal": [10, 10], "obstacles": mix(m, rng)}
        for checker in CHECKERS:
            repeat = args.repeat if m < 1000 else 1
            s, c = pair(scenario, checker, X, repeat)
            print(f"| {m} obstacles | {checker} | 20 | {s:.4f} | {c:.4f} | {c / s:.1f} |", flush=True)


if __name__ == "__main__":
    main()
