"""Benchmark: the warm start's quality among 100 obstacles (issue 22), before and after a change.

docs/warm-start.md's ``quality`` (``benchmarks/warm_start_scale.py quality``) covers its 14 scenes; this covers
the generated fields the issue's goals name too: ``visibility_scale.field(kind, 0, seed=1, count=100)`` of
circles and of pentagons, with the paper's cubic Bezier and with the 6-point B-spline (``@bspline``), 700
samples, shortest-path init, the default checker, test and constraint, GWO and DE on ``--seeds`` seeds at
40 x 100 and at 20 x 25. Per scene and tree (``--code``: ``.`` for this checkout, else a directory holding
``core`` and ``plugins``, e.g. ``git archive COMMIT core plugins | tar -x -C DIR``) one fresh process runs
every optimizer, budget and seed on one problem (the warm start is computed once, as in a study): the share of
runs with a verified route, the median of their ratios (length / lower bound), the best, and the warm start's
CPU seconds (the bound, the classes and ``warm_start.starts``).

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/warm_start_fields.py [--code .,/tmp/before] [--seeds 3]
(the output goes into docs/performance.md, "Issue 22, fifth pass")
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

SCENES = ("gen:circles:100", "gen:pentagons:100", "gen:circles:100@bspline", "gen:pentagons:100@bspline")
BUDGETS = ((40, 100), (20, 25))


def child(scene: str, seeds: int) -> dict[str, Any]:
    """Every optimizer, budget and seed on *scene*'s one problem, in this (fresh) process."""
    from warm_start_scale import _config

    import curveplan
    from curveplan import warm_start

    table = _config(scene)
    table["optimizer"] = [{"name": name, "population": p, "iterations": i, "seed": s, "init": "shortest-path",
                           "label": f"{name}-{p}x{i}-s{s}"}
                          for name in ("gwo", "de") for p, i in BUDGETS for s in range(seeds)]
    config = curveplan.load_config(table)
    problem = curveplan.build_problem(config)
    started = time.process_time()
    bound = problem.lower_bound
    warm_start.starts(problem)
    warm = time.process_time() - started
    report = curveplan.run(config)
    cells: dict[str, list[float | None]] = {}
    for spec, run in zip(config.optimizers, report.runs):
        route = run.verified_route()
        cells.setdefault(spec.label.rsplit("-s", 1)[0], []).append(None if route is None else route["length"] / bound)
    return {"scene": scene, "warm_s": warm, "cells": cells}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--code", default=".", help="trees of code, comma-separated ('.' is this checkout)")
    parser.add_argument("--scenes", default=",".join(SCENES))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--cap", type=float, default=900.0)
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child[0], int(args.child[1]))))
        return
    print(f"Made by `python benchmarks/warm_start_fields.py --code {args.code} --seeds {args.seeds}`: one fresh "
          "process per scene and tree; verified share, median and best ratio to the lower bound; the warm start's "
          "CPU seconds (bound, classes, starts).\n")
    print("| scene | code | warm start CPU s | optimizer | budget | verified | median ratio | best |")
    print("|---|---|---:|---|---|---:|---:|---:|")
    for scene in args.scenes.split(","):
        for code in args.code.split(","):
            env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
            if code != ".":
                env["PYTHONPATH"] = os.pathsep.join([os.path.join(code, "core"), os.path.join(code, "plugins")])
            name = "this tree" if code == "." else os.path.basename(code.rstrip("/"))
            try:
                done = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", scene, str(args.seeds)],
                                      env=env, cwd=HERE, capture_output=True, text=True, timeout=args.cap)
            except subprocess.TimeoutExpired:
                print(f"| {scene} | {name} | > {args.cap:g} s | | | | | |", flush=True)
                continue
            if done.returncode != 0:
                print(done.stderr[-2000:], file=sys.stderr)
                continue
            row = json.loads(done.stdout.strip().splitlines()[-1])
            for label, ratios in row["cells"].items():
                optimizer, budget = label.split("-")
                found = [r for r in ratios if r is not None]
                median = f"{np.median(found):.4f}" if found else "-"
                best = f"{min(found):.4f}" if found else "-"
                print(f"| {scene} | {name} | {row['warm_s']:.2f} | {optimizer} | {budget.replace('x', ' x ')} | "
                      f"{len(found)}/{len(ratios)} | {median} | {best} |", flush=True)


if __name__ == "__main__":
    main()
