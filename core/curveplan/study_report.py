"""A study's statistics and report: tests.csv, ranks.csv, report.md and its figures.

Comparisons rest on one score per run, the ratio length / lower_bound of its best route (lower is better);
a run without a successful route (see :func:`curveplan.studies.success`) scores worse than every successful
run of its scenario (the worst successful ratio there plus one, or 2 when none succeeded). Per scenario, every
pair of cells is compared: by the Wilcoxon signed-rank test paired by seed when both ran the same seeds,
otherwise by the Mann-Whitney U test; p-values are Holm-corrected within the scenario, and the Vargha-Delaney
A gives the effect size (the probability that a run of the first cell scores better than one of the second,
ties counted half). Across scenarios a Friedman test compares the cells by their median scores, with the
cells' average ranks (rank 1 best); with a single scenario the seeds are the blocks.

scipy.stats and matplotlib are imported only here, when a report is written.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TEST_COLUMNS", "RANK_COLUMNS", "scores", "pairwise_tests", "friedman", "holm", "vargha_delaney",
           "write_report", "write_ioh", "curves"]

#: tests.csv's columns.
TEST_COLUMNS = ("scenario", "a", "b", "test", "n_a", "n_b", "statistic", "p", "p_holm", "a12", "median_a",
                "median_b")

#: ranks.csv's columns.
RANK_COLUMNS = ("label", "average_rank", "blocks", "blocked_by")


def _groups(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, list[Mapping[str, Any]]]]:
    """scenario -> label -> records, in the study's order."""
    out: dict[str, dict[str, list[Mapping[str, Any]]]] = {}
    for r in records:
        out.setdefault(r["scenario"], {}).setdefault(r["label"], []).append(r)
    return out


def scores(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[int, float]]]:
    """scenario -> label -> seed -> score (the ratio; failed runs worse than every successful one)."""
    from .studies import success

    out: dict[str, dict[str, dict[int, float]]] = {}
    for scenario, cells in _groups(records).items():
        finite = [r["ratio"] for runs in cells.values() for r in runs if success(r) and r["ratio"] is not None]
        penalty = (max(finite) + 1.0) if finite else 2.0
        out[scenario] = {label: {int(r["seed"]): (float(r["ratio"]) if success(r) and r["ratio"] is not None
                                                  else penalty) for r in runs}
                         for label, runs in cells.items()}
    return out


def vargha_delaney(a: Sequence[float], b: Sequence[float]) -> float:
    """A12 for lower-is-better scores: P(a < b) + P(a = b) / 2 over all pairs."""
    x, y = np.asarray(a, dtype=float)[:, None], np.asarray(b, dtype=float)[None, :]
    return float((np.sum(x < y) + 0.5 * np.sum(x == y)) / (x.size * y.size))


def holm(p: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (NaN counts as 1)."""
    values = np.array([1.0 if (v is None or math.isnan(v)) else v for v in p], dtype=float)
    m = values.size
    order = np.argsort(values, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * values[i]))
        adjusted[i] = running
    return adjusted.tolist()


def _compare(a: Mapping[int, float], b: Mapping[int, float]) -> tuple[str, float, float]:
    from scipy import stats

    if set(a) == set(b) and len(a) > 1:
        seeds = sorted(a)
        x, y = np.array([a[s] for s in seeds]), np.array([b[s] for s in seeds])
        if np.all(x == y):
            return "wilcoxon", 0.0, 1.0
        res = stats.wilcoxon(x, y)
        return "wilcoxon", float(res.statistic), float(res.pvalue)
    x, y = np.array(list(a.values())), np.array(list(b.values()))
    if np.all(x == x[0]) and np.all(y == x[0]):
        return "mannwhitneyu", float(x.size * y.size / 2), 1.0
    u = stats.mannwhitneyu(x, y, alternative="two-sided")
    return "mannwhitneyu", float(u.statistic), float(u.pvalue)


def pairwise_tests(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """tests.csv's pairwise rows: per scenario every pair of cells, Holm-corrected within the scenario."""
    rows: list[dict[str, Any]] = []
    for scenario, cells in scores(records).items():
        labels = list(cells)
        block: list[dict[str, Any]] = []
        for i, a in enumerate(labels):
            for b in labels[i + 1:]:
                test, statistic, p = _compare(cells[a], cells[b])
                block.append({"scenario": scenario, "a": a, "b": b, "test": test, "n_a": len(cells[a]),
                              "n_b": len(cells[b]), "statistic": statistic, "p": p,
                              "a12": vargha_delaney(list(cells[a].values()), list(cells[b].values())),
                              "median_a": float(np.median(list(cells[a].values()))),
                              "median_b": float(np.median(list(cells[b].values())))})
        for row, adjusted in zip(block, holm([r["p"] for r in block])):
            row["p_holm"] = adjusted
        rows.extend(block)
    return rows


def friedman(records: Sequence[Mapping[str, Any]]) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """The Friedman test over the cells and their average ranks (rank 1: lowest score). Blocks are the
    scenarios (each cell's median score) when there are two or more that share every cell label, else the
    seeds of the single scenario. The test needs three cells and two blocks (None otherwise)."""
    from scipy import stats

    table = scores(records)
    labels = list(dict.fromkeys(label for cells in table.values() for label in cells))
    shared = [s for s, cells in table.items() if all(label in cells for label in labels)]
    if len(shared) >= 2:
        blocked_by = "scenarios"
        matrix = np.array([[np.median(list(table[s][label].values())) for label in labels] for s in shared])
    else:
        blocked_by = "seeds"
        cells = table[next(iter(table))]
        seeds = sorted(set.intersection(*(set(cells[label]) for label in labels))) if labels else []
        matrix = np.array([[cells[label][seed] for label in labels] for seed in seeds]).reshape(len(seeds),
                                                                                               len(labels))
    if matrix.shape[0] == 0:
        return None, []
    ranks = np.apply_along_axis(stats.rankdata, 1, matrix)
    average = ranks.mean(axis=0)
    rank_rows = [{"label": label, "average_rank": float(r), "blocks": matrix.shape[0], "blocked_by": blocked_by}
                 for label, r in zip(labels, average)]
    test = None
    if len(labels) >= 3 and matrix.shape[0] >= 2:
        if np.all(matrix == matrix[:, :1]):
            statistic, p = 0.0, 1.0
        else:
            res = stats.friedmanchisquare(*matrix.T)
            statistic, p = float(res.statistic), float(res.pvalue)
        test = {"scenario": "(all)" if blocked_by == "scenarios" else next(iter(table)), "a": "", "b": "",
                "test": f"friedman (blocks: {blocked_by})", "n_a": matrix.shape[0], "n_b": len(labels),
                "statistic": statistic, "p": p, "p_holm": p, "a12": None, "median_a": None, "median_b": None}
    return test, rank_rows


def curves(runs: Sequence[Mapping[str, Any]], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per run, at each evaluation count of *grid*: the best ratio so far (inf before the first feasible
    route), whether a feasible route was found, and that best fitness: arrays (runs, len(grid))."""
    ratio = np.full((len(runs), grid.size), np.inf)
    feasible = np.zeros((len(runs), grid.size), dtype=bool)
    for i, r in enumerate(runs):
        for nfev, _, value in r["evaluation_history"]:
            if value is not None:
                ratio[i, grid >= nfev] = np.minimum(ratio[i, grid >= nfev], value)
        first = r["first_feasible_evaluation"]
        if first is not None:
            feasible[i, grid >= first] = True
    return ratio, feasible, grid


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or "scenario"


def _figures(result: Any, folder: Path) -> dict[str, list[str]]:
    from .plotting import figure
    from .studies import success

    out: dict[str, list[str]] = {}
    target = result.study.ratio_target
    for scenario, cells in _groups(result.records).items():
        slug, names = _slug(scenario), []
        labels = list(cells)
        # box plots of the ratio of the successful runs
        fig = figure(max(5.0, 0.9 * len(labels) + 2), 4.0)
        ax = fig.add_subplot()
        data = [[r["ratio"] for r in runs if success(r) and r["ratio"] is not None] for runs in cells.values()]
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=labels)
        ax.set_ylabel("ratio = length / lower bound")
        ax.set_title(f"{scenario}: ratio of the successful runs")
        ax.tick_params(axis="x", labelrotation=30)
        names.append(f"{slug}-ratio.png")
        fig.savefig(folder / names[-1], dpi=110)
        # convergence and fixed-target ECDFs against evaluations
        top = max(max(r["evaluations"] for r in runs) for runs in cells.values())
        grid = np.unique(np.linspace(1, max(top, 1), 200).round().astype(int))
        conv_fig = figure(7.0, 4.5)
        conv = conv_fig.add_subplot()
        ecdf_fig = figure(11.0, 4.0)
        feas_ax, target_ax = ecdf_fig.subplots(1, 2, sharey=True)
        for k, (label, runs) in enumerate(cells.items()):
            ratio, feasible, _ = curves(runs, grid)
            q1, median, q3 = np.quantile(ratio, [0.25, 0.5, 0.75], axis=0, method="inverted_cdf")
            color = f"C{k % 10}"
            finite = lambda v: np.where(np.isfinite(v), v, np.nan)  # noqa: E731
            conv.plot(grid, finite(median), color=color, label=label)
            conv.fill_between(grid, finite(q1), finite(q3), color=color, alpha=0.2, linewidth=0)
            feas_ax.step(grid, feasible.mean(axis=0), where="post", color=color, label=label)
            target_ax.step(grid, (ratio <= target).mean(axis=0), where="post", color=color, label=label)
        conv.set_xlabel("evaluations")
        conv.set_ylabel("best ratio so far (median, IQR band)")
        conv.set_title(f"{scenario}: convergence")
        conv.legend(fontsize="small")
        names.append(f"{slug}-convergence.png")
        conv_fig.savefig(folder / names[-1], dpi=110)
        feas_ax.set_title("share of runs with a feasible route")
        target_ax.set_title(f"share of runs with ratio <= {target:g}")
        for ax in (feas_ax, target_ax):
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


def _markdown(result: Any, tests: Sequence[Mapping[str, Any]], ranks: Sequence[Mapping[str, Any]],
              figures: Mapping[str, Sequence[str]]) -> str:
    study = result.study
    lines = [f"# Study {Path(study.source).name}", "",
             f"{len(study.cells)} cells x {len(study.seeds)} seeds = {len(result.records)} runs. Success: the best "
             "route is feasible by the configured test and passes verification. Ratio = length / the lower bound, "
             "the shortest collision-free polyline (in 3-D the straight start-goal distance; lower is better, 1 is "
             "the bound). Files: runs.csv, runs.jsonl, "
             "summary.csv, tests.csv, ranks.csv, study.json.", "",
             "## Summary", "",
             "| scenario | cell | runs | success (95% Wilson) | ratio median (IQR) | best ratio | length median "
             "| first feasible evaluation (median) | seconds (median) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in result.summary():
        lines.append(f"| {row['scenario']} | {row['label']} | {row['runs']} | {row['successes']}/{row['runs']} "
                     f"[{_fmt(row['success_low'], 2)}, {_fmt(row['success_high'], 2)}] | "
                     f"{_fmt(row['ratio_median'])} ({_fmt(row['ratio_iqr'], 2)}) | {_fmt(row['ratio_best'])} | "
                     f"{_fmt(row['length_median'])} | {_fmt(row['first_feasible_median'])} | "
                     f"{_fmt(row['seconds_median'], 3)} |")
    lines += ["", "## Pairwise tests", "",
              "Score: the ratio, failed runs worse than every successful one. Wilcoxon signed-rank paired by "
              "seed (Mann-Whitney U where the seeds differ), Holm-corrected per scenario; A12 > 0.5: the first "
              "cell tends to score better.", "",
              "| scenario | a | b | test | p | p (Holm) | A12 | median a | median b |",
              "|---|---|---|---|---|---|---|---|---|"]
    for t in tests:
        if t["a"]:
            mark = " **" if t["p_holm"] < 0.05 else ""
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


def write_ioh(result: Any, folder: Path) -> list[Path]:
    """Export the runs in the IOHprofiler format (IOHanalyzer reads it): per cell (the algorithm) a folder
    ``ioh/<label>/`` with, per scenario (the function, numbered in the study's order), a meta-data file
    ``IOHprofiler_f<i>_<scenario>.info`` and the raw data ``data_f<i>_<scenario>/IOHprofiler_f<i>_DIM<k>.dat``
    (k: the number of decision variables). Each run (one per seed, instance 1) is a block headed by
    ``"function evaluation" ...`` whose rows are the evaluations at which the best fitness (maximized: 1/length
    for a collision-free route) improved, and the last evaluation."""
    from .studies import write_atomic

    root = folder / "ioh"
    written: list[Path] = []
    functions = {scenario: i + 1 for i, scenario in enumerate(_groups(result.records))}
    for scenario, cells in _groups(result.records).items():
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
                for nfev, fitness, _ in r["evaluation_history"]:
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


def write_report(result: Any) -> None:
    """Write tests.csv, ranks.csv, report.md, the figures and the IOHprofiler export into the study's folder."""
    from .studies import _csv, write_atomic

    folder = Path(result.folder)
    tests = pairwise_tests(result.records)
    overall, ranks = friedman(result.records)
    if overall is not None:
        tests.append(overall)
    write_atomic(folder / "tests.csv", _csv(tests, TEST_COLUMNS))
    write_atomic(folder / "ranks.csv", _csv(ranks, RANK_COLUMNS))
    figures = _figures(result, folder)
    write_ioh(result, folder)
    write_atomic(folder / "report.md", _markdown(result, tests, ranks, figures))
