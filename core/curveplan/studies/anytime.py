"""A study against time: each cell's best verified ratio against evaluations and against wall time (the
anytime curves: median and a bootstrap 95% band, :mod:`.bootstrap`) and the time each cell takes to reach
each target ratio (``[study] targets``: targets.csv and report.md).

A run's curve is its ``evaluation_history`` (``[evaluations, best fitness, best ratio, seconds]`` rows, the
seconds on the run's whole clock, :class:`curveplan.RunResult`). The history's ratio is the search's best
route feasible by the configured test, which the final verification re-checks only for the run's best route.
So a run counts here only when it succeeded (:func:`~curveplan.studies.stats.success`: its final route is
feasible and did not fail verification); a run whose final route failed verification, or that found none,
never reaches a ratio (``inf`` throughout), and does not reach a target. This is conservative: some of a
failed run's earlier routes may have been sound, but none of them was verified.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .bootstrap import MIN_RUNS, median_interval
from .layout import cell_colors, rows_figure, shared_legend
from .stats import groups, success

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["AXES", "TARGET_COLUMNS", "grid", "best_ratio", "bands", "time_to_target", "target_rows",
           "draw_anytime", "anytime_figure"]

#: The two clocks a curve runs against: the history's column of each, and how an axis names it.
AXES = {"evaluations": (0, "evaluations"), "seconds": (3, "wall time (s since the run started, setup included)")}

#: targets.csv's columns, in order.
TARGET_COLUMNS = ("scenario", "label", "target", "runs", "reached", "reached_rate", "evaluations_median",
                  "seconds_median")

#: Points of a curve's common grid.
_POINTS = 200


def grid(runs: Sequence[Mapping[str, Any]], axis: str) -> np.ndarray:
    """The common grid of *axis* for *runs* (a scenario's, so that its cells are drawn alike): 200 points
    up to the last value any run's history reached; evaluations: whole numbers from 1, evenly spaced;
    seconds: from the earliest history time, evenly spaced on a log scale (a run's first batch may come after
    a second of setup, another's after milliseconds)."""
    column = AXES[axis][0]
    values = [float(row[column]) for r in runs for row in r["evaluation_history"]]
    if axis == "evaluations":
        top = max(values, default=1.0)
        return np.unique(np.linspace(1, max(top, 1.0), _POINTS).round().astype(int))
    low = max(min(values, default=1e-3), 1e-6)
    return np.geomspace(low, max(max(values, default=1.0), low), _POINTS)


def best_ratio(runs: Sequence[Mapping[str, Any]], axis: str, at: np.ndarray) -> np.ndarray:
    """Each run's best ratio by each point of *at* on *axis*: (runs, len(at)), ``inf`` before the run's first
    feasible route and throughout for a run that did not succeed (module docstring)."""
    column = AXES[axis][0]
    at = np.asarray(at, dtype=float)
    out = np.full((len(runs), at.size), np.inf)
    for i, r in enumerate(runs):
        if not success(r):
            continue
        rows = [(float(row[column]), row[2]) for row in r["evaluation_history"] if row[2] is not None]
        if not rows:
            continue
        when, ratio = np.array(rows).T
        best = np.minimum.accumulate(ratio)
        index = np.searchsorted(when, at, side="right") - 1  # the last row at or before each point
        out[i] = np.where(index >= 0, best[np.maximum(index, 0)], np.inf)
    return out


def bands(runs: Sequence[Mapping[str, Any]], axis: str, at: np.ndarray, rng: np.random.Generator,
          ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The median of :func:`best_ratio` over *runs* at each point of *at*, and its percentile bootstrap 95%
    band (None for fewer than :data:`~.bootstrap.MIN_RUNS` runs)."""
    return median_interval(best_ratio(runs, axis, at), rng)


def time_to_target(record: Mapping[str, Any], target: float) -> tuple[int, float] | None:
    """The evaluations and seconds at which the run's best ratio first was at most *target*: the first history
    row that reached it; None when it never did or the run did not succeed."""
    if not success(record):
        return None
    for row in record["evaluation_history"]:
        if row[2] is not None and row[2] <= target:
            return int(row[0]), float(row[3])
    return None


def target_rows(records: Sequence[Mapping[str, Any]], targets: Sequence[float]) -> list[dict[str, Any]]:
    """targets.csv's rows: per scenario, cell and target, the runs, how many reached the target (succeeded and
    got a ratio at most it), that share, and the median evaluations and seconds to reach it over the runs that
    did (empty when none did)."""
    rows = []
    for scenario, cells in groups(records).items():
        for label, runs in cells.items():
            for target in targets:
                hits = [t for t in (time_to_target(r, target) for r in runs) if t is not None]
                rows.append({"scenario": scenario, "label": label, "target": float(target), "runs": len(runs),
                             "reached": len(hits), "reached_rate": len(hits) / len(runs),
                             "evaluations_median": float(np.median([h[0] for h in hits])) if hits else None,
                             "seconds_median": float(np.median([h[1] for h in hits])) if hits else None})
    return rows


def draw_anytime(panels: Sequence[Axes], scenario: str, cells: Mapping[str, Sequence[Mapping[str, Any]]],
                 targets: Sequence[float], rng: np.random.Generator, colors: Mapping[str, str]) -> None:
    """*scenario*'s anytime curves on *panels* (two axes: against evaluations, against wall time), a line per
    cell (label -> its records) in its colour of *colors*: the median best verified ratio and its bootstrap
    95% band; the targets as dotted lines. A cell of fewer than :data:`~.bootstrap.MIN_RUNS` runs has no band
    (its legend label says so); a band whose top is unbounded (some resampled medians had reached no ratio
    yet) is drawn up to the panel's top edge."""
    every = [r for runs in cells.values() for r in runs]
    for ax, axis in zip(panels, AXES):
        at = grid(every, axis)
        drawn = []
        for label, runs in cells.items():
            median, low, high = bands(runs, axis, at, rng)
            drawn.append((colors[label], label, len(runs), median, low, high))
        finite = [v for *_, m, lo, hi in drawn for part in (m, lo, hi) if part is not None
                  for v in part[np.isfinite(part)]]
        top = max(finite, default=2.0)
        for color, label, n, median, low, high in drawn:
            shown = np.where(np.isfinite(median), median, np.nan)
            note = f" ({n} runs: no band, needs {MIN_RUNS})" if low is None else f" ({n} runs)"
            ax.plot(at, shown, color=color, label=label + note, drawstyle="steps-post")
            if low is not None and high is not None:
                lo = np.where(np.isfinite(low), low, np.nan)
                ax.fill_between(at, lo, np.minimum(high, top), color=color, alpha=0.2, linewidth=0, step="post")
        for target in targets:
            ax.axhline(target, color="0.5", linestyle=":", linewidth=1)
        ax.set_xlabel(AXES[axis][1])
        ax.set_title(scenario, fontsize="medium")
        if axis == "seconds":
            ax.set_xscale("log")
        # the grid's span, drawn or not (a panel of runs that reached nothing has no data to scale by)
        left, right = float(at[0]), float(at[-1])
        if right <= left:
            left, right = (left / 2, left * 2) if axis == "seconds" else (left - 0.5, left + 0.5)
        ax.set_xlim(left, right)
    panels[0].set_ylabel("best verified ratio so far\n(median, bootstrap 95% band)")


def anytime_figure(scenarios: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]], targets: Sequence[float],
                   rng: np.random.Generator) -> Figure:
    """The study's anytime curves (anytime.png): a row per scenario of *scenarios* (scenario -> label -> its
    records, :func:`~curveplan.studies.stats.groups`), its two panels :func:`draw_anytime`'s, each cell in
    its colour throughout (:func:`~.layout.cell_colors`) and one legend. *rng* draws the bands, the
    scenarios' in order."""
    fig, panels = rows_figure(len(scenarios), 2, 6.0, 4.5, extra_width=2.5, extra_height=0.3, sharey="row")
    colors = cell_colors(scenarios)
    for row, (scenario, cells) in zip(panels, scenarios.items()):
        draw_anytime(row, scenario, cells, targets, rng, colors)
    shared_legend(fig, panels[:, 0], fontsize="small")
    fig.suptitle("anytime curves (runs that failed verification count as reaching no ratio; dotted: targets)",
                 fontsize="medium")
    return fig
