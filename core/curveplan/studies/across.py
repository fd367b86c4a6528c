"""A study's cells compared across its scenes (scenarios, or a map's queries): what each cell does over all of
them, as the benchmarking tools of the field aggregate (docs/studies.md, "Across scenes").

A cell here is a study cell without its scenario: its label (the variant and the grid point), run on every
scene. The scenes are the blocks.

- **The per-scene measure** of a cell is the median, over its runs (seeds) on that scene, of the *length* of
  each run's verified route, a failed run (:func:`~curveplan.studies.stats.success` false) counting as
  infinity (``np.median``: with an even number of runs the mean of the two middle ones, so the measure is
  finite when more than half of the runs succeed). On one scene the ratio of two cells' lengths equals the
  ratio of their ratios (length / the scene's lower bound), so this is the median verified ratio's order and
  performance ratios without needing a bound.
- **The performance profile** (Dolan and More 2002): on each scene, each cell's measure divided by the best
  cell's there (infinity where the cell fails, and for every cell on a scene no cell solves); rho(tau) is the
  share of scenes on which the cell is within a factor tau of the best. rho(1) is the share of scenes on
  which the cell is best (ties count for both), rho(inf) the share it solves.
- **The ECDF of (scene, target) pairs** (COCO's and IOHanalyzer's runtime ECDF): for each ratio target and
  scene, the share of the cell's runs that reached ``ratio <= target`` within a budget of evaluations (or
  seconds), averaged over the (scene, target) pairs. A run reaches a target when its reported, verified
  route does (a failed run reaches none), at the first ``evaluation_history`` row whose best ratio is at or
  below the target (the run's last evaluation, or its whole time, when only the final polish got there).
  Time is a row's fourth element (seconds since the run started); records whose rows have three elements
  carry no time, and then no time ECDF is drawn.
- **Ranks**: on each scene the cells are ranked by their measure (``scipy.stats.rankdata``, rank 1 the
  shortest, ties and cells failing together sharing the average rank) and the ranks averaged over scenes;
  the Friedman test (``scipy.stats.friedmanchisquare``) asks whether any cell ranks differently. The post-hoc
  test is the one Demsar (2006, JMLR 7, section 3.2.2) gives for the Friedman test: for cells i and j,
  z = (R_i - R_j) / sqrt(k (k + 1) / (6 N)) (k cells, N scenes, R the average ranks), two-sided p from the
  normal distribution, against a control cell (``[study] posthoc = "control"``, ``control = "<label>"``: k - 1
  comparisons) or between all pairs (``posthoc = "all"``, k (k - 1) / 2; Garcia and Herrera 2008), the
  p-values Holm-adjusted over those comparisons (:func:`~curveplan.studies.stats.holm`). It rests on the
  ranks alone, as the Friedman test does, so failures need no made-up score. The z-test is written here:
  scipy has no post-hoc test for Friedman.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ..output import cell_text as _fmt
from ..output import csv_text, write_atomic
from .stats import groups, holm, success, wilson

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["SceneTable", "scene_table", "performance_profile", "Ecdf", "ecdfs", "has_times", "hit",
           "friedman_across", "posthoc_tests", "summary_across", "profile_figure", "ecdf_figure", "ranks_figure",
           "write_across", "ACROSS_SUMMARY_COLUMNS", "ACROSS_TEST_COLUMNS", "ACROSS_RANK_COLUMNS"]

Axis = Literal["evaluations", "seconds"]

#: across-summary.csv's columns.
ACROSS_SUMMARY_COLUMNS = ("label", "scenes", "runs", "successes", "success_rate", "success_low", "success_high",
                          "ratio_median", "ratio_iqr", "scenes_solved", "scenes_best", "average_rank")
#: across-tests.csv's columns: one Friedman row, then the post-hoc comparisons.
ACROSS_TEST_COLUMNS = ("test", "a", "b", "scenes", "cells", "statistic", "p", "p_holm", "rank_a", "rank_b")
#: across-ranks.csv's columns.
ACROSS_RANK_COLUMNS = ("label", "average_rank", "scenes")


@dataclasses.dataclass(frozen=True)
class SceneTable:
    """Each cell's per-scene measure (the module docstring): the median verified length, failures infinite.

    :ivar scenes: the scenes on which every cell ran, in the study's order.
    :ivar labels: the cells, in the study's order.
    :ivar measure: (scenes, cells).
    """

    scenes: tuple[str, ...]
    labels: tuple[str, ...]
    measure: np.ndarray

    def ratios(self) -> np.ndarray:
        """Performance ratios (scenes, cells): each measure over its scene's best; infinity where the cell
        fails, and on a scene no cell solves."""
        best = self.measure.min(axis=1, keepdims=True) if self.measure.size else self.measure
        with np.errstate(invalid="ignore"):
            ratios = self.measure / best
        return np.where(np.isfinite(best) & np.isfinite(self.measure), ratios, np.inf)

    def ranks(self) -> np.ndarray:
        """Each cell's rank on each scene (scenes, cells): 1 the shortest, ties the average rank."""
        from scipy import stats  # here: scipy.stats costs about a second to import

        return np.asarray(stats.rankdata(self.measure, axis=1), dtype=float).reshape(self.measure.shape)

    def average_ranks(self) -> np.ndarray:
        """The ranks averaged over the scenes (cells,)."""
        return self.ranks().mean(axis=0)


def _length(record: Mapping[str, Any]) -> float:
    return float(record["length"]) if success(record) and record["length"] is not None else math.inf


def scene_table(records: Sequence[Mapping[str, Any]]) -> SceneTable:
    """The per-scene measure of every cell, over the scenes on which every cell ran."""
    table = groups(records)
    labels = tuple(dict.fromkeys(label for cells in table.values() for label in cells))
    scenes = tuple(s for s, cells in table.items() if all(label in cells for label in labels))
    measure = np.array([[np.median([_length(r) for r in table[s][label]]) for label in labels] for s in scenes],
                       dtype=float).reshape(len(scenes), len(labels))
    return SceneTable(scenes=scenes, labels=labels, measure=measure)


def performance_profile(ratios: np.ndarray, taus: np.ndarray | Sequence[float]) -> np.ndarray:
    """rho(tau) (cells, taus): the share of scenes (rows of *ratios*) on which each cell's performance ratio
    is at most tau."""
    ratios = np.asarray(ratios, dtype=float)
    taus = np.asarray(taus, dtype=float)
    if ratios.shape[0] == 0:
        return np.zeros((ratios.shape[1], taus.size))
    return (ratios[:, :, None] <= taus[None, None, :]).mean(axis=0)


def has_times(records: Sequence[Mapping[str, Any]]) -> bool:
    """Whether every ``evaluation_history`` row carries its time (a fourth element)."""
    return bool(records) and all(r["evaluation_history"] and all(len(row) >= 4 for row in r["evaluation_history"])
                                 for r in records)


def hit(record: Mapping[str, Any], target: float, axis: Axis = "evaluations") -> float | None:
    """The evaluations (or seconds) at which the run reached ``ratio <= target``; None when its reported,
    verified route does not reach it."""
    if not success(record) or record["ratio"] is None or record["ratio"] > target:
        return None
    for row in record["evaluation_history"]:
        if row[2] is not None and row[2] <= target:
            return float(row[0] if axis == "evaluations" else row[3])
    return float(record["evaluations"] if axis == "evaluations" else record["seconds"])


@dataclasses.dataclass(frozen=True)
class Ecdf:
    """One cell's ECDF over (scene, target) pairs: a step function of the budget.

    :ivar label: the cell.
    :ivar pairs: the number of (scene, target) pairs.
    :ivar points: the budgets at which a (scene, target, run) was reached, sorted.
    :ivar weights: each one's share: 1 / (pairs x that scene's runs).
    """

    label: str
    pairs: int
    points: np.ndarray
    weights: np.ndarray

    def __call__(self, budget: float | np.ndarray) -> np.ndarray:
        """The share of (scene, target) pairs reached within *budget* (runs of a pair counted in shares)."""
        cumulative = np.concatenate([[0.0], np.cumsum(self.weights)])
        return cumulative[np.searchsorted(self.points, budget, side="right")]

    @property
    def final(self) -> float:
        """The share reached at the end of the runs."""
        return float(self.weights.sum())


def ecdfs(records: Sequence[Mapping[str, Any]], targets: Sequence[float], axis: Axis = "evaluations"
          ) -> dict[str, Ecdf]:
    """Each cell's ECDF of (scene, target) pairs against *axis* (the module docstring).

    :raises ValueError: for ``axis="seconds"`` when the records carry no time (:func:`has_times`)."""
    if axis == "seconds" and not has_times(records):
        raise ValueError("the records' evaluation_history rows carry no time")
    if not targets:
        raise ValueError("no targets")
    points: dict[str, list[float]] = {}
    weights: dict[str, list[float]] = {}
    pairs: dict[str, int] = {}
    for cells in groups(records).values():
        for label, runs in cells.items():
            pairs[label] = pairs.get(label, 0) + len(targets)
            for target in targets:
                reached = [h for h in (hit(r, target, axis) for r in runs) if h is not None]
                points.setdefault(label, []).extend(reached)
                weights.setdefault(label, []).extend([1.0 / len(runs)] * len(reached))
    out = {}
    for label, count in pairs.items():
        order = np.argsort(points[label], kind="stable")
        out[label] = Ecdf(label=label, pairs=count, points=np.asarray(points[label], dtype=float)[order],
                          weights=np.asarray(weights[label], dtype=float)[order] / count)
    return out


def friedman_across(table: SceneTable) -> dict[str, Any] | None:
    """across-tests.csv's Friedman row over the scenes (blocks) and cells; None with fewer than three cells
    or two scenes. Every scene a complete tie: statistic 0, p 1 (scipy would divide by zero)."""
    from scipy import stats  # here: scipy.stats costs about a second to import

    scenes, cells = table.measure.shape
    if cells < 3 or scenes < 2:
        return None
    if np.all(table.measure == table.measure[:, :1]):
        statistic, p = 0.0, 1.0
    else:
        res = stats.friedmanchisquare(*table.measure.T)
        statistic, p = float(res.statistic), float(res.pvalue)
    return {"test": "friedman", "a": "", "b": "", "scenes": scenes, "cells": cells, "statistic": statistic,
            "p": p, "p_holm": p, "rank_a": None, "rank_b": None}


def posthoc_tests(table: SceneTable, mode: Literal["all", "control"] = "all", control: str | None = None
                  ) -> list[dict[str, Any]]:
    """across-tests.csv's post-hoc rows (the module docstring): Demsar's z-test on average ranks between every
    pair of cells (*mode* ``"all"``) or every cell and *control* (``"control"``), Holm-adjusted over them.
    Empty with fewer than two cells or two scenes.

    :raises ValueError: *control* is not one of the table's labels (``mode="control"``)."""
    from scipy import stats  # here: scipy.stats costs about a second to import

    scenes, cells = table.measure.shape
    if mode == "control" and control not in table.labels:
        raise ValueError(f"the control {control!r} is not a cell; the cells: {', '.join(table.labels)}")
    if cells < 2 or scenes < 2:
        return []
    ranks = table.average_ranks()
    index = {label: i for i, label in enumerate(table.labels)}
    if mode == "control":
        assert control is not None
        pairs = [(index[control], j) for j in range(cells) if j != index[control]]
    else:
        pairs = [(i, j) for i in range(cells) for j in range(i + 1, cells)]
    se = math.sqrt(cells * (cells + 1) / (6.0 * scenes))
    rows = []
    for i, j in pairs:
        z = (ranks[i] - ranks[j]) / se
        rows.append({"test": f"rank z-test ({mode})", "a": table.labels[i], "b": table.labels[j], "scenes": scenes,
                     "cells": cells, "statistic": float(z), "p": float(2.0 * stats.norm.sf(abs(z))),
                     "rank_a": float(ranks[i]), "rank_b": float(ranks[j])})
    for row, adjusted in zip(rows, holm([r["p"] for r in rows])):
        row["p_holm"] = adjusted
    return rows


def summary_across(records: Sequence[Mapping[str, Any]], table: SceneTable) -> list[dict[str, Any]]:
    """across-summary.csv's rows, one per cell: its runs over every scene, successes with their Wilson 95%
    interval, median and IQR of the successful runs' ratio (pooled over the scenes), the scenes on which its
    measure is finite (solved) and on which it is the best (rho(1)), and its average rank."""
    ratios = table.ratios()
    ranks = table.average_ranks() if table.scenes else np.full(len(table.labels), np.nan)
    rows = []
    for c, label in enumerate(table.labels):
        runs = [r for r in records if r["label"] == label and r["scenario"] in table.scenes]
        ok = [float(r["ratio"]) for r in runs if success(r) and r["ratio"] is not None]
        successes = sum(success(r) for r in runs)
        low, high = wilson(successes, len(runs))
        q1, median, q3 = np.percentile(ok, [25, 50, 75]) if ok else (None, None, None)
        rows.append({"label": label, "scenes": len(table.scenes), "runs": len(runs), "successes": successes,
                     "success_rate": successes / len(runs) if runs else None, "success_low": low,
                     "success_high": high, "ratio_median": None if median is None else float(median),
                     "ratio_iqr": None if q1 is None else float(q3 - q1),
                     "scenes_solved": int(np.isfinite(table.measure[:, c]).sum()),
                     "scenes_best": int((ratios[:, c] <= 1.0).sum()), "average_rank": float(ranks[c])})
    return rows


def _step_axes(ax: Any, xlabel: str, title: str, log: bool = True) -> None:
    from matplotlib.ticker import FuncFormatter, NullFormatter

    if log:
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(xlabel)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title, fontsize="medium")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))


def profile_figure(table: SceneTable) -> Figure:
    """The performance profile: rho(tau) of every cell, tau on a log axis from 1 past the largest finite
    performance ratio."""
    from ..plotting import figure  # here: matplotlib costs about a second to import

    ratios = table.ratios()
    finite = ratios[np.isfinite(ratios)]
    top = max(float(finite.max()) * 1.1 if finite.size else 1.1, 1.1)
    taus = np.unique(np.concatenate([[1.0, top], finite]))
    fig = figure(8.5, 4.5)
    ax = fig.add_subplot()
    for c, (label, rho) in enumerate(zip(table.labels, performance_profile(ratios, taus))):
        ax.step(taus, rho, where="post", color=f"C{c % 10}", label=label)
    ax.set_ylabel("share of scenes within tau of the best")
    _step_axes(ax, "tau (cell's median verified length / the best cell's)",
               f"performance profile over {len(table.scenes)} scenes (failures: infinite)", log=top > 4)
    return fig


def ecdf_figure(curves: Mapping[str, Ecdf], targets: Sequence[float], axis: Axis, scenes: int,
                end: float | None = None) -> Figure:
    """The ECDF of (scene, target) pairs of every cell against evaluations or seconds, on a log axis drawn to
    *end* (the runs' largest budget; default past the last point reached)."""
    from ..plotting import figure  # here: matplotlib costs about a second to import

    reached = [e.points for e in curves.values() if e.points.size]
    low = min(float(p[0]) for p in reached) if reached else 1.0
    high = max(float(p[-1]) for p in reached) if reached else 10.0
    low = low if low > 0 else min((float(p[p > 0][0]) for p in reached if np.any(p > 0)), default=1e-3)
    fig = figure(8.5, 4.5)
    ax = fig.add_subplot()
    for c, (label, curve) in enumerate(curves.items()):  # exact steps: the curve at each of its points
        xs = np.unique(np.concatenate([[low / 1.5], curve.points[curve.points > 0], [max(end or 0.0, high * 1.05)]]))
        ax.step(xs, curve(xs), where="post", color=f"C{c % 10}", label=label)
    shown = ", ".join(f"{t:g}" for t in targets)
    ax.set_ylabel("share of (scene, target) pairs reached")
    _step_axes(ax, "evaluations" if axis == "evaluations" else "seconds since the run started",
               f"ECDF over {scenes} scenes x targets ratio <= {shown}")
    return fig


def ranks_figure(table: SceneTable, tests: Sequence[Mapping[str, Any]], friedman: Mapping[str, Any] | None,
                 mode: Literal["all", "control"], control: str | None) -> Figure:
    """Average ranks, best at the top; a filled marker where the Holm-adjusted post-hoc test tells the cell
    from the reference (the control, or with ``posthoc = "all"`` the best-ranked cell) at p < 0.05."""
    from ..plotting import figure  # here: matplotlib costs about a second to import

    ranks = table.average_ranks()
    order = np.argsort(ranks, kind="stable")
    reference = control if mode == "control" else table.labels[int(order[0])]
    apart = {t["b"] if t["a"] == reference else t["a"] for t in tests
             if reference in (t["a"], t["b"]) and t["p_holm"] < 0.05}
    fig = figure(7.0, max(2.5, 0.35 * len(table.labels) + 1.5))
    ax = fig.add_subplot()
    for y, c in enumerate(order):
        label = table.labels[int(c)]
        marker = "*" if label == reference else "o"
        ax.plot([ranks[c]], [y], marker=marker, markersize=11 if marker == "*" else 8, color=f"C{int(c) % 10}",
                markerfacecolor=f"C{int(c) % 10}" if label in apart or marker == "*" else "white")
    ax.set_yticks(range(len(order)), [table.labels[int(c)] for c in order])
    ax.invert_yaxis()
    ax.set_xlim(0.5, len(table.labels) + 0.5)
    ax.set_xlabel("average rank over the scenes (1: shortest)")
    said = "no Friedman test" if friedman is None else f"Friedman p = {friedman['p']:.3g}"
    ax.set_title(f"{len(table.scenes)} scenes, {said}; filled: Holm p < 0.05 against * {reference}",
                 fontsize="medium")
    return fig


def _markdown(table: SceneTable, summary: Sequence[Mapping[str, Any]], friedman: Mapping[str, Any] | None,
              tests: Sequence[Mapping[str, Any]], mode: str, control: str | None, figures: Sequence[str],
              timed: bool) -> list[str]:
    lines = ["## Across scenes", "",
             f"{len(table.labels)} cells over {len(table.scenes)} scenes ({', '.join(table.scenes)}). A cell's "
             "measure on a scene: the median verified length of its runs, a failed run counting as infinite (so "
             "finite when more than half of them succeed); the performance profile divides it by the scene's best "
             "cell's. Files: across-summary.csv, across-ranks.csv, across-tests.csv.", "",
             "| cell | runs | success (95% Wilson) | ratio median (IQR) | scenes solved | scenes best | average rank |",
             "|---|---|---|---|---|---|---|"]
    for row in sorted(summary, key=lambda r: r["average_rank"]):
        lines.append(f"| {row['label']} | {row['runs']} | {row['successes']}/{row['runs']} "
                     f"[{_fmt(row['success_low'], 2)}, {_fmt(row['success_high'], 2)}] | "
                     f"{_fmt(row['ratio_median'])} ({_fmt(row['ratio_iqr'], 2)}) | {row['scenes_solved']} | "
                     f"{row['scenes_best']} | {row['average_rank']:.2f} |")
    lines.append("")
    if friedman is None:
        lines.append("No Friedman test across scenes: it needs at least three cells and two scenes.")
    else:
        rough = (" With fewer than 10 scenes that p is a rough guide: scipy's chi-squared approximation needs more "
                 "blocks (scipy.stats.friedmanchisquare's documentation).") if friedman["scenes"] < 10 else ""
        lines.append(f"Friedman test over {friedman['scenes']} scenes and {friedman['cells']} cells: chi-squared "
                     f"{_fmt(friedman['statistic'])}, p = {_fmt(friedman['p'], 3)}.{rough}")
    if tests:
        against = f"each cell against the control {control!r}" if mode == "control" else "every pair of cells"
        lines += ["", f"Post-hoc: Demsar's z-test on the average ranks (2006), {against}, Holm-adjusted "
                  "(`[study] posthoc`); read it where the Friedman test rejects.", "",
                  "| a | b | rank a | rank b | z | p | p (Holm) |", "|---|---|---|---|---|---|---|"]
        for t in tests:
            mark = " **" if t["p_holm"] < 0.05 else ""
            lines.append(f"| {t['a']} | {t['b']} | {t['rank_a']:.2f} | {t['rank_b']:.2f} | {_fmt(t['statistic'], 3)} "
                         f"| {_fmt(t['p'], 3)} | {_fmt(t['p_holm'], 3)}{mark} |")
    lines.append("")
    if not timed:
        lines += ["No ECDF against time: these runs' evaluation_history rows carry no time (seconds since the run "
                  "started), so it is not drawn.", ""]
    lines += [f"![{name}]({name})" for name in figures]
    return lines + [""]


def write_across(records: Sequence[Mapping[str, Any]], folder: Path, *, targets: Sequence[float],
                 posthoc: Literal["all", "control"] = "all", control: str | None = None) -> list[str]:
    """Write across-summary.csv, across-ranks.csv, across-tests.csv and the figures across-profile.png,
    across-ecdf-evaluations.png, across-ecdf-seconds.png (when the records carry time; an older copy is
    removed otherwise) and across-ranks.png into *folder*, once for the study.

    :returns: report.md's "Across scenes" section, as lines."""
    table = scene_table(records)
    summary = summary_across(records, table)
    friedman = friedman_across(table)
    tests = posthoc_tests(table, posthoc, control)
    write_atomic(folder / "across-summary.csv", csv_text(summary, ACROSS_SUMMARY_COLUMNS))
    write_atomic(folder / "across-ranks.csv", csv_text(
        [{"label": r["label"], "average_rank": r["average_rank"], "scenes": r["scenes"]} for r in summary],
        ACROSS_RANK_COLUMNS))
    write_atomic(folder / "across-tests.csv", csv_text(([friedman] if friedman else []) + tests, ACROSS_TEST_COLUMNS))
    budget = max(float(r["evaluations"]) for r in records)
    figures = {"across-profile.png": profile_figure(table),
               "across-ecdf-evaluations.png": ecdf_figure(ecdfs(records, targets), targets, "evaluations",
                                                          len(table.scenes), budget)}
    timed = has_times(records)
    if timed:
        seconds = max(float(r["seconds"]) for r in records)
        figures["across-ecdf-seconds.png"] = ecdf_figure(ecdfs(records, targets, "seconds"), targets, "seconds",
                                                         len(table.scenes), seconds)
    else:
        (folder / "across-ecdf-seconds.png").unlink(missing_ok=True)
    figures["across-ranks.png"] = ranks_figure(table, tests, friedman, posthoc, control)
    for name, fig in figures.items():
        fig.savefig(folder / name, dpi=110)
    return _markdown(table, summary, friedman, tests, posthoc, control, list(figures), timed)
