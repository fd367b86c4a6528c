"""Fixed cost (issue 8): wall time of short commands in a fresh process, and the per-call cost of
``curveplan.run`` and ``curveplan.evaluate`` on a config loaded once.

Goals on this machine: ``curveplan --version`` <= 0.3 s, ``import curveplan`` <= 0.25 s,
``curveplan plugins`` <= 0.6 s; ``curveplan.run(config)`` at the paper's budget (population 20, 25
iterations, 700 samples) <= 10 ms per call, building the problem, verification and the result included.
Also the CPU time of building a plugin manager and of loading a config from its file, which every
``curveplan run`` and every study cell pays.

Run:  python benchmarks/startup.py [--calls-only] [--repeat N]  (prints a markdown report; docs/performance.md
holds its output; --calls-only skips the fresh-process start-up timings)
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import curveplan

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
EXAMPLE = EXAMPLES / "five-obstacles.toml"
#: The per-call table's configs: the five-obstacle scene and the paper's triangle case, each optimizer alone.
PER_CALL = (("five obstacles", EXAMPLE), ("paper triangle", EXAMPLES / "paper-triangle.toml"))


def wall(argv: list[str], repeat: int) -> float:
    """The median wall time of *repeat* runs of *argv* in a fresh process, in seconds (after one warm-up
    run, so the figures are of a warm file cache, as a user's second command is)."""
    subprocess.run(argv, check=True, capture_output=True)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def per_call(fn, repeat: int, clock=time.perf_counter) -> float:
    """The median time of *repeat* calls of fn(), in seconds of *clock* (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        t = clock()
        fn()
        times.append(clock() - t)
    return statistics.median(times)


def run_calls(config: curveplan.Config, repeat: int) -> tuple[float, float]:
    """The median time of ``curveplan.run(config)`` and the median solver time within the same calls, in
    seconds (after one warm-up call)."""
    curveplan.run(config)
    totals, solvers = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        report = curveplan.run(config)
        totals.append(time.perf_counter() - t)
        solvers.append(sum(r.search_seconds + r.polish_seconds for r in report.runs))
    return statistics.median(totals), statistics.median(solvers)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls-only", action="store_true", help="skip the fresh-process start-up timings")
    parser.add_argument("--repeat", type=int, default=30, help="calls per per-call figure (median)")
    args = parser.parse_args()
    script = shutil.which("curveplan", path=os.path.dirname(sys.executable)) or shutil.which("curveplan")
    command = [script] if script else [sys.executable, "-m", "curveplan.cli"]
    print(f"{datetime.date.today().isoformat()}; machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, load average "
          f"{os.getloadavg()[0]:.1f}; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}.\n")
    if not args.calls_only:
        print("### Start-up, median of 15 fresh processes\n")
        print(f"`{' '.join(Path(c).name for c in command)}`.\n")
        print("| command | goal (s) | wall (s) |")
        print("|---|---:|---:|")
        for label, argv, goal in [("curveplan --version", [*command, "--version"], 0.3),
                                  ('python -c "import curveplan"', [sys.executable, "-c", "import curveplan"], 0.25),
                                  ("curveplan plugins", [*command, "plugins"], 0.6)]:
            print(f"| `{label}` | {goal} | {wall(argv, 15):.3f} |")
        print()

    print(f"### Per call, on a config loaded once with load_config (median of {args.repeat} calls)\n")
    print("Goal: `run` at the paper's budget (population 20, 25 iterations, 700 samples) <= 10 ms per call. The "
          "solver time is each run's own `seconds`; the rest is building the problem (once per loaded config), "
          "verifying the best route and making the report.\n")
    print("| call | per call (ms) | of which solver (ms) | the rest (ms) |")
    print("|---|---:|---:|---:|")
    for scene, path in PER_CALL:
        base = curveplan.load_config(path)
        for test in ("samples", "continuous"):
            for optimizer in base.resolved["optimizer"]:
                one = curveplan.load_config({**base.resolved, "checker": {**base.resolved["checker"], "test": test},
                                             "optimizer": [optimizer]})
                total, solver = run_calls(one, args.repeat)
                print(f"| `run`, {optimizer['name']} only, {test} test ({scene}) | "
                      f"{total * 1e3:.2f} | {solver * 1e3:.2f} | {(total - solver) * 1e3:.2f} |")
    two = curveplan.load_config(EXAMPLE)
    total, solver = run_calls(two, args.repeat)
    print(f"| `run`, examples/five-obstacles.toml (ga and gwo, {two.test}) | {total * 1e3:.2f} | "
          f"{solver * 1e3:.2f} | {(total - solver) * 1e3:.2f} |")
    t = per_call(lambda: curveplan.evaluate(two, [[1.3, 1.5, 1.1, 7.5]]), args.repeat)
    print(f"| `evaluate`, one route (problem built once, route verified, lower bound) | {t * 1e3:.2f} | - | - |")
    print()
    print("What every `curveplan run`, every `load_config` of a path or a dict and every study cell pays on top, "
          f"in ms of CPU (median of {args.repeat} calls, after one):\n")
    print("| call | CPU per call (ms) |")
    print("|---|---:|")
    for label, fn in [("`get_plugin_manager()` (built-ins and entry points)", curveplan.get_plugin_manager),
                      ("`load_config(examples/five-obstacles.toml)` (a manager built, the file read and checked)",
                       lambda: curveplan.load_config(EXAMPLE))]:
        print(f"| {label} | {per_call(fn, args.repeat, clock=time.process_time) * 1e3:.2f} |")


if __name__ == "__main__":
    main()
