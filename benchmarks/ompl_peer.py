"""OMPL side by side with curveplan (issues 22 and 24): the time each needs to reach ratio 1.05, 1.01 and 1.005
(length / exact shortest path) with a verified route, and the share of runs whose route is verified.

In one process, per scene and seed:

- OMPL BIT* + ``simplifyMax``, once per time limit of a ladder (0.1, 0.3, 1 and 3 s): the time of a run is
  its planning plus simplification; the time to a ratio is the shortest such run that reaches it, verified;
- OMPL RRTConnect + ``simplifyMax`` and + ``shortcut`` (``reduceVertices``), one run each (RRTConnect stops at
  its first solution; limit 3 s);
- curveplan: a cubic B-spline with 6 free control points, DE with ``init = "shortest-path"`` (and the polish
  that comes with it), population 40, 100 iterations, graded constraint, continuous test: the time at which
  its best feasible route first reaches each ratio, plus the warm start's one-off cost for the scene.

OMPL's motion check is its default discrete one (``--motion-check curveplan`` for the segment test); its
validity tests ask the obstacles' outlines in shapely (``--validity model`` for the problem's collision model,
which costs about ten times as much per query).
The planners' paths are recorded as polyline routes (the degree-1 B-spline, 99 free vertices) and verified by
curveplan's independent test, as every curve is; a path that clips an obstacle counts as not verified.

    python benchmarks/ompl_peer.py [--seeds 5] [--scenes paper,field] [--motion-check ompl] [--ompl-only]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _ompl_peer import (  # noqa: E402
    TARGETS,
    Point,
    curveplan_trace,
    field_scene,
    ompl_ladder,
    problem_for,
    time_to,
    warm_start_seconds,
)

PAPER = ("paper/rectangle", "paper/circle", "paper/triangle", "paper/curve-two-lines", "paper/two-curves",
         "paper/combination-1", "paper/combination-2")
LADDER = (0.1, 0.3, 1.0, 3.0)
CURVE = {"family": "bspline", "control_points": 6}


def _cell(name: str, ends: list[Point], traces: list[list[Point]]) -> str:
    """A table row: the method, the verified share, the median final ratio of the verified runs, and per target
    the median time to it (over the runs that reach it) with how many reach it."""
    verified = [p for p in ends if p.verified]
    ratio = f"{statistics.median(p.ratio for p in verified if p.ratio is not None):.4f}" if verified else "-"
    cells = [name, f"{len(verified)}/{len(ends)}", ratio]
    for target in TARGETS:
        times = [t for t in (time_to(trace, target) for trace in traces) if t is not None]
        cells.append(f"{statistics.median(times):.2f} s ({len(times)}/{len(traces)})" if times else
                     f"- (0/{len(traces)})")
    clipped = [p for p in ends if p.ratio is not None and not p.verified]
    deepest = max((p.inside for p in clipped), default=0.0)
    cells.append(f"{len(clipped)} ({deepest:.3g})" if clipped else "0")
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--scenes", default="paper,field", help="paper, field or scene names, comma-separated")
    parser.add_argument("--motion-check", default="ompl", choices=("ompl", "curveplan"))
    parser.add_argument("--validity", default="shapely", choices=("model", "shapely"),
                        help="what OMPL's validity tests ask (the ompl optimizer's validity option)")
    parser.add_argument("--optimizer", default="de")
    parser.add_argument("--ompl-only", action="store_true", help="leave the curveplan runs out")
    args = parser.parse_args()
    scenes: list[dict] = []
    for part in args.scenes.split(","):
        if part == "paper":
            scenes += [{"name": name} for name in PAPER]
        elif part == "field":
            scenes.append(field_scene(1))
        else:
            scenes.append({"name": part})
    seeds = range(1, args.seeds + 1)
    print(f"OMPL motion check: {args.motion_check}, validity tests: {args.validity}; {args.seeds} seeds; "
          f"BIT* ladder {LADDER} s; curveplan: cubic "
          f"B-spline (6 free control points), {args.optimizer}, shortest-path init + polish, population 40, "
          f"100 iterations\n")
    print("| scene | method | verified | median ratio | to 1.05 | to 1.01 | to 1.005 | not verified (longest inside) |")
    print("|---|---|---|---|---|---|---|---|")
    for scene in scenes:
        began = time.perf_counter()
        polyline = problem_for(scene)
        label = scene["name"]
        rows = []
        ladders = [ompl_ladder(polyline, "BITstar", "max", LADDER, s, args.motion_check, args.validity)
                   for s in seeds]
        rows.append(_cell("BIT* + simplifyMax", [lad[-1] for lad in ladders], ladders))
        for simplify in ("max", "shortcut"):
            runs = [ompl_ladder(polyline, "RRTConnect", simplify, (3.0,), s, args.motion_check, args.validity)
                   for s in seeds]
            rows.append(_cell(f"RRTConnect + {'simplifyMax' if simplify == 'max' else 'reduceVertices'}",
                              [r[-1] for r in runs], runs))
        if not args.ompl_only:
            curve = problem_for(scene, CURVE)
            warm = warm_start_seconds(curve)
            traced = [curveplan_trace(curve, args.optimizer, s, warm=warm) for s in seeds]
            rows.append(_cell(f"curveplan {args.optimizer} (warm start {warm:.1f} s)", [end for _, end in traced],
                              [trace for trace, _ in traced]))
        for row in rows:
            print(f"| {label} |{row[1:]}")
            label = ""
        print(f"({scene['name']}: {time.perf_counter() - began:.0f} s)", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
