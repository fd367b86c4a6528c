"""What each cell found: routes.png, a row per scenario, a panel per cell with its best and its median route
drawn among the obstacles (report.md's "Routes").

The routes are drawn from what runs.jsonl already holds: each run's decision variables (``params``), sampled
densely through the cell's path family (the cell's problem, built from its resolved config as the run's was),
so no run stores its sampled points. A 3-D scenario is drawn in the top view of :mod:`curveplan.plotting`
(footprints shaded by height, the routes' heights written along them); a scenario of another dimension (a
robot's joint space) is not drawn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..problem import RouteProblem
from .layout import rows_figure
from .result import StudyResult
from .stats import groups, success

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["picks", "draw_routes", "routes_figure", "write_route_figure", "routes_markdown"]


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


def draw_routes(axes: Sequence[Axes], scenario: str, cells: Mapping[str, Sequence[Mapping[str, Any]]],
                problems: Mapping[str, RouteProblem]) -> None:
    """*scenario*'s routes on *axes*, a panel per cell (label -> its records, in order): the obstacles, the
    shortest polyline (the lower bound) and the cell's :func:`picks`, each labelled with its seed and ratio;
    a route that could not be verified (``verified`` null) is drawn dashed. *problems*: each cell's problem
    (its family samples the routes)."""
    from ..plotting import draw_route, draw_scene  # here: matplotlib costs about a second to import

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
        ax.set_title(f"{scenario}\n{label}: {successes}/{len(runs)} successful"
                     + ("" if chosen else ", nothing to draw"), fontsize="medium")
        ax.legend(loc="best", fontsize="x-small")


def routes_figure(scenarios: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]],
                  problems: Mapping[str, Mapping[str, RouteProblem]]) -> Figure:
    """routes.png: a row of :func:`draw_routes` per scenario of *scenarios* (scenario -> label -> its records),
    a panel per cell; *problems*: scenario -> label -> the cell's problem. A row of fewer cells than the
    widest leaves its last panels blank."""
    columns = max((len(cells) for cells in scenarios.values()), default=1)
    fig, axes = rows_figure(len(scenarios), columns, 4.6, 4.4, extra_height=0.4)
    for row, (scenario, cells) in zip(axes, scenarios.items()):
        draw_routes(row, scenario, cells, problems[scenario])
        for ax in row[len(cells):]:
            ax.set_axis_off()
    fig.suptitle("each cell's best and median route (by ratio, successful runs)")
    return fig


def write_route_figure(result: StudyResult, folder: Path) -> str | None:
    """Draw :func:`routes_figure` of the 2-D and 3-D scenarios of *result* into *folder* as routes.png; its
    file name, or None when no scenario is 2-D or 3-D."""
    cells = {(cell.scenario, cell.label): cell for cell in result.study.cells}
    scenarios: dict[str, Mapping[str, Sequence[Mapping[str, Any]]]] = {}
    problems: dict[str, dict[str, RouteProblem]] = {}
    for scenario, by_label in groups(result.records).items():
        built = {label: cells[(scenario, label)].problem() for label in by_label}
        if all(p.scenario.dim in (2, 3) for p in built.values()):
            scenarios[scenario], problems[scenario] = by_label, built
    if not scenarios:
        return None
    routes_figure(scenarios, problems).savefig(folder / "routes.png", dpi=100)
    return "routes.png"


def routes_markdown(name: str | None) -> str:
    """report.md's "Routes" section for the figure *name* (:func:`write_route_figure`'s); empty without it."""
    if name is None:
        return ""
    lines = ["## Routes", "",
             "A row per scenario, each cell's best and median route: of its successful runs, the one of lowest "
             "ratio and the one of median ratio (the lower median), labelled with its seed and ratio; the dotted "
             "line is the shortest polyline, the lower bound. A route that could not be verified is dashed. "
             "Scenarios of more than three dimensions are not drawn.", "",
             f"![{name}]({name})", ""]
    return "\n".join(lines)
