"""Real maps and generated fields: curveplan at the paper's budget beside OMPL's BIT* + simplifyMax (issue 22).

Per scene, in one process (a fresh subprocess per scene, so that no scene inherits another's caches):

- **curveplan** as ``curveplan run`` runs it at the paper's budget: cubic Bezier (``--path``), 700 samples,
  GWO (``--optimizer``), population 20, 25 iterations, ``init = "shortest-path"`` (the warm start, with its
  polish), the default checker and test (analytic, continuous) and the default verification. Its phases are
  timed apart: ``load`` (the config and the map file), ``bound`` (the lower bound,
  ``curveplan.shortest_path``), ``warm`` (the warm start's homotopy classes and fits, ``warm_start.starts``),
  then ``curveplan.run_one`` (search, polish, verify, and the rest of its setup). The problem is built once per
  scene and serves every seed; each seed's *whole-run time* is what a fresh ``curveplan run`` of it pays: the
  scene's load + bound + warm start plus that seed's run. The time to a ratio: the evaluation at which the
  best feasible route (under the continuous test, a verified one) first reaches it, timed by the iteration
  callback (to the end of the iteration that made it), plus the setup.
- **OMPL BIT\\* + simplifyMax** (``benchmarks/_ompl_peer.py``'s :func:`ompl_ladder`), once per time limit of a
  ladder (``--ladder``, default 0.1, 0.3, 1 and 3 s): a run's time is its planning plus its simplification, the
  time to a ratio the shortest run that reaches it with a verified path; "verified" and the ratio are the
  longest run's. Its motions are checked by curveplan's segment test (``--motion-check curveplan``, the default
  here: with OMPL's own discrete check most paths clip the maps' thin walls, measured 4.8 cells inside on
  Denver, and a clipped path reaches no ratio) and its validity questions go to shapely; its paths are verified
  by curveplan's independent test as polylines.

The ratio is length / lower bound, the same bound for both (the exact shortest path at clearance 0). Times are
wall times (what ``seconds`` and OMPL's time limits count), with the process's CPU time beside them: on a shared
machine the wall time of either side stretches with the load, its CPU time much less.

Scenes: ``--maps`` (Moving AI ``.map`` files with their ``.scen`` queries; default Berlin_0_256 and
Denver_1_256 from tests/data/maps), ``--queries N`` of each, spread evenly over the ``.scen`` file (its
queries are sorted from short to long), or ``--query-list 0,650``; generated fields (``--fields 100,1000,10000``,
``--field-seeds``): ``benchmarks/visibility_scale.py``'s fields of regular pentagons on a jittered grid
(``field("pentagons", 0, seed, count=N)``, the same as benchmarks/shortest_path.py's). Seeds: ``--seeds``
(default 2) for both methods. A scene whose child passes ``--cap`` seconds is stopped; if it had not reached
the OMPL runs, they run alone in a second child and the curveplan row says "over the cap".

Output: the tables in Markdown on stdout, one JSON line per run in ``--raw`` (default
docs/real-maps-runs.jsonl; ``--append`` to add to it); ``--tables-from FILE`` prints the tables of saved runs.

    OPENBLAS_NUM_THREADS=1 python benchmarks/real_maps.py --cap 1200 > real-maps.md     # maps and fields
    OPENBLAS_NUM_THREADS=1 python benchmarks/real_maps.py --maps "" --fields 100 --path bspline:8 \
        --raw docs/real-maps-runs-bspline.jsonl                                         # another family
    python benchmarks/real_maps.py --tables-from docs/real-maps-runs*.jsonl           # saved runs' tables

(docs/real-maps.md has the results and the goals.)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _ompl_peer import TARGETS, ompl_ladder, problem_for, time_to  # noqa: E402
from ompl_peer import LADDER  # noqa: E402 - BIT*'s ladder of time limits, as benchmarks/ompl_peer.py runs it

HERE = os.path.dirname(os.path.abspath(__file__))
MAPS = os.path.join(HERE, os.pardir, "tests", "data", "maps")
DEFAULT_MAPS = ("Berlin_0_256.map", "Denver_1_256.map")
BIT = "BIT* + simplifyMax"


def scenario_of(scene: dict[str, Any]) -> dict[str, Any]:
    """The ``[scenario]`` table of a scene spec: ``{"map": FILE, "query": N}`` or ``{"field": N, "seed": S}``."""
    if "map" in scene:
        return {"map": scene["map"], "query": scene["query"],
                "name": f"{os.path.splitext(os.path.basename(scene['map']))[0]}/query-{scene['query']}"}
    from visibility_scale import field  # the sibling benchmark's generator (benchmarks/shortest_path.py's fields)
    return {**field("pentagons", 0, seed=scene["seed"], count=scene["field"]),
            "name": f"field-{scene['field']}/seed-{scene['seed']}"}


def _vertices(problem: Any) -> int:
    """The obstacles' vertices (outlines and holes at the lower bound's tolerance)."""
    tolerance = 1e-4 * problem.scenario.extent
    return sum(len(ob.outline(tolerance)) + sum(len(r) for r in ob.interiors(tolerance))
               for ob in problem.scenario.obstacles)


def _emit(row: dict[str, Any]) -> None:
    print(json.dumps(row), flush=True)


def path_table(path: str) -> dict[str, Any]:
    """The ``[path]`` table of ``--path``: ``bezier`` (the paper's cubic), ``bezier:DEGREE`` or ``bspline:N``
    (a cubic B-spline with N free control points); 700 samples."""
    family, _, size = path.partition(":")
    if family == "bezier":
        return {"family": "bezier", "samples": 700, **({"degree": int(size)} if size else {})}
    return {"family": "bspline", "samples": 700, "control_points": int(size or 6)}


def curveplan_runs(scene: dict[str, Any], seeds: list[int], optimizer: str, path: str = "bezier") -> None:
    """The curveplan rows of one scene (see the module docstring), one JSON line per seed on stdout."""
    import curveplan
    from curveplan import warm_start
    from curveplan.run import problem_for as cached_problem
    from curveplan.run import run_one

    table = scenario_of(scene)

    def config(seed: int) -> Any:
        return curveplan.load_config({"scenario": table, "path": path_table(path),
                                      "optimizer": {"name": optimizer, "population": 20, "iterations": 25,
                                                    "seed": seed, "init": "shortest-path"}})

    began, cpu = time.perf_counter(), time.process_time()
    first = config(seeds[0])
    problem = cached_problem(first)
    load = time.perf_counter() - began
    began = time.perf_counter()
    bound = problem.lower_bound
    bound_seconds = time.perf_counter() - began
    began = time.perf_counter()
    warm_start.starts(problem)
    warm = time.perf_counter() - began
    setup, setup_cpu = load + bound_seconds + warm, time.process_time() - cpu
    for seed in seeds:
        stamps: list[tuple[float, int]] = []
        cfg = config(seed)
        began, cpu = time.perf_counter(), time.process_time()
        run = run_one(cfg, callback=lambda res: stamps.append((time.perf_counter() - began, res.nfev)))
        run_cpu = time.process_time() - cpu
        ended = run.seconds - run.verify_seconds  # the search and the polish are done
        row = run.to_dict()

        def at(evaluations: int) -> float:
            return next((t for t, n in stamps if n >= evaluations), ended)

        reached = {str(t): next((setup + at(e) for e, _, r, *_ in run.evaluation_history if r is not None and r <= t),
                                None) for t in TARGETS}
        _emit({"scene": table["name"], "method": f"curveplan {optimizer} {path}", "seed": seed,
               "obstacles": len(problem.scenario.obstacles), "vertices": _vertices(problem),
               "lower_bound": bound, "verified": bool(row["verified"]), "ratio": row["ratio"],
               "length": row["length"], "seconds": setup + run.seconds, "load_seconds": load,
               "bound_seconds": bound_seconds, "warm_seconds": warm, "run_seconds": run.seconds,
               "run_setup_seconds": run.setup_seconds, "search_seconds": run.search_seconds,
               "polish_seconds": run.polish_seconds, "verify_seconds": run.verify_seconds,
               "evaluations": row["evaluations"], "time_to": reached,
               "cpu_seconds": setup_cpu + run_cpu, "setup_cpu_seconds": setup_cpu})


def ompl_runs(scene: dict[str, Any], seeds: list[int], ladder: tuple[float, ...], motion_check: str) -> None:
    """The BIT* + simplifyMax rows of one scene, one JSON line per seed on stdout."""
    table = scenario_of(scene)
    began = time.perf_counter()
    problem = problem_for(table)
    bound = problem.lower_bound  # the same bound (clearance 0) as curveplan's; cached when curveplan ran first
    setup = time.perf_counter() - began
    for seed in seeds:
        points, cpu = [], []
        for limit in ladder:  # one call per limit, for its processor time (the verification of its path included)
            began = time.process_time()
            points += ompl_ladder(problem, "BITstar", "max", (limit,), seed, motion_check, "shapely")
            cpu.append(time.process_time() - began)
        last = points[-1]
        _emit({"scene": table["name"], "method": BIT, "seed": seed, "obstacles": len(problem.scenario.obstacles),
               "lower_bound": bound, "verified": last.verified, "ratio": last.ratio, "seconds": last.seconds,
               "setup_seconds": setup, "motion_check": motion_check,
               "ladder": [{"limit": limit, "seconds": p.seconds, "ratio": p.ratio, "verified": p.verified,
                           "inside": p.inside, "cpu_seconds": c}
                          for limit, p, c in zip(ladder, points, cpu, strict=True)],
               "cpu_seconds": cpu[-1],
               "time_to": {str(t): _ladder_time(points, t) for t in TARGETS}})


def _ladder_time(points: list[Any], target: float) -> float | None:
    """The shortest run of a ladder that reaches *target* with a verified path (the runs are independent, so
    not the first one of the list)."""
    times = [time_to([p], target) for p in points]
    return min((t for t in times if t is not None), default=None)


def child(spec: dict[str, Any]) -> None:
    """One scene, both methods (or one: ``spec["side"]``), in this process."""
    if spec.get("side") in (None, "curveplan"):
        curveplan_runs(spec["scene"], spec["seeds"], spec["optimizer"], spec.get("path", "bezier"))
    if spec.get("side") in (None, "ompl"):
        ompl_runs(spec["scene"], spec["seeds"], tuple(spec["ladder"]), spec["motion_check"])


def _run_child(spec: dict[str, Any], cap: float) -> tuple[list[dict[str, Any]], bool]:
    """The rows a child printed, and whether it finished within *cap* seconds."""
    proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--child", json.dumps(spec)],
                            stdout=subprocess.PIPE, text=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    try:
        out, _ = proc.communicate(timeout=cap)
        finished = proc.returncode == 0
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        finished = False
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")], finished


def scenes(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The scene specs the arguments name."""
    out: list[dict[str, Any]] = []
    for name in filter(None, args.maps.split(",")):
        file = os.path.abspath(name if os.path.exists(name) else os.path.join(MAPS, name))
        if args.query_list:
            picked = [int(q) for q in args.query_list.split(",")]
        else:
            count = _query_count(file)
            picked = [int((i + 0.5) * count / args.queries) for i in range(args.queries)]
        out += [{"map": file, "query": q} for q in picked]
    for count in filter(None, args.fields.split(",")):
        out += [{"field": int(count), "seed": s} for s in range(1, args.field_seeds + 1)]
    return out


def _query_count(file: str) -> int:
    """How many queries a Moving AI map's ``.scen`` file (the map's name + ``.scen``) has: its lines after the
    ``version`` line."""
    with open(file + ".scen") as scen:
        return sum(1 for line in scen if line.strip() and not line.startswith("version"))


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def _s(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def group_of(scene: str) -> str:
    """A map's name or a field's size: what the goal table aggregates over."""
    return scene.split("/")[0]


def tables(rows: list[dict[str, Any]], ladder_top: float) -> str:
    """The per-scene table, the per-group table and the goal table of *rows*."""
    lines = ["| scene | obstacles (vertices) | method | verified | median ratio | median whole run s (CPU s) | "
             "phases s (load / bound / warm / search+polish / verify) | to 1.05 | to 1.01 | to 1.005 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    by_scene: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        by_scene.setdefault(row["scene"], []).append(row)
    for scene, runs in by_scene.items():
        label = scene
        for method in sorted({r["method"] for r in runs}, key=lambda m: m == BIT):
            mine = [r for r in runs if r["method"] == method]
            lines.append(_scene_row(label, mine))
            label = ""
    lines += ["", "| map or field | queries | method | verified | median ratio | median whole run s (CPU s) | "
              "to 1.05 | to 1.01 | to 1.005 | BIT* s to curveplan's ratio | factor (wall) | factor (CPU) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(group_of(row["scene"]), []).append(row)
    for group, runs in groups.items():
        bit = [r for r in runs if r["method"] == BIT]
        label = group
        for method in sorted({r["method"] for r in runs}, key=lambda m: m == BIT):
            mine = [r for r in runs if r["method"] == method]
            cells = [label, str(len({r["scene"] for r in mine})), method, *_summary(mine)]
            cells += list(_versus(mine, bit, ladder_top)) if method != BIT else ["", "", ""]
            lines.append("| " + " | ".join(cells) + " |")
            label = ""
    return "\n".join(lines)


def _summary(runs: list[dict[str, Any]]) -> list[str]:
    """verified k/n, median ratio of the verified, median whole time, median time to each target (k/n)."""
    verified = [r for r in runs if r["verified"] and r["ratio"] is not None]
    cells = [f"{len(verified)}/{len(runs)}", _s(_median([r["ratio"] for r in verified]), 4),
             _s(_median([r["seconds"] for r in runs if r["seconds"] is not None]))
             + f" ({_s(_median([r['cpu_seconds'] for r in runs if r.get('cpu_seconds') is not None]))})"]
    for target in TARGETS:
        times = [r["time_to"][str(target)] for r in runs if r["time_to"][str(target)] is not None]
        cells.append(f"{_s(_median(times))} ({len(times)}/{len(runs)})")
    return cells


def _scene_row(label: str, runs: list[dict[str, Any]]) -> str:
    first = runs[0]
    size = f"{first['obstacles']} ({first['vertices']})" if "vertices" in first else str(first["obstacles"])
    if first.get("over_cap"):
        return f"| {label} | {size} | {first['method']} | over the cap ({first['over_cap']:g} s) | | | | | | |"
    if "load_seconds" in first:
        phases = " / ".join(_s(_median([r[k] for r in runs])) for k in ("load_seconds", "bound_seconds",
                                                                         "warm_seconds"))
        phases += f" / {_s(_median([r['search_seconds'] + r['polish_seconds'] for r in runs]))}"
        phases += f" / {_s(_median([r['verify_seconds'] for r in runs]))}"
    else:
        phases = f"planning + simplification (problem {_s(first['setup_seconds'])} s, not counted)"
    cells = _summary(runs)
    return "| " + " | ".join([label, size, first["method"], *cells[:3], phases, *cells[3:]]) + " |"


def _versus(cp: list[dict[str, Any]], bit: list[dict[str, Any]], ladder_top: float) -> tuple[str, str, str]:
    """Per verified curveplan run, BIT*'s shortest run (same scene; median over its seeds) that reaches that run's
    ratio (within 1e-9: a straight route is 1 either way) with a verified path; the median of those times, and
    the median factors BIT* time / curveplan's whole run, by wall time and by CPU time. Where BIT* did not
    reach the ratio within the ladder its longest run is counted (the factor is then a lower bound)."""
    needs, walls, cpus, beyond = [], [], [], 0
    for run in cp:
        if not run["verified"] or run["ratio"] is None:
            continue
        mine = [b for b in bit if b["scene"] == run["scene"]]
        if not mine:
            continue
        wall, cpu = [], []
        for b in mine:
            hits = [p for p in b["ladder"] if p["verified"] and p["ratio"] is not None
                    and p["ratio"] <= run["ratio"] + 1e-9]
            first = min(hits, key=lambda p: p["seconds"]) if hits else None
            wall.append(first["seconds"] if first else math.inf)
            cpu.append(first.get("cpu_seconds", math.nan) if first else b["ladder"][-1].get("cpu_seconds", math.nan))
        need = statistics.median(wall)
        if need == math.inf:
            beyond += 1
            need = ladder_top
        needs.append(need)
        walls.append(need / run["seconds"])
        cpus.append(statistics.median(cpu) / run["cpu_seconds"] if run.get("cpu_seconds") else math.nan)
    if not needs:
        return "-", "-", "-"
    note = f" ({beyond} of {len(needs)} not reached within {ladder_top:g} s)" if beyond else ""
    return (f"{statistics.median(needs):.2f}{note}", f"{statistics.median(walls):.3f}",
            f"{statistics.median(cpus):.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", default=",".join(DEFAULT_MAPS),
                        help="Moving AI .map files (in tests/data/maps or a path), comma-separated; '' for none")
    parser.add_argument("--queries", type=int, default=3, help="queries per map, spread over its .scen file")
    parser.add_argument("--query-list", default="", help="these query indices of every map instead")
    parser.add_argument("--fields", default="100,1000,10000", help="generated fields' obstacle counts; '' for none")
    parser.add_argument("--field-seeds", type=int, default=1, help="fields per count")
    parser.add_argument("--seeds", type=int, default=2, help="seeds per scene and method (1 .. N)")
    parser.add_argument("--optimizer", default="gwo")
    parser.add_argument("--path", default="bezier", help="bezier (the paper's cubic), bezier:DEGREE or bspline:N")
    parser.add_argument("--ladder", default=",".join(map(str, LADDER)), help="BIT*'s time limits, seconds")
    parser.add_argument("--motion-check", default="curveplan", choices=("ompl", "curveplan"))
    parser.add_argument("--cap", type=float, default=900.0, help="seconds per scene (both methods)")
    parser.add_argument("--raw", default=os.path.join(HERE, os.pardir, "docs", "real-maps-runs.jsonl"))
    parser.add_argument("--append", action="store_true", help="add to --raw instead of replacing it")
    parser.add_argument("--tables-from", nargs="*", help="print the tables of these JSONL files and stop")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(json.loads(args.child))
        return
    ladder = tuple(float(x) for x in args.ladder.split(","))
    if args.tables_from:
        rows = [json.loads(line) for path in args.tables_from for line in open(path) if line.strip()]
        print(tables(rows, ladder[-1]))
        return
    seeds = list(range(1, args.seeds + 1))
    rows: list[dict[str, Any]] = []
    commit = _commit()
    with open(args.raw, "a" if args.append else "w") as raw:
        for scene in scenes(args):
            began = time.perf_counter()
            spec = {"scene": scene, "seeds": seeds, "optimizer": args.optimizer, "path": args.path,
                    "ladder": ladder,
                    "motion_check": args.motion_check}
            got, finished = _run_child(spec, args.cap)
            if not finished and not any(r["method"] == BIT for r in got):
                ompl, _ = _run_child({**spec, "side": "ompl"}, args.cap)
                if not any(r["method"] != BIT for r in got):
                    got.append({"scene": scenario_of(scene)["name"],
                                "method": f"curveplan {args.optimizer} {args.path}",
                                "obstacles": ompl[0]["obstacles"] if ompl else None, "over_cap": args.cap,
                                "verified": False, "ratio": None, "seconds": None,
                                "time_to": {str(t): None for t in TARGETS}})
                got += ompl
            for row in got:
                row["commit"] = commit
                raw.write(json.dumps(row) + "\n")
            raw.flush()
            rows += got
            print(f"({scenario_of(scene)['name']}: {time.perf_counter() - began:.0f} s)", file=sys.stderr,
                  flush=True)
    print(f"Made by `python benchmarks/real_maps.py {' '.join(sys.argv[1:])}`: curveplan {args.optimizer} at "
          f"20 x 25 ({args.path}, init shortest-path, analytic continuous test), {args.seeds} seeds; BIT* + "
          f"simplifyMax, ladder {ladder} s, motion check {args.motion_check}.\n")
    print(tables(rows, ladder[-1]))


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", HERE, "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


if __name__ == "__main__":
    main()
