"""Figures of a report: the routes among the obstacles (the paper's Fig. 12b) and the fitness per iteration
(Fig. 12a). Uses matplotlib's object API (no pyplot), so nothing global is touched."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

from .problem import RouteProblem
from .run import RunResult

__all__ = ["plot_routes", "plot_convergence"]


def plot_routes(problem: RouteProblem, runs: Sequence[RunResult], path: str | os.PathLike[str]) -> None:
    """Draw the obstacles, start, goal, each run's best route and its control polygon into *path* (PNG)."""
    scenario = problem.scenario
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.add_subplot()
    tolerance = 1e-3 * scenario.extent
    for ob in scenario.obstacles:
        ax.add_patch(PolygonPatch(ob.outline(tolerance), closed=True, facecolor="0.75", edgecolor="0.3"))
    t = np.linspace(0.0, 1.0, max(problem.family.samples, 400))
    for k, run in enumerate(runs):
        if run.result.x is None:
            continue
        color = f"C{k}"
        route = problem.family.points(run.result.x, t)[0]
        ok = "feasible" if run.result.success else "collides"
        ax.plot(route[:, 0], route[:, 1], color=color, lw=2,
                label=f"{run.optimizer}: L = {1.0 / run.result.fun:.4f} ({ok})" if run.result.fun > 0
                else f"{run.optimizer}: no feasible route")
        if run.control_points is not None:
            cp = run.control_points
            ax.plot(cp[:, 0], cp[:, 1], color=color, lw=0.8, ls="--", marker="o", ms=4)
    ax.plot(*scenario.start, "ks", ms=7)
    ax.plot(*scenario.goal, "k*", ms=11)
    ax.annotate("start", scenario.start, textcoords="offset points", xytext=(6, -12))
    ax.annotate("goal", scenario.goal, textcoords="offset points", xytext=(6, 4))
    xmin, xmax, ymin, ymax = scenario.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{scenario.name}: {problem.family.name} routes")
    ax.legend(loc="best", fontsize="small")
    fig.savefig(path, dpi=120)


def plot_convergence(runs: Sequence[RunResult], path: str | os.PathLike[str]) -> None:
    """Draw each run's best fitness after each iteration (iteration 0: the initial population) into *path*."""
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    for k, run in enumerate(runs):
        history = np.asarray(run.result.history, dtype=float)
        ax.plot(np.arange(history.size), history, color=f"C{k}", marker=".", label=run.optimizer)
    ax.set_xlabel("iteration")
    ax.set_ylabel("best fitness (1 / length)")
    ax.set_title("fitness evolution")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.savefig(path, dpi=120)
