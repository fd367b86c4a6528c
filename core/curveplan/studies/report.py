"""A study's report: report.md with its figures (one per question, :mod:`curveplan.studies.figures` and
:mod:`curveplan.studies.routes`) and report.html, tests.csv and ranks.csv (the statistics of
:mod:`curveplan.studies.stats`), targets.csv (:mod:`curveplan.studies.anytime`), with
more than one scenario the comparison across scenes (:mod:`curveplan.studies.across`), an IOHprofiler export
(:mod:`curveplan.studies.ioh`) and OMPL benchmark logs for Planner Arena (:mod:`curveplan.planner_arena`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..output import cell_text as _fmt
from ..output import csv_text, write_atomic
from ..planner_arena import write_benchmark_logs
from . import anytime, power
from .across import write_across
from .bootstrap import MIN_RUNS
from .figures import write_figures
from .html import write_html
from .ioh import write_ioh
from .result import StudyResult
from .routes import routes_markdown, write_route_figure
from .stats import RANK_COLUMNS, TEST_COLUMNS, friedman, groups, pairwise_tests

__all__ = ["write_report", "write_ioh", "write_planner_arena"]


def _markdown(result: StudyResult, tests: Sequence[Mapping[str, Any]], ranks: Sequence[Mapping[str, Any]],
              figures: Sequence[str], targets: Sequence[Mapping[str, Any]],
              across: Sequence[str] = ()) -> str:
    study = result.study
    lines = [f"# Study {Path(study.source).name}", "",
             f"{len(study.cells)} cells x {len(study.seeds)} seeds = {len(result.records)} runs. Success: the best "
             "route is feasible by the configured test and passes verification. Ratio = length / the lower bound, "
             "the shortest collision-free polyline (in 3-D the straight start-goal distance; lower is better, 1 is "
             "the bound). Files: runs.csv, runs.jsonl, summary.csv, targets.csv, tests.csv, ranks.csv, study.json, "
             "report.html, ioh/ (IOHanalyzer), planner-arena/ (OMPL's Planner Arena).", "",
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
    lines += ["", *across, "## Figures", "",
              "One figure per question, a row per scenario: the ratio of the successful runs (box plots), the "
              "anytime curves against evaluations and wall time (median, bootstrap 95% band) and the "
              "fixed-target ECDFs against evaluations.", ""]
    lines += [f"![{name}]({name})\n" for name in figures]
    return "\n".join(lines) + "\n"


def write_report(result: StudyResult) -> None:
    """Write tests.csv, ranks.csv, targets.csv, report.md, the figures, report.html (report.md as one page),
    the IOHprofiler export and the Planner Arena logs into the study's folder."""
    folder = Path(result.folder)
    tests = pairwise_tests(result.records)
    overall, ranks = friedman(result.records)
    if overall is not None:
        tests.append(overall)
    write_atomic(folder / "tests.csv", csv_text(tests, TEST_COLUMNS))
    write_atomic(folder / "ranks.csv", csv_text(ranks, RANK_COLUMNS))
    targets = anytime.target_rows(result.records, result.study.targets)
    write_atomic(folder / "targets.csv", csv_text(targets, anytime.TARGET_COLUMNS))
    figures = write_figures(result, folder)
    routes = write_route_figure(result, folder)
    write_ioh(result, folder)
    write_planner_arena(result, folder)
    across: list[str] = []
    if len(groups(result.records)) > 1:  # the cells compared across scenes: one figure per question
        study = result.study
        across = write_across(result.records, folder, targets=study.targets, posthoc=study.posthoc,
                              control=study.control)
    write_atomic(folder / "report.md",
                 _markdown(result, tests, ranks, figures, targets, across) + routes_markdown(routes))
    write_html(folder)


def write_planner_arena(result: StudyResult, folder: Path) -> list[Path]:
    """Write the runs as OMPL benchmark logs into *folder*/planner-arena, one ``<scenario>.log`` per scenario
    (:func:`curveplan.planner_arena.write_benchmark_logs`), the logs an earlier report left there removed."""
    logs = folder / "planner-arena"
    for old in logs.glob("*.log"):
        old.unlink()
    return write_benchmark_logs(result.records, logs)
