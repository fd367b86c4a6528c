"""Speed of the core engine (issue 2): solver time at the paper's budget, the vectorized evaluation against a
plain per-point Python loop, a large population, and a per-route shapely fitness in scipy's
differential_evolution for scale.

Run:  python benchmarks/core.py  (prints a markdown report; docs/performance.md holds its output)
"""

from __future__ import annotations

import math
import platform
import time
import tracemalloc

import numpy as np
import shapely
from scipy.optimize import differential_evolution

import curveplan
from curveplan.run import run_optimizer

CONFIG = {"scenario": {"name": "demo/five-obstacles"},
          "optimizer": [{"name": "ga", "seed": 1}, {"name": "gwo", "seed": 1}]}


def best_of(fn, repeat: int) -> float:
    """The smallest of *repeat* timings of fn(), in seconds (the least disturbed run)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def loop_fitness(problem: curveplan.RouteProblem, params: np.ndarray) -> np.ndarray:
    """The same death-penalty fitness, one route and one point at a time in plain Python (the reference
    that vectorization is measured against)."""
    scenario = problem.scenario
    out = []
    for p in params:
        (x0, y0), (x3, y3) = scenario.start, scenario.goal
        x1, y1, x2, y2 = p
        n = problem.family.samples
        free = True
        length = 0.0
        prev = None
        for j in range(n):
            t = j / (n - 1)
            a, b, c, d = (1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t * t * (1 - t), t**3
            x = a * x0 + b * x1 + c * x2 + d * x3
            y = a * y0 + b * y1 + c * y2 + d * y3
            for ob in scenario.obstacles:
                if _inside(ob, x, y):
                    free = False
            if prev is not None:
                length += math.hypot(x - prev[0], y - prev[1])
            prev = (x, y)
        out.append(1.0 / length if free else 0.0)
    return np.array(out)


def _inside(ob: curveplan.Obstacle, x: float, y: float) -> bool:
    if ob.name == "rectangle":
        return ob.x[0] <= x <= ob.x[1] and ob.y[0] <= y <= ob.y[1]
    if ob.name == "circle":
        return (x - ob.center[0]) ** 2 + (y - ob.center[1]) ** 2 <= ob.radius**2
    inside = False
    v = ob.vertices
    for i in range(len(v)):
        (xa, ya), (xb, yb) = v[i], v[(i + 1) % len(v)]
        if (ya > y) != (yb > y) and x < xa + (y - ya) * (xb - xa) / (yb - ya):
            inside = not inside
    return inside


def main() -> None:
    config = curveplan.load_config(CONFIG)
    problem = curveplan.build_problem(config)
    print("# Core engine benchmark\n")
    print(f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}; "
          "one process, timings are the best of repeated runs.\n")

    print("## Paper budget (population 20, 25 iterations, 700 samples), scene demo/five-obstacles\n")
    print("| optimizer | solver time (ms) | evaluations | best fitness |")
    print("|---|---:|---:|---:|")
    for spec in config.optimizers:
        seconds = best_of(lambda: run_optimizer(problem, spec), 30)
        result, _ = run_optimizer(problem, spec)
        print(f"| {spec.name} | {seconds * 1e3:.2f} | {result.nfev} | {result.fun:.6f} |")

    rng = np.random.default_rng(0)
    print("\n## Vectorized evaluation against a per-point Python loop (same fitness, same run)\n")
    print("| population | vectorized (ms) | Python loop (ms) | speed-up |")
    print("|---:|---:|---:|---:|")
    for P in (20, 200):
        X = rng.uniform(problem.lower, problem.upper, size=(P, problem.n_var))
        vec = problem.evaluate(X).fitness
        ref = loop_fitness(problem, X)
        assert np.array_equal(vec > 0, ref > 0), "the loop reference disagrees on feasibility"
        np.testing.assert_allclose(vec[vec > 0], ref[ref > 0], rtol=1e-5)
        t_vec = best_of(lambda: problem.evaluate(X), 20)
        t_loop = best_of(lambda: loop_fitness(problem, X), 2)
        print(f"| {P} | {t_vec * 1e3:.3f} | {t_loop * 1e3:.1f} | {t_loop / t_vec:.0f}x |")

    print("\n## A large population: 2,000 routes x 700 samples in one evaluation\n")
    X = rng.uniform(problem.lower, problem.upper, size=(2000, problem.n_var))
    problem.evaluate(X)
    t_big = best_of(lambda: problem.evaluate(X), 5)
    tracemalloc.start()
    problem.evaluate(X)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"{t_big * 1e3:.1f} ms per evaluation of 2,000 routes; peak memory allocated during it "
          f"{peak / 2**20:.1f} MiB (tracemalloc).\n")

    print("## For scale: per-route shapely fitness in scipy's differential_evolution, same budget\n")
    geoms = [shapely.Polygon(ob.outline(1e-4)) for ob in problem.scenario.obstacles]
    union = shapely.union_all(geoms)
    shapely.prepare(union)
    t = np.linspace(0, 1, 700)

    def route_fitness(p: np.ndarray) -> float:
        pts = problem.family.points(p, t)[0]
        if shapely.intersects_xy(union, pts[:, 0], pts[:, 1]).any():
            return 0.0
        return -1.0 / float(problem.family.length(p)[0])

    bounds = list(zip(problem.lower, problem.upper))

    def de() -> None:
        differential_evolution(route_fitness, bounds, popsize=5, maxiter=25, tol=0, atol=-1, polish=False,
                               rng=np.random.default_rng(1), init="random")

    t_de = best_of(de, 3)
    ours = min(best_of(lambda: run_optimizer(problem, s), 10) for s in config.optimizers)
    print(f"scipy differential_evolution, population 20, 25 iterations, per-route shapely check: "
          f"{t_de * 1e3:.0f} ms; curveplan's faster optimizer at the same budget: {ours * 1e3:.2f} ms "
          f"({t_de / ours:.0f}x).")


if __name__ == "__main__":
    main()
