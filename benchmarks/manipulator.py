"""Manipulator runs on the shipped MotionBenchMaker problems: whole curveplan runs of the Bezier and B-spline
families (the `arm` checker: warm start, DE on the joint-space length, mesh verification), curveplan's batched
RRT-Connect + shortcuts alone, and OMPL's RRTConnect + PathSimplifier.simplifyMax, in one process, on the same
collision model.

The curve rows (``--planners bezier bspline``) are `curveplan.run` of a config like examples/panda-box.toml
(CURVE_BUDGET, CURVE_PATHS), timed from the config to the verified route (after one untimed run that imports
the modules); their warm-start planner has ``--limit`` seconds. Every row records its wall and CPU seconds and
the load average when it started.

Both planners see the Panda as its 59 spheres (curveplan_builtins.manipulator.sphere_model) with the same
clearance: curveplan's planner checks edges with the model's conservative continuous segment test in batches;
OMPL calls the model once per state (a Python validity checker) and checks edges at its default discrete
resolution. Every path, from either planner, is then verified independently by the fcl mesh verifier
(the collision meshes, scene grown by tau, poses spaced by the motion bound). Reported per run: success
(found and verified), the planning time (model build + plan + simplify; verification timed separately), the
joint-space length (the metric MotionBenchMaker and VAMP report) and the end effector's path length.

    python benchmarks/manipulator.py [--problems box/0001 ...] [--seeds 0 1 2] [--limit 60] [--jsonl out.jsonl]
    python benchmarks/manipulator.py --throughput     # the collision models' cost per configuration
    python benchmarks/manipulator.py --agreement      # spheres against meshes on random configurations
    python benchmarks/manipulator.py --summarize runs.jsonl ...   # the tables of earlier runs

A curve row also records ``fit_seconds`` and ``plan_seconds``: the CPU seconds of the warm start's fits
(``curveplan.warm_start.fit_all``) and of the arm checker's planning with its cover rounds
(``ArmCollisionModel.plan_polylines``, mesh verifications of the warm-start paths included), measured by
wrapping those two functions for the benchmark (:func:`_timed`; the library is unchanged).
``--fit-evaluations N`` sets core's ``curveplan.warm_start.PLANNED_FIT_EVALUATIONS`` (30; the fits of the arm
planner's polylines) to N for the curve rows: an experiment on the cost and effect of the fit's refinement, its
rows labelled ``bspline@fitN``.

``--throughput`` times the sphere model (sphere_distances) on batches of 1 to 10,000 random configurations
and the mesh verifier per pose, on the scene of every family's first problem. ``--agreement`` draws 300 random
configurations in each of those scenes and counts those the spheres call free (clearance 0) that the meshes
(fcl, tau 1e-6) find in collision with the scene or with the robot itself.

Needs the optional `ompl` extra for the OMPL rows (skipped without it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from curveplan.warm_start import PLANNED_FIT_EVALUATIONS as DEFAULT_FIT_EVALUATIONS
from curveplan_builtins.manipulator.mesh_verifier import MeshVerifier
from curveplan_builtins.manipulator.moveit_scene import read_request, read_scene
from curveplan_builtins.manipulator.ompl_start import ompl_rrt_connect
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.manipulator.rrt_connect import joint_path_length, rrt_connect, shortcut
from curveplan_builtins.manipulator.sphere_model import SphereCollisionModel
from curveplan_builtins.robots import builtin_problems

CLEARANCE = 0.005  # metres, the search's margin over the spheres (covers the verifier's growth of the scene)
TAU = 0.002  # metres, the verifier's tolerance


def end_effector_length(robot: RobotModel, path: np.ndarray, points: int = 400) -> float:
    """The end effector's workspace path length along the joint polyline, sampled at *points* joint-space
    arc-length fractions (plus the vertices)."""
    d = np.sqrt((np.diff(path, axis=0) ** 2).sum(axis=1))
    cum = np.r_[0.0, np.cumsum(d)]
    at = np.union1d(np.linspace(0.0, cum[-1], points), cum)
    q = np.stack([np.interp(at, cum, path[:, j]) for j in range(path.shape[1])], axis=1)
    tip = robot.end_effector(q)
    return float(np.sqrt((np.diff(tip, axis=0) ** 2).sum(axis=1)).sum())


def plan_curveplan(model: SphereCollisionModel, start: np.ndarray, goal: np.ndarray, seed: int,
                   limit: float) -> np.ndarray | None:
    rng = np.random.default_rng(seed)
    deadline = time.perf_counter() + limit
    found = rrt_connect(model, start, goal, rng, max_rounds=5000, deadline=deadline)
    return None if found.path is None else shortcut(found.path, model, rng, deadline=deadline)


def plan_ompl(model: SphereCollisionModel, start: np.ndarray, goal: np.ndarray, seed: int,
              limit: float) -> np.ndarray | None:
    """OMPL's RRTConnect + simplifyMax on *model* (a Python validity checker, discrete edges): the arm
    checker's ``planner = "ompl"`` warm start."""
    return ompl_rrt_connect(model, start, goal, seed, limit)


#: The curve runs' budget: a small DE run around the warm start's fit (the whole curveplan run, as `curveplan
#: run` does it: warm start, search, polish off, verification with the meshes). DE 16 x 10 (176 evaluations)
#: ended within 0.3% of the length DE 6 x 3 (24) reached on box/0002, table_pick/0002 and bookshelf_thin/0002
#: (the warm start's fit is already short: docs/manipulator.md), at a quarter of the run's time.
CURVE_BUDGET = {"name": "de", "population": 6, "iterations": 3, "init": "shortest-path", "polish": False}
CURVE_PATHS = {"bezier": {"family": "bezier", "degree": 5, "samples": 64},
               "bspline": {"family": "bspline", "control_points": 8, "samples": 64},
               "bspline5": {"family": "bspline", "control_points": 5, "samples": 64}}


#: CPU seconds spent in the wrapped functions (:func:`_timed`) since the counter was last reset.
SPENT: dict[str, float] = {"fit": 0.0, "plan": 0.0}


def _timed(key: str, function: Callable) -> Callable:
    """*function*, adding its CPU seconds to ``SPENT[key]`` (the curve rows' fit and planning times)."""
    def timed(*args: object, **kwargs: object) -> object:
        c0 = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            SPENT[key] += time.process_time() - c0
    return timed


def instrument(fit_evaluations: int | None) -> None:
    """Wrap the warm start's fit and the arm checker's planning with :func:`_timed`; with *fit_evaluations*,
    set ``curveplan.warm_start.PLANNED_FIT_EVALUATIONS`` (the experiment of ``--fit-evaluations``)."""
    import curveplan.warm_start as warm_start
    from curveplan_builtins.manipulator.arm_checker import ArmCollisionModel

    warm_start.fit_all = _timed("fit", warm_start.fit_all)  # type: ignore[assignment]
    ArmCollisionModel.plan_polylines = _timed("plan", ArmCollisionModel.plan_polylines)  # type: ignore[method-assign]
    if fit_evaluations is not None:
        warm_start.PLANNED_FIT_EVALUATIONS = fit_evaluations


def run_curve(label: str, family: str, robot: RobotModel, seed: int, limit: float) -> dict:
    """A whole curveplan run of *family* on the problem (config as examples/panda-box.toml, the warm start's
    planner given *limit* seconds and seed *seed*), timed from the config to the verified route."""
    import curveplan

    config = {"scenario": {"robot": "panda", "problem": label}, "path": CURVE_PATHS[family],
              "checker": {"backend": "arm", "clearance": CLEARANCE, "verify_tau": TAU, "planner_seconds": limit,
                          "planner_seed": seed},
              "objective": {"constraint": "graded"}, "optimizer": {**CURVE_BUDGET, "seed": seed}}
    load = os.getloadavg()[0]
    SPENT.update(fit=0.0, plan=0.0)
    t0, c0 = time.perf_counter(), time.process_time()
    report = curveplan.run(config)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    result = report.runs[0]
    record = result.to_dict()
    # the best route when the search found it feasible and the meshes verified it, else the best verified one
    # the search saw among its feasible routes (a route the search rejects is no success, verified or not)
    verified = result.verified_route() if record["feasible"] else None
    import curveplan.warm_start as warm_start

    evaluations = warm_start.PLANNED_FIT_EVALUATIONS
    name = family if evaluations == DEFAULT_FIT_EVALUATIONS else f"{family}@fit{evaluations}"
    row: dict = {"problem": label, "planner": name, "seed": seed, "seconds": round(seconds, 3),
                 "cpu_seconds": round(cpu, 3), "load": round(load, 2), "fit_seconds": round(SPENT["fit"], 3),
                 "plan_seconds": round(SPENT["plan"], 3), "found": bool(record["feasible"]),
                 "verified": verified is not None, "best_verified": not record["verified"] and verified is not None}
    if verified is None:
        return row
    problem = curveplan.build_problem(config)
    path = problem.family.points(np.asarray(verified["params"])[None], np.linspace(0.0, 1.0, 200))[0]
    return row | {"joint_length": round(verified["length"], 4), "ee_length": round(end_effector_length(robot, path), 4),
                  "verify_seconds": round(record["verify_seconds"], 3),
                  "search_seconds": round(record["search_seconds"], 3),
                  "setup_seconds": round(record["setup_seconds"], 3)}


def warm_up() -> None:
    """One untimed curve run, so that the timed ones do not pay for importing curveplan's modules, scipy,
    trimesh, yourdfpy and fcl (a process pays that once; the OMPL rows do not pay for importing ompl either)."""
    import curveplan

    curveplan.run({"scenario": {"robot": "panda", "problem": "box/0001"}, "path": CURVE_PATHS["bspline"],
                   "checker": {"backend": "arm", "planner_seconds": 5},
                   "optimizer": {**CURVE_BUDGET, "population": 5, "iterations": 1}})


def run(label: str, planner: str, plan: Callable, robot: RobotModel, seed: int, limit: float) -> dict:
    problem = {p.label: p for p in builtin_problems("panda")}[label]
    scene, request = read_scene(problem.scene), read_request(problem.request)
    names = robot.kinematics.joint_names
    start, goal = request.start_configuration(names), request.goal_configuration(names)
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    model = SphereCollisionModel(robot, scene.shapes, scene.allowed_pairs, clearance=CLEARANCE)
    path = plan(model, start, goal, seed, limit)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    row: dict = {"problem": label, "planner": planner, "seed": seed, "seconds": round(seconds, 3),
                 "cpu_seconds": round(cpu, 3), "load": round(load, 2), "found": path is not None}
    if path is None:
        return row | {"verified": False}
    t1 = time.perf_counter()
    verdict = MeshVerifier(robot, scene.shapes, tau=TAU, allowed_pairs=scene.allowed_pairs).verify(path)
    verify_seconds = time.perf_counter() - t1
    return row | {"verified": verdict.ok, "reason": verdict.reason, "verify_seconds": round(verify_seconds, 3),
                  "joint_length": round(joint_path_length(path), 4),
                  "ee_length": round(end_effector_length(robot, path), 4), "waypoints": len(path),
                  "ends_exact": bool(np.allclose(path[0], start) and np.allclose(path[-1], goal))}


def summary(rows: list[dict]) -> str:
    lines = ["| planner | problem | runs | verified | median s | median CPU s | median joint length | median EE |",
             "|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r["planner"], r["problem"]) for r in rows})
    for planner in sorted({k[0] for k in keys}):
        for p in sorted({k[1] for k in keys}) + ["all"]:
            sel = [r for r in rows if r["planner"] == planner and (p == "all" or r["problem"] == p)]
            if not sel:
                continue
            ok = [r for r in sel if r["verified"]]
            med = (lambda k: f"{statistics.median(r[k] for r in ok):.3f}") if ok else (lambda k: "-")
            seconds = statistics.median(r["seconds"] for r in sel)
            cpu = statistics.median(r.get("cpu_seconds", r["seconds"]) for r in sel)
            lines.append(f"| {planner} | {p} | {len(sel)} | {len(ok)}/{len(sel)} | {seconds:.2f} | {cpu:.2f} | "
                         f"{med('joint_length')} | {med('ee_length')} |")
    return "\n".join(lines)


def family_summary(rows: list[dict]) -> str:
    """Per planner: verified runs per family, and over all runs the median wall and CPU seconds (failures
    counted at their time) and the median joint-space and end-effector lengths of the verified routes."""
    families = sorted({r["problem"].split("/")[0] for r in rows})
    lines = ["| planner | " + " | ".join(families) + " | all verified | median s | median CPU s | median joint length"
             " | median EE (m) |", "|---" * (len(families) + 6) + "|"]
    for planner in sorted({r["planner"] for r in rows}):
        sel = [r for r in rows if r["planner"] == planner]
        cells = []
        for family in families:
            runs = [r for r in sel if r["problem"].split("/")[0] == family]
            cells.append(f"{sum(r['verified'] for r in runs)}/{len(runs)}")
        ok = [r for r in sel if r["verified"]]
        lines.append(f"| {planner} | " + " | ".join(cells) + f" | {len(ok)}/{len(sel)} | "
                     f"{statistics.median(r['seconds'] for r in sel):.2f} | "
                     f"{statistics.median(r.get('cpu_seconds', r['seconds']) for r in sel):.2f} | "
                     f"{statistics.median(r['joint_length'] for r in ok):.2f} | "
                     f"{statistics.median(r['ee_length'] for r in ok):.2f} |")
    return "\n".join(lines)


def against_ompl(rows: list[dict]) -> str:
    """Per planner, run by run against OMPL's row of the same problem and seed: the median ratio of CPU seconds
    and on how many runs it was no slower, and on the runs both verified how many of its routes were shorter
    in joint space, and the medians of the parts of a curve run (fit and planning CPU seconds, search and
    verification wall seconds)."""
    ompl = {(r["problem"], r["seed"]): r for r in rows if r["planner"] == "ompl"}
    lines = ["| planner | runs | CPU s / OMPL's (median) | no slower | both verified | shorter | fits CPU s | "
             "planning CPU s | search s | verification s |", "|---" * 10 + "|"]
    for planner in sorted({r["planner"] for r in rows} - {"ompl"}):
        pairs = [(r, ompl[r["problem"], r["seed"]]) for r in rows
                 if r["planner"] == planner and (r["problem"], r["seed"]) in ompl]
        if not pairs:
            continue
        ratio = statistics.median(r["cpu_seconds"] / max(o["cpu_seconds"], 1e-9) for r, o in pairs)
        both = [(r, o) for r, o in pairs if r["verified"] and o["verified"]]
        parts = [f"{statistics.median(r[k] for r, _ in pairs if k in r):.2f}" if any(k in r for r, _ in pairs)
                 else "-" for k in ("fit_seconds", "plan_seconds", "search_seconds", "verify_seconds")]
        lines.append(f"| {planner} | {len(pairs)} | {ratio:.2f} | "
                     f"{sum(r['cpu_seconds'] <= o['cpu_seconds'] for r, o in pairs)} | {len(both)} | "
                     f"{sum(r['joint_length'] < o['joint_length'] for r, o in both)} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


def throughput(robot: RobotModel) -> None:
    rng = np.random.default_rng(0)
    print("| scene | obstacles | sphere model us/config at N = 1, 10, 100, 1000, 10000 | fcl meshes ms/pose |")
    print("|---|---|---|---|")
    for problem in builtin_problems("panda")[::2]:
        scene = read_scene(problem.scene)
        model = SphereCollisionModel(robot, scene.shapes, scene.allowed_pairs)
        costs = []
        for n in (1, 10, 100, 1000, 10000):
            q = rng.uniform(robot.lower, robot.upper, (n, robot.n))
            repeat = max(1, 2000 // n)
            t0 = time.perf_counter()
            for _ in range(repeat):
                model.sphere_distances(q)
            costs.append((time.perf_counter() - t0) / repeat / n * 1e6)
        verifier = MeshVerifier(robot, scene.shapes, tau=TAU, allowed_pairs=scene.allowed_pairs)
        q = rng.uniform(robot.lower, robot.upper, (100, robot.n))
        t0 = time.perf_counter()
        for x in q:
            verifier.state_free(x)
        mesh = (time.perf_counter() - t0) / len(q) * 1e3
        print(f"| {problem.family} | {len(scene.shapes)} | {' / '.join(f'{c:.0f}' for c in costs)} | {mesh:.2f} |",
              flush=True)


def agreement(robot: RobotModel, count: int = 300) -> None:
    rng = np.random.default_rng(0)
    print("| scene | sphere-free | of them scene-hit by the meshes | self-hit by the meshes |")
    print("|---|---|---|---|")
    totals = np.zeros(3, dtype=int)
    for problem in builtin_problems("panda")[::2]:
        scene = read_scene(problem.scene)
        model = SphereCollisionModel(robot, scene.shapes, scene.allowed_pairs)
        scene_only = MeshVerifier(robot, scene.shapes, tau=1e-6, allowed_pairs=scene.allowed_pairs)
        robot_only = MeshVerifier(robot, [], tau=1e-6, allowed_pairs=scene.allowed_pairs)
        q = rng.uniform(robot.lower, robot.upper, (count, robot.n))
        free = q[~model.in_collision(q)]
        self_hit = np.array([not robot_only.state_free(x) for x in free], dtype=bool)
        scene_hit = np.array([not scene_only.state_free(x) for x in free], dtype=bool) & ~self_hit
        row = np.array([len(free), scene_hit.sum(), self_hit.sum()])
        totals += row
        print(f"| {problem.family} | {row[0]} | {row[1]} | {row[2]} |", flush=True)
    print(f"| all | {totals[0]} | {totals[1]} | {totals[2]} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", nargs="*", default=[p.label for p in builtin_problems("panda")])
    parser.add_argument("--seeds", nargs="*", type=int, default=[0])
    parser.add_argument("--limit", type=float, default=60.0, help="seconds per planning attempt")
    parser.add_argument("--planners", nargs="*", default=["curveplan", "ompl", "bezier", "bspline"],
                        help="curveplan (its RRT-Connect + shortcuts alone), ompl (RRTConnect + simplifyMax), "
                             "bezier, bspline and bspline5 (whole curveplan runs: warm start, DE, mesh "
                             "verification; bspline5 with 5 control points)")
    parser.add_argument("--jsonl", help="append the runs to this file")
    parser.add_argument("--fit-evaluations", type=int, help="the warm start's PLANNED_FIT_EVALUATIONS for the "
                        "curve rows (an experiment; core's default 30)")
    parser.add_argument("--throughput", action="store_true", help="time the collision models instead")
    parser.add_argument("--agreement", action="store_true", help="compare the spheres with the meshes instead")
    parser.add_argument("--summarize", nargs="*", metavar="JSONL", help="only summarize runs from these files")
    args = parser.parse_args()
    if args.summarize:
        rows = [json.loads(line) for name in args.summarize for line in open(name) if line.strip()]
        print(summary(rows), "", family_summary(rows), "", against_ompl(rows), sep="\n")
        return
    if args.throughput or args.agreement:
        with threadpool_limits(1):
            (throughput if args.throughput else agreement)(RobotModel.builtin("panda"))
        return
    planners: dict[str, Callable] = {"curveplan": plan_curveplan}
    try:
        import ompl  # noqa: F401

        planners["ompl"] = plan_ompl
    except ImportError:
        print("ompl is not installed: the OMPL rows are skipped (pip install curveplan[ompl])")
    robot = RobotModel.builtin("panda")
    rows = []
    with threadpool_limits(1):
        if any(name in CURVE_PATHS for name in args.planners):
            instrument(args.fit_evaluations)
            warm_up()
        for label in args.problems:
            for seed in args.seeds:
                for name in args.planners:
                    if name in CURVE_PATHS:
                        row = run_curve(label, name, robot, seed, args.limit)
                    elif name in planners:
                        row = run(label, name, planners[name], robot, seed, args.limit)
                    else:
                        continue
                    print(json.dumps(row), flush=True)
                    rows.append(row)
                    if args.jsonl:
                        with open(args.jsonl, "a") as out:
                            out.write(json.dumps(row) + "\n")
    print(summary(rows), "", family_summary(rows), "", against_ompl(rows), sep="\n")


if __name__ == "__main__":
    main()
