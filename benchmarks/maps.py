"""Map files at scale (issue 22): what reading a map costs, how many obstacles it becomes, and the peak memory
of a run among them. Output: docs/maps.md.

    python benchmarks/maps.py [--part merge|memory|bound] [more .map files ...]

Part 1 reads each map (the shipped ones in tests/data/maps, plus any .map given, e.g. bench-mr's
Boston_1_1024.map) and merges its blocked cells two ways: shapely.union_all of every cell's box, and of the
run-length rectangles curveplan.maps.grid_obstacles builds (what it ships). Part 2 runs, in a fresh process per
case, a map's problem at the paper's budget (20 x 25 evaluations of a cubic Bezier, 700 samples, the
continuous test) with each 2-D checker, then verifies one route (as a run verifies its best), and reports the
process's peak resident memory (ru_maxrss). The lower bound (curveplan.shortest_path, branch visgraph's) is
left out of part 2: it is timed on its own in part 3. The 10,000-component case is a made-up grid (a 400 x 400
map with 9% of its cells blocked at random, seed 0), the only one here with that many components.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "maps"


def _cells(path: Path) -> np.ndarray:
    rows = path.read_text().splitlines()[4:]
    return np.array([[c in "@OTW" for c in row] for row in rows if row])


def merge_costs(paths: list[Path]) -> None:
    import shapely

    from curveplan.maps import grid_obstacles

    print("| map | cells | blocked | rectangles | components | vertices | holes | union of cells (s) | "
          "grid_obstacles (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in paths:
        blocked = _cells(path)
        rows, cols = np.nonzero(blocked)
        start = time.perf_counter()
        shapely.union_all(shapely.box(cols, -rows - 1, cols + 1, -rows))
        by_cells = time.perf_counter() - start
        start = time.perf_counter()
        polygons = grid_obstacles(blocked)
        by_runs = time.perf_counter() - start
        padded = np.zeros((blocked.shape[0], blocked.shape[1] + 2), dtype=np.int8)
        padded[:, 1:-1] = blocked
        runs = int((np.diff(padded, axis=1) == 1).sum())
        vertices = sum(len(p.vertices) + sum(len(h) for h in p.holes) for p in polygons)
        print(f"| {path.name} | {blocked.size} | {int(blocked.sum())} | <= {runs} | {len(polygons)} | {vertices} | "
              f"{sum(len(p.holes) for p in polygons)} | {by_cells:.3f} | {by_runs:.3f} |")


def _random_map(path: Path) -> None:
    rng = np.random.default_rng(0)
    blocked = rng.random((400, 400)) < 0.09
    blocked[0, 0] = blocked[-1, -1] = False  # the start's and the goal's cells
    rows = ["".join("@" if b else "." for b in row) for row in blocked]
    path.write_text("type octile\nheight 400\nwidth 400\nmap\n" + "\n".join(rows) + "\n")


def _case(map_file: str, checker: str, start: list[float], goal: list[float]) -> dict[str, float]:
    """One run in this process: build, 25 batches of 20 routes, verify the last; peak memory."""
    import curveplan

    t0 = time.perf_counter()
    config = curveplan.load_config({
        "scenario": {"map": map_file, "start": start, "goal": goal},
        "path": {"family": "bezier", "samples": 700},
        "checker": {"backend": checker, "test": "continuous"},
        "optimizer": {"name": "gwo", "population": 20, "iterations": 25, "seed": 0}})
    problem = curveplan.build_problem(config)
    built = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    lo, hi = problem.lower, problem.upper
    t0 = time.perf_counter()
    for _ in range(25):
        X = lo + (hi - lo) * rng.random((20, len(lo)))
        problem.evaluate(X)
    evaluated = time.perf_counter() - t0
    t0 = time.perf_counter()
    problem.verify(X[:1])
    verified = time.perf_counter() - t0
    return {"obstacles": len(config.scenario.obstacles), "build_s": built, "evaluate_s": evaluated,
            "verify_s": verified, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_memory(cases: list[tuple[str, list[float], list[float]]]) -> None:
    print("\n| map | obstacles | checker | build (s) | 500 routes (s) | verify 1 (s) | peak memory (MB) |")
    print("|---|---|---|---|---|---|---|")
    for map_file, start, goal in cases:
        for checker in ("analytic", "shapely", "fcl"):
            code = (f"import json, sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); import maps; "
                    f"print(json.dumps(maps._case({map_file!r}, {checker!r}, {start!r}, {goal!r})))")
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"| {Path(map_file).name} | {r['obstacles']} | {checker} | {r['build_s']:.2f} | "
                  f"{r['evaluate_s']:.2f} | {r['verify_s']:.2f} | {r['peak_mb']:.0f} |", flush=True)


def lower_bounds(cases: list[tuple[str, int]]) -> None:
    import curveplan
    from curveplan.maps import read_map

    plugins = curveplan.get_plugin_manager(autoload=False)
    print("\n| map | query | .scen optimum | lower bound | straight line | time (s) |")
    print("|---|---|---|---|---|---|")
    for map_file, query in cases:
        scenario = curveplan.Scenario.from_table({"map": map_file, "query": query}, plugins.obstacle_kinds,
                                                 map_readers=plugins.map_readers)
        _, data = read_map(plugins.map_readers, map_file, "map")
        t0 = time.perf_counter()
        bound = curveplan.shortest_path(scenario).length
        took = time.perf_counter() - t0
        straight = float(np.hypot(*np.subtract(scenario.goal, scenario.start)))
        print(f"| {Path(map_file).name} | {query} | {data.queries[query].length:.3f} | {bound:.3f} | "
              f"{straight:.3f} | {took:.1f} |", flush=True)


def main() -> None:
    args = sys.argv[1:]
    part = args[args.index("--part") + 1] if "--part" in args else "all"
    extra = [Path(p) for p in args if p.endswith(".map")]
    random_map = Path("/tmp/curveplan-random-400.map")
    _random_map(random_map)
    if part in ("all", "merge"):
        merge_costs([DATA / "Berlin_0_256.map", DATA / "Denver_1_256.map", *extra, random_map])
    if part in ("all", "memory"):
        run_memory([(str(DATA / "Denver_1_256.map"), [235.5, 231.5], [100.5, 26.5]),
                    (str(DATA / "Berlin_0_256.map"), [102.5, 71.5], [112.5, 40.5]),
                    (str(DATA / "intel-lab.yaml"), [10.05, 46.55], [45.05, 10.05]),
                    (str(random_map), [0.5, 399.5], [399.5, 0.5])])
    if part in ("all", "bound"):
        lower_bounds([(str(DATA / "Denver_1_256.map"), 650), (str(DATA / "Berlin_0_256.map"), 320)])


if __name__ == "__main__":
    main()
