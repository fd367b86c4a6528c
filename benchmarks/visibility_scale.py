"""Benchmark: the lower bound (``curveplan.shortest_path``) at 100 to 100,000 obstacle vertices, beside its peers,
and the lower bound plus the warm start's homotopy classes against the search's own time (issue 22).

``scale`` (the default): generated fields of circles and of pentagons on a jittered grid in the 10 x 10 box
(start and goal at opposite corners, clearance 0), at about 100, 1,000, 10,000 and 100,000 obstacle vertices
(a circle is its inscribed polygon at the outline tolerance, 8-12 vertices here). Each method and size runs
in a fresh subprocess (``--child``) that reports the call's seconds and its memory: the process's peak RSS
(``resource.getrusage``) less its RSS just before the call. The methods: curveplan's ``shortest_path``, its
``shortest_paths`` with the warm start's 4 classes, the code before issue 22 (``git show
9998d0e:core/curveplan/shortest_path.py``), extremitypathfinder 2.8 (``PolygonEnvironment``: store, then
the query, which prepares the graph) and pyvisgraph (``VisGraph.build``, then the query). The peers get the
same polygons (curveplan's inscribed ones) and are timed from them. A method is given ``--cap`` seconds (and
8 GB of address space) per size; after a size it fails, or whose time times the growth of its last step
would pass the cap, its larger sizes are skipped ("-").

``warm``: on the paper's seven scenes, two generated scenes of 100 obstacles (circles; pentagons) and a
field of 2,000 pentagons (10,000 vertices), the lower bound plus the classes the warm start asks for (4
classes at the clearance plus each of ``problem.START_MARGINS`` and at the clearance alone), fresh in a
subprocess, with the old code's time for the same, against the search's own time at the paper's budget
(GWO, population 20, 25 iterations, cubic Bezier, 700 samples, ``init = "shortest-path"``: the run's
``seconds``, which leave the warm start out).

``classes``: what the warm start's paths cost, in CPU seconds, on trees of code side by side: per scene
(``--scenes``; ``gen:KIND:N`` a field, ``map:FILE:QUERY`` a Moving AI query, as benchmarks/warm_start_scale.py
names them, ``case:NAME`` a case of benchmarks/warm_start_goals.py, ``cases`` all 15 of them), per tree
(``--trees``: ``.`` for this checkout, else a directory holding ``core`` and ``plugins``, e.g. ``git archive
COMMIT core plugins | tar -x -C DIR``) and per round (``--rounds``, the trees alternating
within a round so that they share the machine's load), a fresh process that times ``problem.lower_bound``
and then ``warm_start.start_paths`` (the classes at the clearance and its margins) with ``time.process_time``,
and hashes the paths (their polylines, lengths and signatures; with ``--starts`` also the warm start's
fitted, wrapped and repaired starts, ``warm_start.starts``): "same paths" compares each tree's with the first
tree's.

Run:  python benchmarks/visibility_scale.py [scale|warm] [--cap 300] [--plot docs/figures/visibility_scale.png]
      python benchmarks/visibility_scale.py classes --trees .,/tmp/before [--rounds 3] [--scenes ...]
      python benchmarks/visibility_scale.py plot OUT.png TABLE.md ...   (the figure of saved scale tables)
(the output goes into docs/performance.md, "Issue 22: the lower bound at scale").
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np
from shortest_path import grid_cells, pentagons  # the sibling benchmark's scene generators

SIZES = (100, 1_000, 10_000, 100_000)
METHODS = ("curveplan", "curveplan-4-classes", "before-issue-22", "extremitypathfinder", "pyvisgraph")
OLD_COMMIT = "9998d0e"
HERE = os.path.dirname(os.path.abspath(__file__))


def _circle_vertices(radius: float, tolerance: float) -> int:
    """How many vertices curveplan's inscribed polygon of a circle has (obstacles.Circle.outline)."""
    half = math.acos(max(-1.0, 1.0 - min(tolerance, radius) / radius))
    return max(8, math.ceil(math.pi / half))


def field(kind: str, vertices: int, seed: int = 0, count: int | None = None) -> dict[str, Any]:
    """A scenario table: about *vertices* obstacle vertices (or *count* obstacles) of circles or pentagons,
    one per cell of a square grid over (0.5, 9.5)^2, radius 0.3 cell widths, moved (and the pentagons
    rotated) within the cell."""
    tolerance = 1e-4 * math.hypot(10.0, 10.0)
    given = count is not None
    count = count if count is not None else max(1, vertices // 5)
    if kind == "circles" and not given:
        for _ in range(6):  # the vertices per circle depend on the radius, which depends on the count
            radius = 0.3 * 9.0 / math.ceil(math.sqrt(count))
            count = max(1, round(vertices / _circle_vertices(radius, tolerance)))
    if kind != "circles":
        return pentagons(count, seed)  # the sibling benchmark's field, the same draws
    obstacles = [{"kind": "circle", "center": centre.round(6).tolist(), "radius": 0.3 * cell}
                 for centre, cell in grid_cells(count, np.random.default_rng(seed))]
    return {"bounds": [0, 10, 0, 10], "start": [0.1, 0.1], "goal": [9.9, 9.9], "obstacles": obstacles}


def _scenario(table: dict[str, Any]) -> Any:
    import curveplan

    return curveplan.load_config({"scenario": table, "optimizer": {"name": "gwo"}}).scenario


def _old_module() -> Any:
    """The shortest_path module as it was before issue 22, from git, as a module of the curveplan package."""
    source = subprocess.run(["git", "show", f"{OLD_COMMIT}:core/curveplan/shortest_path.py"], cwd=HERE,
                            check=True, capture_output=True, text=True).stdout
    path = os.path.join(os.environ.get("TMPDIR", "/tmp"), "curveplan_shortest_path_before_22.py")
    with open(path, "w") as f:
        f.write(source)
    spec = importlib.util.spec_from_file_location("curveplan._shortest_path_before_22", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def child(method: str, kind: str, vertices: int) -> dict[str, Any]:
    """One method on one field, in this (fresh) process: seconds, length, memory."""
    import scipy.sparse.csgraph  # noqa: F401 (imported before the clock starts, for every method alike)
    import shapely

    from curveplan.shortest_path import obstacle_region, shortest_path, shortest_paths

    sc = _scenario(field(kind, vertices))
    region = obstacle_region(sc)
    polygons = [np.asarray(p.exterior.coords)[:-1] for p in shapely.get_parts(region)]
    call: Any
    if method == "curveplan":
        def call() -> float:
            return shortest_path(sc).length
    elif method == "curveplan-4-classes":
        def call() -> float:
            return shortest_paths(sc, 4)[0].length
    elif method == "before-issue-22":
        old = _old_module()

        def call() -> float:
            return float(old.shortest_path(sc).length)
    elif method == "extremitypathfinder":
        from extremitypathfinder import PolygonEnvironment

        def call() -> float:
            env = PolygonEnvironment()
            holes = [p[::-1] if _area(p) > 0 else p for p in polygons]  # clockwise holes
            env.store([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)], holes, validate=False)
            _, length = env.find_shortest_path(sc.start, sc.goal)
            return math.inf if length is None else float(length)
    elif method == "pyvisgraph":
        import pyvisgraph as vg

        def call() -> float:
            graph = vg.VisGraph()
            graph.build([[vg.Point(float(x), float(y)) for x, y in p] for p in polygons], workers=1, status=False)
            path = graph.shortest_path(vg.Point(*sc.start), vg.Point(*sc.goal))
            return float(sum(math.dist((a.x, a.y), (b.x, b.y)) for a, b in zip(path, path[1:])))
    else:
        raise SystemExit(f"unknown method {method}")
    before = _rss_mb()
    started = time.perf_counter()
    length = call()
    seconds = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"method": method, "kind": kind, "vertices": int(sum(len(p) for p in polygons)), "seconds": seconds,
            "length": length, "memory_mb": max(0.0, peak - before)}


def _area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _run_child(args: list[str], cap: float) -> dict[str, Any] | None:
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))

    try:
        out = subprocess.run([sys.executable, __file__, "--child", *args], capture_output=True, text=True,
                             timeout=cap, preexec_fn=limit)
    except subprocess.TimeoutExpired:
        return None
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-2000:])
        return None
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def scale(cap: float, plot: str | None, methods: tuple[str, ...], sizes: tuple[int, ...]) -> None:
    rows: list[dict[str, Any]] = []
    print(f"Made by `python benchmarks/visibility_scale.py scale --cap {cap:g}`; seconds of the call, memory = peak "
          "RSS less the RSS before it (MB), each in a fresh process.\n")
    print("| field | vertices | method | seconds | memory MB | length |")
    print("|---|---:|---|---:|---:|---:|")
    for kind in ("pentagons", "circles"):
        for method in methods:
            last: dict[str, Any] | None = None
            growth = 1.0
            for size in sizes:
                if last is None and size != sizes[0]:
                    print(f"| {kind} | ~{size} | {method} | - | - | skipped |", flush=True)
                    continue
                if last is not None and last["seconds"] * growth * 4 > cap:
                    print(f"| {kind} | ~{size} | {method} | - | - | skipped (would pass {cap:g} s) |", flush=True)
                    last = None
                    continue
                row = _run_child([method, kind, str(size)], cap)
                if row is None:
                    print(f"| {kind} | ~{size} | {method} | > {cap:g} | - | failed or over the cap |", flush=True)
                    last = None
                    continue
                if last is not None:
                    growth = max(1.0, row["seconds"] / max(last["seconds"], 1e-3) / 4)
                last = row
                rows.append(row)
                print(f"| {kind} | {row['vertices']} | {method} | {row['seconds']:.3f} | {row['memory_mb']:.0f} | "
                      f"{row['length']:.9f} |", flush=True)
    if plot:
        _plot(rows, plot)


def _plot(rows: list[dict[str, Any]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"pentagons": "-", "circles": "--"}
    for (method, kind) in sorted({(r["method"], r["kind"]) for r in rows}):
        sel = sorted((r for r in rows if r["method"] == method and r["kind"] == kind), key=lambda r: r["vertices"])
        x = [r["vertices"] for r in sel]
        colour = f"C{METHODS.index(method)}"
        axes[0].loglog(x, [r["seconds"] for r in sel], styles[kind], marker="o", color=colour,
                       label=f"{method}, {kind}")
        axes[1].loglog(x, [max(r["memory_mb"], 0.1) for r in sel], styles[kind], marker="o", color=colour)
    axes[0].set(xlabel="obstacle vertices", ylabel="seconds", title="time of the lower bound")
    axes[1].set(xlabel="obstacle vertices", ylabel="MB (peak RSS growth)", title="memory of the lower bound")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


WARM_SCENES = ("paper/rectangle", "paper/circle", "paper/triangle", "paper/combination-1", "paper/combination-2",
               "paper/curve-two-lines", "paper/two-curves", "gen:circles:100", "gen:pentagons:100",
               "gen:pentagons:2000")


def _warm_config(scene: str) -> dict[str, Any]:
    if scene.startswith("gen:"):
        _, kind, count = scene.split(":")  # a field of *count* obstacles
        table: dict[str, Any] = field(kind, 0, seed=1, count=int(count))
    else:
        table = {"name": scene}
    return {"scenario": table, "path": {"family": "bezier", "samples": 700},
            "optimizer": [{"name": "gwo", "population": 20, "iterations": 25, "seed": 0, "init": "shortest-path"}]}


def warm_child(scene: str, code: str) -> dict[str, Any]:
    """The lower bound and the warm start's classes as RouteProblem asks for them, fresh; then (for the new
    code) the search's own seconds."""
    import scipy.sparse.csgraph  # noqa: F401
    import shapely  # noqa: F401

    import curveplan
    from curveplan.problem import HOMOTOPY_CLASSES, START_MARGINS

    config = curveplan.load_config(_warm_config(scene))
    sc, clearance = config.scenario, config.clearance
    module: Any = _old_module() if code == "old" else importlib.import_module("curveplan.shortest_path")
    started = time.perf_counter()
    bound = module.shortest_path(sc, clearance).length
    bound_seconds = time.perf_counter() - started
    found = [len(module.shortest_paths(sc, HOMOTOPY_CLASSES, clearance + m * sc.extent))
             for m in (*START_MARGINS, 0.0)]
    total = time.perf_counter() - started
    out: dict[str, Any] = {"scene": scene, "code": code, "bound": bound, "bound_seconds": bound_seconds,
                           "classes": found, "total_seconds": total,
                           "obstacles": len(sc.obstacles)}
    if code == "new":
        report = curveplan.run(_warm_config(scene))
        run = report.runs[0].to_dict()
        out["search_seconds"] = run["seconds"]
        out["ratio"] = run.get("ratio")
    return out


def warm(cap: float, scenes: tuple[str, ...] = WARM_SCENES, codes: tuple[str, ...] = ("new", "old")) -> None:
    print(f"Made by `python benchmarks/visibility_scale.py warm --cap {cap:g}`: lower bound + the warm start's "
          "classes (4 margins x 4 classes), fresh process; the search at 20 x 25 (GWO, cubic Bezier, 700 "
          "samples, init shortest-path).\n")
    print("| scene | obstacles | lower bound s | bound + classes s | classes found | search s (20 x 25) | "
          "before issue 22: bound + classes s |")
    print("|---|---:|---:|---:|---|---:|---:|")
    for scene in scenes:
        new = _run_child(["warm", scene, "new"], cap) if "new" in codes else None
        old = _run_child(["warm", scene, "old"], cap) if "old" in codes else None
        if "new" not in codes:
            print(f"| {scene} | before issue 22 only | | {old['total_seconds']:.2f} |" if old else
                  f"| {scene} | before issue 22 only | | > {cap:g} |", flush=True)
            continue
        if new is None:
            print(f"| {scene} | - | - | > {cap:g} | - | - | - |", flush=True)
            continue
        old_cell = f"{old['total_seconds']:.2f}" if old else f"> {cap:g}"
        print(f"| {scene} | {new['obstacles']} | {new['bound_seconds']:.3f} | {new['total_seconds']:.3f} | "
              f"{'/'.join(map(str, new['classes']))} | {new['search_seconds']:.3f} | {old_cell} |", flush=True)


CLASS_SCENES = ("gen:circles:100", "gen:pentagons:100", "map:Berlin_0_256.map:775", "map:Denver_1_256.map:484",
                 "gen:pentagons:2000", "gen:circles:1000")


def classes_child(scene: str, starts: bool = False) -> dict[str, Any]:
    """The lower bound and ``warm_start.start_paths`` of *scene* in this (fresh) process: CPU seconds, the
    paths' count and a hash of them; with *starts*, also a hash of ``warm_start.starts`` (the fitted, wrapped
    and repaired starts the search draws around)."""
    import hashlib

    import scipy.sparse.csgraph  # noqa: F401 (imported before the clock starts)
    import shapely  # noqa: F401
    from warm_start_scale import _config

    import curveplan
    from curveplan import warm_start

    if scene.startswith("case:"):  # one of docs/warm-start.md's 14 scenes (15 cases)
        from warm_start_goals import cases

        case = next(c for c in cases() if c.name == scene[5:])
        config = case.config([{"name": "gwo", "population": 20, "iterations": 25, "seed": 0,
                               "init": "shortest-path"}])
    else:
        config = curveplan.load_config(_config(scene))
    problem = curveplan.build_problem(config)
    started = time.process_time()
    bound = problem.lower_bound
    bound_cpu = time.process_time() - started
    started = time.process_time()
    paths = warm_start.start_paths(problem)
    classes_cpu = time.process_time() - started
    digest = hashlib.sha1()
    for path in paths:
        digest.update(np.ascontiguousarray(path.polyline).tobytes())
        digest.update(repr((path.length, path.signature)).encode())
    if starts:
        digest.update(np.ascontiguousarray(warm_start.starts(problem)).tobytes())
    return {"scene": scene, "bound": bound, "bound_cpu": bound_cpu, "classes_cpu": classes_cpu,
            "paths": len(paths), "hash": digest.hexdigest()[:12], "curveplan": curveplan.__file__}


def classes(cap: float, scenes: tuple[str, ...], trees: tuple[str, ...], rounds: int, starts: bool = False) -> None:
    flag = " --starts" if starts else ""
    print(f"Made by `python benchmarks/visibility_scale.py classes --trees {','.join(trees)} --rounds {rounds}"
          f"{flag}`: CPU seconds of the lower bound and of `warm_start.start_paths` (the warm start's classes at "
          "the clearance and its margins), fresh processes, the trees alternating; min - max over the rounds.\n")
    same = "same paths and starts" if starts else "same paths"
    print(f"| scene | tree | lower bound CPU s | classes CPU s | bound + classes CPU s | paths | {same} |")
    print("|---|---|---:|---:|---:|---:|---|")
    for scene in scenes:
        got: dict[str, list[dict[str, Any]]] = {tree: [] for tree in trees}
        for _ in range(rounds):
            for tree in trees:
                root = os.path.join(HERE, os.pardir) if tree == "." else tree
                env = {**os.environ, "OPENBLAS_NUM_THREADS": "1",
                       "PYTHONPATH": os.pathsep.join(os.path.join(root, d) for d in ("core", "plugins"))}
                try:
                    out = subprocess.run([sys.executable, __file__, "--child", "classes", scene, *flag.split()],
                                         capture_output=True, text=True, timeout=cap, env=env)
                except subprocess.TimeoutExpired:
                    continue
                if out.returncode == 0:
                    got[tree].append(json.loads(out.stdout.strip().splitlines()[-1]))
                else:
                    sys.stderr.write(out.stderr[-2000:])
        first = next((runs[0]["hash"] for runs in got.values() if runs), None)
        for tree, runs in got.items():
            if not runs:
                print(f"| {scene} | {tree} | > {cap:g} | | | | |", flush=True)
                continue

            def span(key: str, runs: list[dict[str, Any]] = runs) -> str:
                values = [r[key] if key != "total" else r["bound_cpu"] + r["classes_cpu"] for r in runs]
                return f"{min(values):.3f}" + (f" - {max(values):.3f}" if len(values) > 1 else "")

            same = "yes" if all(r["hash"] == first for r in runs) else "no"
            print(f"| {scene} | {tree} | {span('bound_cpu')} | {span('classes_cpu')} | {span('total')} | "
                  f"{runs[0]['paths']} | {same} |", flush=True)


def plot_tables(paths: list[str], out: str) -> None:
    """The figure of the scale tables printed (by one or several runs) into the files *paths*."""
    rows = []
    for path in paths:
        with open(path) as f:
            for line in f:
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                if len(cells) == 6 and cells[2] in METHODS and cells[1].isdigit():
                    rows.append({"kind": cells[0], "vertices": int(cells[1]), "method": cells[2],
                                 "seconds": float(cells[3]), "memory_mb": float(cells[4])})
    _plot(rows, out)


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "plot":  # plot OUT TABLE.md ...
        plot_tables(sys.argv[3:], sys.argv[2])
        return
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        if sys.argv[2] == "warm":
            print(json.dumps(warm_child(sys.argv[3], sys.argv[4])))
        elif sys.argv[2] == "classes":
            print(json.dumps(classes_child(sys.argv[3], "--starts" in sys.argv[4:])))
        else:
            print(json.dumps(child(sys.argv[2], sys.argv[3], int(sys.argv[4]))))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", nargs="?", default="scale", choices=("scale", "warm", "classes"))
    parser.add_argument("--cap", type=float, default=300.0, help="seconds per method and size")
    parser.add_argument("--plot", default=None, help="where to save the figure of the scale table")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)))
    parser.add_argument("--scenes", default=None, help="the warm or classes mode's scenes")
    parser.add_argument("--trees", default=".", help="the classes mode's trees of code (. for this one)")
    parser.add_argument("--rounds", type=int, default=3, help="the classes mode's rounds")
    parser.add_argument("--starts", action="store_true", help="the classes mode compares warm_start.starts too")
    parser.add_argument("--codes", default="new,old", help="the warm mode's code: new, old (before issue 22)")
    args = parser.parse_args()
    if args.mode == "scale":
        scale(args.cap, args.plot, tuple(args.methods.split(",")), tuple(int(s) for s in args.sizes.split(",")))
    elif args.mode == "classes":
        scenes = (args.scenes or ",".join(CLASS_SCENES)).split(",")
        if "cases" in scenes:
            from warm_start_goals import cases

            at = scenes.index("cases")
            scenes[at:at + 1] = [f"case:{c.name}" for c in cases()]
        classes(args.cap, tuple(scenes), tuple(args.trees.split(",")), args.rounds, args.starts)
    else:
        warm(args.cap, tuple((args.scenes or ",".join(WARM_SCENES)).split(",")), tuple(args.codes.split(",")))


if __name__ == "__main__":
    main()
