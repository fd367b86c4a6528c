"""What each cell found: per scenario one figure, a panel per cell with its best and its median route drawn
among the obstacles (report.md's "Routes").

The routes are drawn from what runs.jsonl already holds: each run's decision variables (``params``), sampled
densely through the cell's path family (the cell's problem, built from its resolved config as the run's was),
so no run stores its sampled points. A 3-D scenario is drawn in the top view of :mod:`curveplan.plotting`
(footprints shaded by height, the routes' heights written along them); a scenario of another dimension (a
robot's joint space) is not drawn.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..problem import RouteProblem
from .names import slug
from .result import StudyResult
from .stats import groups, success

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["picks", "routes_figure", "write_route_figures", "routes_markdown"]

#: Panels per row of a routes figure.
COLUMNS = 3


def picks(runs: Sequence[Mapping[str, Any]]) -> list[tuple[str, Mapping[str, Any]]]:
    """The runs to draw of one cell: ``[("best", run), ("median", run)]``, the successful runs (feasible, not
    failing verification, :func:`curveplan.studies.success`) of lowest and of median ratio (the lower median,
    ties by seed); one ``("best = median", run)`` when they are the same run, none when no run succeeded."""
    ok = sorted((r for r in runs if success(r) and r["ratio"] is not None and r["params"] is not None),
                key=lambda r: (r["ratio"], r["seed"]))
    if not ok:
        return []
    best, median = ok[0], ok[(len(ok) - 1) // 2]
    return [("best = median", best)] if best is median else [("best", best), ("median", median)]


def routes_figure(scenario: str, cells: Mapping[str, Sequence[Mapping[str, Any]]],
                  problems: Mapping[str, RouteProblem]) -> Figure:
    """The figure of *scenario*: per cell (label -> its records, in order) a panel with the obstacles, the
    shortest polyline (the lower bound) and the cell's :func:`picks`, each labelled with its seed and ratio;
    a route that could not be verified (``verified`` null) is drawn dashed. *problems*: each cell's problem
    (its family samples the routes)."""
    from ..plotting import draw_route, draw_scene, figure  # here: matplotlib costs about a second to import

    columns = min(COLUMNS, len(cells))
    rows = math.ceil(len(cells) / columns)
    fig = figure(4.6 * columns, 4.4 * rows + 0.4)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax, (label, runs) in zip(axes, cells.items()):
        problem = problems[label]
        draw_scene(ax, problem.scenario)
        shortest = problem.shortest.polyline
        if shortest is not None:
            ax.plot(shortest[:, 0], shortest[:, 1], color="0.55", lw=1, ls=":", label="lower bound")
        chosen = picks(runs)
        for k, (which, run) in enumerate(chosen):
            verified = run["verified"] is not None
            text = f"{which}: seed {run['seed']}, ratio {run['ratio']:.4f}" + ("" if verified else " (not verified)")
            draw_route(ax, problem.family, np.asarray(run["params"], dtype=float), f"C{k}", text,
                       dashed=not verified)
        successes = sum(success(r) for r in runs)
        ax.set_title(f"{label}: {successes}/{len(runs)} successful" + ("" if chosen else ", nothing to draw"),
                     fontsize="medium")
        ax.legend(loc="best", fontsize="x-small")
    for ax in axes[len(cells):]:
        ax.set_axis_off()
    fig.suptitle(f"{scenario}: each cell's best and median route (by ratio, successful runs)")
    return fig


def write_route_figures(result: StudyResult, folder: Path) -> dict[str, str]:
    """Draw :func:`routes_figure` of each 2-D and 3-D scenario of *result* into *folder* as
    ``<scenario>-routes.png``; ``{scenario: file name}``."""
    cells = {(cell.scenario, cell.label): cell for cell in result.study.cells}
    out: dict[str, str] = {}
    for scenario, by_label in groups(result.records).items():
        problems = {label: cells[(scenario, label)].problem() for label in by_label}
        if any(p.scenario.dim not in (2, 3) for p in problems.values()):
            continue
        name = f"{slug(scenario)}-routes.png"
        routes_figure(scenario, by_label, problems).savefig(folder / name, dpi=100)
        out[scenario] = name
    return out


def routes_markdown(names: Mapping[str, str]) -> str:
    """report.md's "Routes" section for the figures *names* (``{scenario: file name}``); empty without any."""
    if not names:
        return ""
    lines = ["## Routes", "",
             "Per scenario, each cell's best and median route: of its successful runs, the one of lowest ratio "
             "and the one of median ratio (the lower median), labelled with its seed and ratio; the dotted line is "
             "the shortest polyline, the lower bound. A route that could not be verified is dashed.", ""]
    for scenario, name in names.items():
        lines += [f"### {scenario}", "", f"![{name}]({name})", ""]
    return "\n".join(lines)
