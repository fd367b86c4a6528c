"""A study's report: report.md with its figures, tests.csv and ranks.csv (the statistics of
:mod:`curveplan.studies.stats`), targets.csv and the anytime figures (:mod:`curveplan.studies.anytime`) and an
IOHprofiler export."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..output import csv_text, write_atomic
from . import anytime, power
from .bootstrap import MIN_RUNS, study_rng
from .result import StudyResult
from .stats import RANK_COLUMNS, TEST_COLUMNS, friedman, groups, pairwise_tests, success

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["write_report", "write_ioh", "curves", "ratio_figure"]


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


def ratio_figure(scenario: str, cells: Mapping[str, Sequence[Mapping[str, Any]]]) -> Figure:
    """Box plots of the ratio of the successful runs of each cell (label -> its records) of *scenario*, each
    tick labelled with its cell and "k/n successful" (as Planner Arena does): a box of 2 runs out of 10 is
    not hidden behind one of 10 out of 10."""
    from ..plotting import figure  # here: matplotlib costs about a second to import

    labels = list(cells)
    fig = figure(max(5.0, 0.9 * len(labels) + 2), 4.0)
    ax = fig.add_subplot()
    data = [[r["ratio"] for r in runs if success(r) and r["ratio"] is not None] for runs in cells.values()]
    ticks = [f"{label}\n{sum(success(r) for r in runs)}/{len(runs)} successful"
             for label, runs in cells.items()]
    ax.boxplot([d if d else [np.nan] for d in data], tick_labels=ticks)
    ax.set_ylabel("ratio = length / lower bound")
    ax.set_title(f"{scenario}: ratio of the successful runs")
    ax.tick_params(axis="x", labelrotation=30)
    return fig


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or "scenario"


def _figures(result: StudyResult, folder: Path) -> dict[str, list[str]]:
    from ..plotting import figure  # here: matplotlib costs about a second to import

    out: dict[str, list[str]] = {}
    targets = result.study.targets
    rng = study_rng(result.study.seeds)
    for scenario, cells in groups(result.records).items():
        slug, names = _slug(scenario), []
        fig = ratio_figure(scenario, cells)  # box plots of the ratio of the successful runs
        names.append(f"{slug}-ratio.png")
        fig.savefig(folder / names[-1], dpi=110)
        # the anytime curves against evaluations and wall time (median, bootstrap band)
        names.append(f"{slug}-anytime.png")
        anytime.anytime_figure(scenario, cells, targets, rng).savefig(folder / names[-1], dpi=110)
        # fixed-target ECDFs against evaluations: a feasible route, then each target (verified runs only)
        top = max(max(r["evaluations"] for r in runs) for runs in cells.values())
        grid = np.unique(np.linspace(1, max(top, 1), 200).round().astype(int))
        ecdf_fig = figure(5.5 * (1 + len(targets)), 4.0)
        feas_ax, *target_axes = ecdf_fig.subplots(1, 1 + len(targets), sharey=True)
        for k, (label, runs) in enumerate(cells.items()):
            _, feasible, _ = curves(runs, grid)
            ratio = anytime.best_ratio(runs, "evaluations", grid)
            color = f"C{k % 10}"
            feas_ax.step(grid, feasible.mean(axis=0), where="post", color=color, label=label)
            for ax, target in zip(target_axes, targets):
                ax.step(grid, (ratio <= target).mean(axis=0), where="post", color=color, label=label)
        feas_ax.set_title("share of runs with a feasible route")
        for ax, target in zip(target_axes, targets):
            ax.set_title(f"share of runs verified with ratio <= {target:g}")
        for ax in (feas_ax, *target_axes):
            ax.set_xlabel("evaluations")
            ax.set_ylim(-0.02, 1.02)
        feas_ax.set_ylabel("share of runs (ECDF)")
        feas_ax.legend(fontsize="small")
        ecdf_fig.suptitle(f"{scenario}: fixed-target ECDF")
        names.append(f"{slug}-ecdf.png")
        ecdf_fig.savefig(folder / names[-1], dpi=110)
        out[scenario] = names
    return out


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _markdown(result: StudyResult, tests: Sequence[Mapping[str, Any]], ranks: Sequence[Mapping[str, Any]],
              figures: Mapping[str, Sequence[str]], targets: Sequence[Mapping[str, Any]]) -> str:
    study = result.study
    lines = [f"# Study {Path(study.source).name}", "",
             f"{len(study.cells)} cells x {len(study.seeds)} seeds = {len(result.records)} runs. Success: the best "
             "route is feasible by the configured test and passes verification. Ratio = length / the lower bound, "
             "the shortest collision-free polyline (in 3-D the straight start-goal distance; lower is better, 1 is "
             "the bound). Files: runs.csv, runs.jsonl, "
             "summary.csv, targets.csv, tests.csv, ranks.csv, study.json.", "",
             f"Time: {result.seconds:.1f} s wall time for {result.ran} runs now ({len(result.records) - result.ran} "
             f"found finished), {study.seconds:.1f} s of it loading the study; the runs' own time sums to "
             f"{result.run_seconds:.1f} s (each run's setup, search, polish and verify seconds are in runs.csv).", "",
             "## Summary", "",
             f"Ratio median with its percentile bootstrap 95% interval (none below {MIN_RUNS} successful runs), over "
             "the successful runs; summary.csv has mean, sd and quartiles of ratio and seconds too.", "",
             "| scenario | cell | runs | success (95% Wilson) | ratio median [95% bootstrap] (IQR) | best ratio "
             "| length median | first feasible evaluation (median) | seconds (median) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in result.summary():
        band = "" if row["ratio_median_low"] is None else \
            f" [{_fmt(row['ratio_median_low'])}, {_fmt(row['ratio_median_high'])}]"
        lines.append(f"| {row['scenario']} | {row['label']} | {row['runs']} | {row['successes']}/{row['runs']} "
                     f"[{_fmt(row['success_low'], 2)}, {_fmt(row['success_high'], 2)}] | "
                     f"{_fmt(row['ratio_median'])}{band} ({_fmt(row['ratio_iqr'], 2)}) | {_fmt(row['ratio_best'])} | "
                     f"{_fmt(row['length_median'])} | {_fmt(row['first_feasible_median'])} | "
                     f"{_fmt(row['seconds_median'], 3)} |")
    lines += ["", "## Time to target", "",
              "A run reaches a target when it succeeded and its best ratio got at most the target (a run whose "
              "final route failed verification reaches none); evaluations and seconds (the run's whole clock) "
              "at the first such batch, medians over the runs that reached it (targets.csv).", "",
              "| scenario | cell | target | reached | evaluations (median) | seconds (median) |",
              "|---|---|---|---|---|---|"]
    lines += [f"| {t['scenario']} | {t['label']} | {_fmt(t['target'])} | {t['reached']}/{t['runs']} | "
              f"{_fmt(t['evaluations_median'])} | {_fmt(t['seconds_median'], 3)} |" for t in targets]
    lines += ["", "## Pairwise tests", "",
              "Score: the ratio, failed runs worse than every successful one. Tests: the two-sided Wilcoxon "
              "signed-rank test paired by seed (scipy.stats.wilcoxon; zero differences dropped), or the two-sided "
              "Mann-Whitney U test where the cells' seeds differ (scipy.stats.mannwhitneyu); p-values "
              f"Holm-corrected over each scenario's pairs (Holm-Bonferroni), ** marks p (Holm) < {power.ALPHA:g}. "
              "A12 (Vargha-Delaney) > 0.5: the first cell tends to score better. The ranks: the Friedman test "
              "(scipy.stats.friedmanchisquare, chi-squared approximation), no post-hoc test.", ""]
    for w in power.powerless(tests):
        lines.append(f"**Warning, {w['scenario']}**: with {w['n']} {'pairs' if 'wilcoxon' in w['test'] else 'runs'} "
                     f"the smallest p the {w['test']} test can give is {_fmt(w['min_p'], 3)}, "
                     f"{_fmt(w['min_p_holm'], 3)} after Holm over {w['comparisons']} comparison(s): no difference "
                     f"there can be significant at {power.ALPHA:g}, whatever the runs; run more seeds.")
        lines.append("")
    lines += ["| scenario | a | b | test | p | p (Holm) | A12 | median a | median b |",
              "|---|---|---|---|---|---|---|---|---|"]
    for t in tests:
        if t["a"]:
            mark = " **" if t["p_holm"] < power.ALPHA else ""
            lines.append(f"| {t['scenario']} | {t['a']} | {t['b']} | {t['test']} | {_fmt(t['p'], 3)} | "
                         f"{_fmt(t['p_holm'], 3)}{mark} | {_fmt(t['a12'], 3)} | {_fmt(t['median_a'])} | "
                         f"{_fmt(t['median_b'])} |")
    lines += ["", "## Ranks", ""]
    overall = [t for t in tests if not t["a"]]
    if overall:
        t = overall[0]
        lines.append(f"Friedman test ({t['test'].split('(')[1].rstrip(')')}, {t['n_a']} blocks, {t['n_b']} cells): "
                     f"chi-squared {_fmt(t['statistic'])}, p = {_fmt(t['p'], 3)}.")
    else:
        lines.append("No Friedman test: it needs at least three cells and two blocks.")
    if ranks:
        lines += ["", "| cell | average rank |", "|---|---|"]
        lines += [f"| {r['label']} | {r['average_rank']:.2f} |" for r in sorted(ranks, key=lambda r: r["average_rank"])]
    lines += ["", "## Figures", ""]
    for scenario, names in figures.items():
        lines.append(f"### {scenario}")
        lines.append("")
        lines += [f"![{name}]({name})" for name in names]
        lines.append("")
    return "\n".join(lines) + "\n"


def write_ioh(result: StudyResult, folder: Path) -> list[Path]:
    """Export the runs in the IOHprofiler format (IOHanalyzer reads it): per cell (the algorithm) a folder
    ``ioh/<label>/`` with, per scenario (the function, numbered in the study's order), a meta-data file
    ``IOHprofiler_f<i>_<scenario>.info`` and the raw data ``data_f<i>_<scenario>/IOHprofiler_f<i>_DIM<k>.dat``
    (k: the number of decision variables). Each run (one per seed, instance 1) is a block headed by
    ``"function evaluation" ...`` whose rows are the evaluations at which the best fitness (maximized: 1/length
    for a collision-free route) improved, and the last evaluation."""
    root = folder / "ioh"
    written: list[Path] = []
    functions = {scenario: i + 1 for i, scenario in enumerate(groups(result.records))}
    for scenario, cells in groups(result.records).items():
        fid, name = functions[scenario], _slug(scenario)
        for label, runs in cells.items():
            algorithm = root / _slug(label)
            data = algorithm / f"data_f{fid}_{name}"
            data.mkdir(parents=True, exist_ok=True)
            dim = next((len(r["params"]) for r in runs if r["params"] is not None), 0)
            dat = data / f"IOHprofiler_f{fid}_DIM{dim}.dat"
            blocks, summaries = [], []
            for r in runs:
                rows = ['"function evaluation" "current f(x)" "best-so-far f(x)" "current af(x)+b" "best af(x)+b"']
                for nfev, fitness, *_ in r["evaluation_history"]:
                    if fitness is not None:
                        rows.append(f"{nfev} {fitness:+.10e} {fitness:+.10e} {fitness:+.10e} {fitness:+.10e}")
                blocks.append("\n".join(rows))
                best = r["fitness"] if r["fitness"] is not None else float("nan")
                summaries.append(f"1:{r['evaluations']}|{best:.10e}")
            write_atomic(dat, "\n".join(blocks) + "\n")
            info = algorithm / f"IOHprofiler_f{fid}_{name}.info"
            write_atomic(info, f"suite = 'curveplan', funcId = {fid}, funcName = '{name}', DIM = {dim}, "
                         f"maximization = 'T', algId = '{label}', algInfo = 'curveplan study'\n%\n"
                         f"{dat.relative_to(algorithm)}, {', '.join(summaries)}\n")
            written += [info, dat]
    return written


def write_report(result: StudyResult) -> None:
    """Write tests.csv, ranks.csv, targets.csv, report.md, the figures and the IOHprofiler export into the
    study's folder."""
    folder = Path(result.folder)
    tests = pairwise_tests(result.records)
    overall, ranks = friedman(result.records)
    if overall is not None:
        tests.append(overall)
    write_atomic(folder / "tests.csv", csv_text(tests, TEST_COLUMNS))
    write_atomic(folder / "ranks.csv", csv_text(ranks, RANK_COLUMNS))
    targets = anytime.target_rows(result.records, result.study.targets)
    write_atomic(folder / "targets.csv", csv_text(targets, anytime.TARGET_COLUMNS))
    figures = _figures(result, folder)
    write_ioh(result, folder)
    write_atomic(folder / "report.md", _markdown(result, tests, ranks, figures, targets))
