"""The cost of the manipulator figures: path.png (the arm at poses along a route in its scene) and the --animate
GIF, for the Panda on the shipped MotionBenchMaker problems.

Each problem's route is the straight joint-space segment from its start to its goal at 200 configurations (as
many as a result's ``joint_path``; what is drawn costs the same whether the route is free or not). Timed: the
link hulls (once per robot), ``draw_arm_route`` with the default 6 poses, and saving the PNG at 110 dpi (as
``curveplan run`` saves a 3-D path.png); the GIF (60 frames, 80 dpi) for the first problem given.

    python benchmarks/arm_figures.py [--problems box/0001 ...] [--gif-problems box/0001] [--figure out.png]

``--figure`` draws the documentation's figure instead: box/0001's route planned by the batched RRT-Connect and
shortcuts (seed 0, the search's sphere model with 5 mm clearance), verified by the fcl mesh verifier, drawn
at 200 configurations along it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import matplotlib
import numpy as np

from curveplan_builtins.manipulator.drawing import draw_arm_route, link_hulls, write_arm_animation
from curveplan_builtins.manipulator.mesh_verifier import MeshVerifier
from curveplan_builtins.manipulator.moveit_scene import read_request, read_scene
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.manipulator.rrt_connect import rrt_connect, shortcut
from curveplan_builtins.manipulator.sphere_model import SphereCollisionModel
from curveplan_builtins.robots import builtin_problems

matplotlib.use("Agg")

SAMPLES = 200


def _dense(path: np.ndarray, samples: int = SAMPLES) -> np.ndarray:
    """*samples* configurations evenly spaced in joint-space arc length along the polyline *path*."""
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    at = np.linspace(0.0, cum[-1], samples)
    return np.stack([np.interp(at, cum, path[:, j]) for j in range(path.shape[1])], axis=1)


def _ends(robot: RobotModel, problem) -> tuple[np.ndarray, np.ndarray]:
    request = read_request(problem.request)
    names = robot.kinematics.joint_names
    return request.start_configuration(names), request.goal_configuration(names)


def timings(labels: list[str] | None, gif_labels: list[str]) -> None:
    robot = RobotModel.builtin("panda")
    t = time.perf_counter()
    hulls = link_hulls(robot)
    print(f"link hulls: {len(hulls)} elements, {sum(len(h.faces) for h in hulls)} triangles, "
          f"{time.perf_counter() - t:.2f} s (once per robot)")
    print("| problem | shapes | draw s | save PNG s | total s | PNG kB |")
    print("|---|---|---|---|---|---|")
    totals = []
    folder = tempfile.mkdtemp(prefix="arm_figures.")
    for problem in builtin_problems("panda"):
        if labels and problem.label not in labels:
            continue
        shapes = read_scene(problem.scene).shapes
        start, goal = _ends(robot, problem)
        route = _dense(np.stack([start, goal]))
        t0 = time.perf_counter()
        fig = draw_arm_route(robot, shapes, route, title=problem.label)
        t1 = time.perf_counter()
        out = os.path.join(folder, problem.label.replace("/", "_") + ".png")
        fig.savefig(out, dpi=110)
        t2 = time.perf_counter()
        totals.append(t2 - t0)
        print(f"| {problem.label} | {len(shapes)} | {t1 - t0:.2f} | {t2 - t1:.2f} | {t2 - t0:.2f} | "
              f"{os.path.getsize(out) / 1e3:.0f} |")
    if totals:
        print(f"median total {statistics.median(totals):.2f} s, largest {max(totals):.2f} s (figures in {folder})")
    for label in gif_labels:
        problem = next(p for p in builtin_problems("panda") if p.label == label)
        start, goal = _ends(robot, problem)
        out = os.path.join(folder, label.replace("/", "_") + ".gif")
        t0 = time.perf_counter()
        frames = write_arm_animation(robot, read_scene(problem.scene).shapes, _dense(np.stack([start, goal])), out)
        took = time.perf_counter() - t0
        print(f"GIF {label}: {frames} frames in {took:.1f} s ({took / frames:.2f} s a frame), "
              f"{os.path.getsize(out) / 1e6:.2f} MB")


def documentation_figure(path: str) -> None:
    robot = RobotModel.builtin("panda")
    problem = next(p for p in builtin_problems("panda") if p.label == "box/0001")
    scene = read_scene(problem.scene)
    start, goal = _ends(robot, problem)
    model = SphereCollisionModel(robot, scene.shapes, scene.allowed_pairs, clearance=0.005)
    rng = np.random.default_rng(0)
    result = rrt_connect(model, start, goal, rng)
    assert result.path is not None, "no route found"
    route = _dense(shortcut(result.path, model, rng))
    verdict = MeshVerifier(robot, scene.shapes, tau=0.002, allowed_pairs=scene.allowed_pairs).verify(route)
    print(f"box/0001: route verified by the meshes: {verdict.ok} ({verdict.poses} poses)")
    fig = draw_arm_route(robot, scene.shapes, route, label="end effector (RRT-Connect + shortcuts)",
                         title="box/0001: the Panda at 6 poses along its route")
    fig.set_size_inches(6.4, 5.6)
    fig.savefig(path, dpi=80)
    print(f"wrote {path} ({os.path.getsize(path) / 1e3:.0f} kB)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", nargs="*", metavar="FAMILY/NNNN", help="default: all 14")
    parser.add_argument("--gif-problems", nargs="*", default=["box/0001"], metavar="FAMILY/NNNN")
    parser.add_argument("--figure", metavar="PNG", help="draw the documentation's figure into PNG instead")
    args = parser.parse_args()
    if args.figure:
        documentation_figure(args.figure)
    else:
        timings(args.problems, args.gif_problems)


if __name__ == "__main__":
    main()
