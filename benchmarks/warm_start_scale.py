"""Benchmark: the warm start and the lower bound against the search's own time at the paper's budget (issue 22).

``time`` (the default): per scene, in a fresh subprocess (``--child``), what ``init = "shortest-path"`` costs
once per problem, in parts: the lower bound (``problem.lower_bound``), the homotopy classes of the four
margins (``warm_start.start_paths``), then ``warm_start.starts``, split into its fits, wraps and repairs
(timed by wrapping the functions ``starts`` calls; the rest of ``starts`` is its batched evaluations), in
CPU seconds (``time.process_time``: one BLAS thread, so the process's own work, less moved by other
processes than the wall clock); then the search's own CPU seconds (the run's optimizer once more on the
same problem, whose starts are cached) and one run at the paper's budget (GWO, population 20, 25
iterations, seed 0, cubic Bezier or the 6-point B-spline, 700 samples, default checker and test), whether
its route was verified and its ratio; the wall seconds of the warm start + bound and the run's
``search_seconds + polish_seconds`` in brackets. ``--code DIR,...`` runs the children on other
trees' ``core`` and ``plugins`` (``git archive COMMIT core plugins | tar -x -C DIR``: the code before this
change), each scene with each tree in turn, so that the rows of one scene share the machine's load.

The scenes (``--scenes``; ``gen:KIND:N`` a generated field, ``map:FILE:QUERY`` a Moving AI map of
tests/data/maps and one of its queries): the paper's seven, fields of 100 circles and of 100 pentagons
(``visibility_scale.field(kind, 0, seed=1, count=100)``), and a 10,000-vertex field of 2,000 pentagons; each
child has ``--cap`` seconds.

``quality``: the 14 scenes of docs/warm-start.md (``warm_start_goals.cases()``, its graded constraint and
continuous test) with shortest-path init, GWO and DE, ``--seeds`` seeds at population 40 x 100 iterations and
at 20 x 25: the verified share and the median ratio against the reference docs/warm-start.md names
(:data:`REFERENCES`).

``whole``: whole runs (``curveplan.run``, the same config as ``time``'s: GWO 20 x 25, seed 0, cubic Bezier,
700 samples, shortest-path init) on generated fields of ``--counts`` obstacles (pentagons and circles,
``visibility_scale.field(kind, 0, seed=1, count=N)``), each in a fresh subprocess (``--whole-child``) with
``--cap`` seconds: the run's own seconds and their parts (setup: problem, lower bound, warm start; search;
polish; verify), the warm start's paths, whether the route was verified and its ratio, the CPU seconds of
the process, and its memory: the peak RSS (``resource.getrusage``'s ``ru_maxrss``) and the RSS after the
imports, before the run (the difference is what the run added at its peak).

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/warm_start_scale.py time [--code DIR] [--cap 600]
      OPENBLAS_NUM_THREADS=1 python benchmarks/warm_start_scale.py whole [--counts 100,1000,10000] [--cap 1200]
      OPENBLAS_NUM_THREADS=1 python benchmarks/warm_start_scale.py quality [--seeds 5] [--cases a,b]
(the output goes into docs/warm-start.md, "At scale", and docs/performance.md)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

SCENES = ("paper/rectangle", "paper/circle", "paper/triangle", "paper/combination-1", "paper/combination-2",
          "paper/curve-two-lines", "paper/two-curves", "gen:circles:100", "gen:pentagons:100",
          "gen:pentagons:100@bspline", "gen:pentagons:2000")

#: The reference ratio of each case of docs/warm-start.md ("Cases": the best verified ratio of 10x runs and of
#: every 1x run, 2026-12-14), and the largest gap to it that docs/warm-start.md measured (0.19%).
REFERENCES = {"demo/slalom": 1.0082, "paper/rectangle": 1.0016, "paper/circle": 1.0003, "paper/triangle": 1.0052,
              "paper/combination-1": 1.0205, "paper/combination-2": 1.0118, "gen/field-4": 1.0023,
              "gen/gaps-1": 1.0006, "gen/corridor-1": 1.0065, "paper/curve-two-lines": 1.0416,
              "paper/two-curves": 1.0005, "gen/corridor-2": 1.0197, "gen/gaps-2": 1.0079, "gen/field-8": 1.0010}
MEASURED_GAP = 0.0019


def _config(scene: str) -> dict[str, Any]:
    from visibility_scale import field

    scene, _, family = scene.partition("@")
    if scene.startswith("gen:"):
        _, kind, count = scene.split(":")
        table: dict[str, Any] = field(kind, 0, seed=1, count=int(count))
    elif scene.startswith("map:"):  # map:FILE:QUERY, FILE in tests/data/maps
        _, name, query = scene.split(":")
        table = {"map": os.path.join(HERE, os.pardir, "tests", "data", "maps", name), "query": int(query)}
    else:
        table = {"name": scene}
    path = {"family": "bspline", "control_points": 6} if family == "bspline" else {"family": "bezier"}
    return {"scenario": table, "path": {**path, "samples": 700},
            "optimizer": [{"name": "gwo", "population": 20, "iterations": 25, "seed": 0, "init": "shortest-path"}]}


@contextlib.contextmanager
def _timed(module: Any, names: tuple[str, ...], spent: dict[str, float]) -> Iterator[None]:
    """Wrap *module*'s functions *names* (those it has) so that their seconds add up in *spent*."""
    saved = {name: getattr(module, name) for name in names if hasattr(module, name)}

    def timer(name: str, call: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            started = time.process_time()  # CPU seconds (one BLAS thread: the process's own work)
            try:
                return call(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.process_time() - started
                spent[name + " calls"] = spent.get(name + " calls", 0) + 1
        return timed

    for name, call in saved.items():
        setattr(module, name, timer(name, call))
    try:
        yield
    finally:
        for name, call in saved.items():
            setattr(module, name, call)


def child(scene: str) -> dict[str, Any]:
    """One scene in this (fresh) process: the warm start's parts, then one run at 20 x 25."""
    import scipy.optimize  # noqa: F401 (imported before the clock starts: the search needs it too)
    import scipy.sparse.csgraph  # noqa: F401
    import shapely  # noqa: F401

    import curveplan
    from curveplan import warm_start

    config = curveplan.load_config(_config(scene))
    problem = curveplan.build_problem(config)
    out: dict[str, Any] = {"scene": scene, "obstacles": len(config.scenario.obstacles)}
    wall = time.perf_counter()
    started = time.process_time()  # CPU seconds, here and in _timed
    bound = problem.lower_bound
    out["bound_s"] = time.process_time() - started
    started = time.process_time()
    paths = warm_start.start_paths(problem)
    out["classes_s"] = time.process_time() - started
    out["paths"] = len(paths)
    spent: dict[str, float] = {}
    repair = next(name for name in ("_repairs", "_repair", "repair") if hasattr(warm_start, name))
    started = time.process_time()
    with _timed(warm_start, ("fit", "fit_all", "wrap", repair), spent):
        found = warm_start.starts(problem)
    out["starts_s"] = time.process_time() - started
    out["warm_wall_s"] = time.perf_counter() - wall
    out["fits_s"] = spent.get("fit", 0.0) + spent.get("fit_all", 0.0)  # fit_all: the fits together (issue 22)
    out["wraps_s"], out["repairs_s"] = (spent.get(n, 0.0) for n in ("wrap", repair))
    out["wraps"] = int(spent.get("wrap calls", 0))
    ev = problem.evaluate(found)
    out["starts"], out["free_starts"] = len(found), int(ev.feasible.sum())
    out["best_start"] = float(ev.length[ev.feasible].min() / bound) if ev.feasible.any() else None
    out["warm_s"] = out["bound_s"] + out["classes_s"] + out["starts_s"]
    # the search's CPU seconds: the same optimizer once more on this problem, whose starts are cached
    from curveplan.run import run_optimizer

    started = time.process_time()
    run_optimizer(problem, config.optimizers[0])
    out["search_s"] = time.process_time() - started
    run = curveplan.run(config).runs[0]
    route = run.verified_route()
    out["search_wall_s"] = run.search_seconds + run.polish_seconds
    out["ratio"] = None if route is None else route["length"] / bound
    return out


def _rss_mb() -> float:
    """The resident memory of this process now, in MB (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return 0.0


def whole_child(scene: str) -> dict[str, Any]:
    """One whole run of *scene* in this (fresh) process: its time's parts and the process's memory."""
    import resource

    import scipy.optimize  # noqa: F401 (imported before the clock starts, as in ``child``)
    import scipy.sparse.csgraph  # noqa: F401
    import shapely  # noqa: F401

    import curveplan
    from curveplan import warm_start

    table = _config(scene)
    before = _rss_mb()
    cpu = time.process_time()
    started = time.perf_counter()
    report = curveplan.run(table)
    wall = time.perf_counter() - started
    run = report.runs[0]
    result = run.to_dict()
    route = run.verified_route()
    bound = result.get("lower_bound")
    return {"scene": scene, "obstacles": len(table["scenario"].get("obstacles", ())),
            "wall_s": wall, "cpu_s": time.process_time() - cpu,
            **{k: result.get(k) for k in ("seconds", "setup_seconds", "search_seconds", "polish_seconds",
                                          "verify_seconds")},
            "margin_sets": warm_start.homotopy_paths.cache_info().currsize,  # clearances whose classes were found
            "ratio": None if route is None or not bound else route["length"] / bound,
            "rss_before_mb": before,
            "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def whole(cap: float, counts: tuple[int, ...], kinds: tuple[str, ...]) -> None:
    print(f"Made by `python benchmarks/warm_start_scale.py whole --counts {','.join(map(str, counts))} --cap {cap:g}`: "
          "one fresh process per field; GWO 20 x 25, seed 0, cubic Bezier, 700 samples, shortest-path init; "
          "seconds; memory in MB.\n")
    print("| field | obstacles | run seconds | setup | search | polish | verify | process CPU s | clearance sets "
          "| ratio | RSS before | peak RSS | added at peak |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for count in counts:
        for kind in kinds:
            scene = f"gen:{kind}:{count}"
            row = _run_child(scene, cap, None, flag="--whole-child")
            if row is None:
                print(f"| {kind} | {count} | > {cap:g} | | | | | | | | | | |", flush=True)
                continue
            ratio = "-" if row["ratio"] is None else f"{row['ratio']:.4f}"
            parts = " | ".join(f"{row[k]:.2f}" for k in ("seconds", "setup_seconds", "search_seconds",
                                                          "polish_seconds", "verify_seconds", "cpu_s"))
            print(f"| {kind} | {count} | {parts} | {row['margin_sets']} | {ratio} | {row['rss_before_mb']:.0f} | "
                  f"{row['peak_mb']:.0f} | "
                  f"{row['peak_mb'] - row['rss_before_mb']:.0f} |", flush=True)


def _run_child(scene: str, cap: float, code: str | None, flag: str = "--child") -> dict[str, Any] | None:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    if code:
        env["PYTHONPATH"] = os.pathsep.join([os.path.join(code, "core"), os.path.join(code, "plugins")])
    try:
        done = subprocess.run([sys.executable, os.path.abspath(__file__), flag, scene], env=env, cwd=HERE,
                              capture_output=True, text=True, timeout=cap)
    except subprocess.TimeoutExpired:
        return None
    if done.returncode != 0:
        print(done.stderr[-2000:], file=sys.stderr)
        return None
    return json.loads(done.stdout.strip().splitlines()[-1])


def timing(cap: float, codes: list[str | None], scenes: tuple[str, ...]) -> None:
    """Each scene with each tree in turn (the rows of one scene run back to back, under the same load)."""
    print(f"Made by `python benchmarks/warm_start_scale.py time --cap {cap:g}"
          f"{' --code ' + ','.join(c or '.' for c in codes) if codes != [None] else ''}`: one fresh process per "
          "scene and tree; CPU seconds (wall seconds of the warm start + bound and of the run's search in "
          "brackets).\n")
    print("| scene | code | obstacles | lower bound | classes | fits | wraps (count) | repairs | warm start + bound "
          "| search (20 x 25) | warm start / search | ratio | starts (free) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for scene in scenes:
        for code in codes:
            name = os.path.basename(code.rstrip("/")) if code else "this tree"
            row = _run_child(scene, cap, code)
            if row is None:
                print(f"| {scene} | {name} | | | | | | | > {cap:g} | | | | |", flush=True)
                continue
            ratio = "-" if row["ratio"] is None else f"{row['ratio']:.4f}"
            print(f"| {scene} | {name} | {row['obstacles']} | {row['bound_s']:.3f} | {row['classes_s']:.3f} | "
                  f"{row['fits_s']:.3f} | {row['wraps_s']:.3f} ({row.get('wraps', '?')}) | {row['repairs_s']:.3f} | "
                  f"{row['warm_s']:.3f} ({row['warm_wall_s']:.3f}) | "
                  f"{row['search_s']:.3f} ({row['search_wall_s']:.3f}) | "
                  f"{row['warm_s'] / row['search_s']:.1f} | {ratio} | "
                  f"{row['starts']} ({row['free_starts']}) |", flush=True)


def quality(seeds: int, names: str | None, budgets: tuple[tuple[int, int], ...]) -> None:
    import warm_start_goals as goals

    import curveplan

    chosen = [c for c in goals.cases() if c.name in REFERENCES and (not names or c.name in names.split(","))]
    print(f"Made by `python benchmarks/warm_start_scale.py quality --seeds {seeds}`: shortest-path init, seeds "
          f"0 ... {seeds - 1}, {goals.CONSTRAINT} constraint, analytic checker, continuous test, 700 samples.\n")
    print("| case | optimizer | budget | verified | median ratio | reference | gap | within 0.19% |")
    print("|---|---|---|---:|---:|---:|---:|---|")
    for case in chosen:
        for optimizer in ("gwo", "de"):
            for population, iterations in budgets:
                config = case.config([{"name": optimizer, "population": population, "iterations": iterations,
                                       "seed": s, "init": "shortest-path", "label": f"s{s}"} for s in range(seeds)])
                report = curveplan.run(config)
                ratios = [r["length"] / run.to_dict()["lower_bound"]
                          for run in report.runs if (r := run.verified_route()) is not None]
                reference = REFERENCES[case.name]
                median = float(np.median(ratios)) if ratios else None
                gap = None if median is None else median / reference - 1.0
                shown = "-" if median is None else f"{median:.4f}"
                gap_shown = "-" if gap is None else f"{gap:.2%}"
                ok = "yes" if gap is not None and gap <= MEASURED_GAP and len(ratios) == seeds else "no"
                print(f"| {case.name} | {optimizer} | {population} x {iterations} | {len(ratios) / seeds:.0%} | "
                      f"{shown} | {reference:.4f} | {gap_shown} | {ok} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="time", choices=("time", "quality", "whole"))
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--whole-child", help=argparse.SUPPRESS)
    parser.add_argument("--counts", default="100,1000,10000", help="whole: obstacle counts, comma-separated")
    parser.add_argument("--kinds", default="pentagons,circles", help="whole: field kinds, comma-separated")
    parser.add_argument("--cap", type=float, default=600.0)
    parser.add_argument("--code", help="run the children on these trees' core and plugins (comma-separated; "
                        "'.' is this tree), each scene with each in turn")
    parser.add_argument("--scenes", help="comma-separated scenes (default: all of SCENES)")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--cases", help="comma-separated case names (quality)")
    parser.add_argument("--budgets", default="40x100,20x25", help="population x iterations, comma-separated")
    args = parser.parse_args()
    sys.path.insert(0, HERE)
    if args.child:
        print(json.dumps(child(args.child)))
    elif args.whole_child:
        print(json.dumps(whole_child(args.whole_child)))
    elif args.what == "whole":
        whole(args.cap, tuple(int(c) for c in args.counts.split(",")), tuple(args.kinds.split(",")))
    elif args.what == "time":
        codes: list[str | None] = [None if c == "." else c for c in args.code.split(",")] if args.code else [None]
        timing(args.cap, codes, tuple(args.scenes.split(",")) if args.scenes else SCENES)
    else:
        budgets = tuple(tuple(int(v) for v in b.split("x")) for b in args.budgets.split(","))
        quality(args.seeds, args.cases, budgets)  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
