"""A study's figures, one per question for the whole study (report.md's "Figures"), a row per scenario
(:mod:`.layout`): ratio.png, the box plots of each cell's ratio; anytime.png, the anytime curves
(:mod:`.anytime`); ecdf.png, the fixed-target ECDFs against evaluations. routes.png, what each cell found, is
:mod:`.routes`'. Each ``draw_*`` function draws one scenario into given axes, each ``*_figure`` function
lays them out for the study."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import anytime
from .bootstrap import study_rng
from .layout import cell_colors, rows_figure, shared_legend
from .result import StudyResult
from .stats import groups, success

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["curves", "draw_ratio", "ratio_figure", "draw_ecdf", "ecdf_figure", "write_figures"]

Scenarios = Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]]


def curves(runs: Sequence[Mapping[str, Any]], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per run, at each evaluation count of *grid*: the best ratio so far (inf before the first feasible
    route), whether a feasible route was found, and that best fitness: arrays (runs, len(grid))."""
    ratio = np.full((len(runs), grid.size), np.inf)
    feasible = np.zeros((len(runs), grid.size), dtype=bool)
    for i, r in enumerate(runs):
        for nfev, _, value, *_ in r["evaluation_history"]:
            if value is not None:
                ratio[i, grid >= nfev] = np.minimum(ratio[i, grid >= nfev], value)
        first = r["first_feasible_evaluation"]
        if first is not None:
            feasible[i, grid >= first] = True
    return ratio, feasible, grid


def draw_ratio(ax: Axes, scenario: str, cells: Mapping[str, Sequence[Mapping[str, Any]]]) -> None:
    """Box plots on *ax* of the ratio of the successful runs of each cell (label -> its records) of
    *scenario*, each tick labelled with its cell and "k/n successful" (as Planner Arena does): a box of 2 runs
    out of 10 is not hidden behind one of 10 out of 10."""
    data = [[r["ratio"] for r in runs if success(r) and r["ratio"] is not None] for runs in cells.values()]
    ticks = [f"{label}\n{sum(success(r) for r in runs)}/{len(runs)} successful"
             for label, runs in cells.items()]
    ax.boxplot([d if d else [np.nan] for d in data], tick_labels=ticks)
    ax.set_ylabel("ratio = length / lower bound")
    ax.set_title(f"{scenario}: ratio of the successful runs")
    ax.tick_params(axis="x", labelrotation=30)


def ratio_figure(scenarios: Scenarios) -> Figure:
    """ratio.png: a panel of :func:`draw_ratio` per scenario of *scenarios* (scenario -> label -> its
    records), one above the other."""
    widest = max((len(cells) for cells in scenarios.values()), default=1)
    fig, panels = rows_figure(len(scenarios), 1, max(5.0, 0.9 * widest + 2), 4.0)
    for ax, (scenario, cells) in zip(panels[:, 0], scenarios.items()):
        draw_ratio(ax, scenario, cells)
    return fig


def draw_ecdf(axes: Sequence[Axes], scenario: str, cells: Mapping[str, Sequence[Mapping[str, Any]]],
              targets: Sequence[float], colors: Mapping[str, str]) -> None:
    """*scenario*'s fixed-target ECDFs against evaluations on *axes* (1 + len(*targets*)): the share of each
    cell's runs with a feasible route, then for each target the share verified with a ratio at most it
    (:func:`.anytime.best_ratio`: runs that failed verification reach none), a line per cell in its colour of
    *colors*."""
    top = max(max(r["evaluations"] for r in runs) for runs in cells.values())
    grid = np.unique(np.linspace(1, max(top, 1), 200).round().astype(int))
    feas_ax, *target_axes = axes
    for label, runs in cells.items():
        _, feasible, _ = curves(runs, grid)
        ratio = anytime.best_ratio(runs, "evaluations", grid)
        color = colors[label]
        feas_ax.step(grid, feasible.mean(axis=0), where="post", color=color, label=label)
        for ax, target in zip(target_axes, targets):
            ax.step(grid, (ratio <= target).mean(axis=0), where="post", color=color, label=label)
    feas_ax.set_title(f"{scenario}: share of runs with a feasible route", fontsize="medium")
    for ax, target in zip(target_axes, targets):
        ax.set_title(f"{scenario}: share of runs verified with ratio <= {target:g}", fontsize="medium")
    for ax in (feas_ax, *target_axes):
        ax.set_xlabel("evaluations")
        ax.set_ylim(-0.02, 1.02)
    feas_ax.set_ylabel("share of runs (ECDF)")


def ecdf_figure(scenarios: Scenarios, targets: Sequence[float]) -> Figure:
    """ecdf.png: a row of :func:`draw_ecdf` per scenario of *scenarios* (scenario -> label -> its records),
    each cell in its colour throughout, one legend."""
    fig, panels = rows_figure(len(scenarios), 1 + len(targets), 5.5, 4.0, extra_width=2.0, extra_height=0.3,
                              sharey="row")
    colors = cell_colors(scenarios)
    for row, (scenario, cells) in zip(panels, scenarios.items()):
        draw_ecdf(row, scenario, cells, targets, colors)
    shared_legend(fig, panels[:, 0], fontsize="small")
    fig.suptitle("fixed-target ECDF")
    return fig


def write_figures(result: StudyResult, folder: Path) -> list[str]:
    """Draw ratio.png, anytime.png and ecdf.png of *result* into *folder*; their file names, in that order."""
    scenarios = groups(result.records)
    figures = {"ratio.png": ratio_figure(scenarios),
               "anytime.png": anytime.anytime_figure(scenarios, result.study.targets, study_rng(result.study.seeds)),
               "ecdf.png": ecdf_figure(scenarios, result.study.targets)}
    for name, fig in figures.items():
        fig.savefig(folder / name, dpi=110)
    return list(figures)
