"""A study's statistics: success and its Wilson interval, the summary per cell, and the comparisons of cells
(tests.csv, ranks.csv).

Comparisons rest on one score per run, the ratio length / lower_bound of its best route (lower is better);
a run without a successful route (:func:`success`) scores worse than every successful run of its scenario (the
worst successful ratio there plus one, or 2 when none succeeded). Per scenario, every pair of cells is
compared: by the Wilcoxon signed-rank test paired by seed when both ran the same seeds, otherwise by the
Mann-Whitney U test; p-values are Holm-corrected within the scenario, and the Vargha-Delaney A gives the
effect size (the probability that a run of the first cell scores better than one of the second, ties counted
half). Across scenarios a Friedman test compares the cells by their median scores, with the cells' average
ranks (rank 1 best); with a single scenario the seeds are the blocks.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..result import OptimizeResult

__all__ = ["success", "wilson", "summary_rows", "SUMMARY_COLUMNS", "SeedSummary", "summarize", "groups", "scores",
           "vargha_delaney", "holm", "pairwise_tests", "friedman", "TEST_COLUMNS", "RANK_COLUMNS"]

#: summary.csv's columns, in order.
SUMMARY_COLUMNS = ("scenario", "label", "runs", "successes", "success_rate", "success_low", "success_high",
                   "length_median", "length_iqr", "length_best", "ratio_median", "ratio_iqr", "ratio_best",
                   "ratio_mean", "ratio_sd", "ratio_q1", "ratio_q3", "ratio_median_low", "ratio_median_high",
                   "first_feasible_median", "seconds_median", "seconds_mean", "seconds_sd", "seconds_q1",
                   "seconds_q3")


def success(record: Mapping[str, Any]) -> bool:
    """A run succeeded when its best route is feasible by the configured test and did not fail verification."""
    return bool(record["feasible"]) and record.get("verified") is not False


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval (95% by default) of a success rate."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


def _quartiles(values: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    if not values:
        return None, None, None
    q1, median, q3 = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return float(median), float(q3 - q1), float(min(values))


def _moments(values: Sequence[float], name: str) -> dict[str, float | None]:
    """Mean, sample standard deviation (n - 1; None below two values) and quartiles (numpy's default linear
    interpolation) of *values*, as ``<name>_mean`` ...; None where there are no values."""
    x = np.asarray(values, dtype=float)
    if not x.size:
        return {f"{name}_{k}": None for k in ("mean", "sd", "q1", "q3")}
    q1, q3 = np.percentile(x, [25, 75])
    return {f"{name}_mean": float(x.mean()), f"{name}_sd": float(x.std(ddof=1)) if x.size > 1 else None,
            f"{name}_q1": float(q1), f"{name}_q3": float(q3)}


def summary_rows(records: Sequence[Mapping[str, Any]], rng: np.random.Generator | None = None,
                 ) -> list[dict[str, Any]]:
    """One row per scenario x cell (in the order of first appearance): runs, success rate with its Wilson 95%
    interval, median, IQR and best (smallest) of length and ratio over the successful runs, the ratio's mean,
    sd, quartiles and a percentile bootstrap 95% interval of its median (:mod:`.bootstrap`: None for fewer
    than MIN_RUNS successful runs; *rng* default :func:`~.bootstrap.study_rng` of the records' seeds), the
    median evaluation at which a feasible route first appeared (over the runs that found one) and the
    median, mean, sd and quartiles of the seconds (every run)."""
    from .bootstrap import median_interval, study_rng

    rng = study_rng(r["seed"] for r in records) if rng is None else rng
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for record in records:
        groups.setdefault((record["scenario"], record["label"]), []).append(record)
    rows = []
    for (scenario, label), group in groups.items():
        ok = [r for r in group if success(r)]
        low, high = wilson(len(ok), len(group))
        length = _quartiles([r["length"] for r in ok if r["length"] is not None])
        ratios = [r["ratio"] for r in ok if r["ratio"] is not None]
        ratio = _quartiles(ratios)
        _, low_median, high_median = median_interval(ratios, rng) if ratios else (None, None, None)
        seconds = [r["seconds"] for r in group]
        first = [r["first_feasible_evaluation"] for r in group if r["first_feasible_evaluation"] is not None]
        rows.append({"scenario": scenario, "label": label, "runs": len(group), "successes": len(ok),
                     "success_rate": len(ok) / len(group), "success_low": low, "success_high": high,
                     "length_median": length[0], "length_iqr": length[1], "length_best": length[2],
                     "ratio_median": ratio[0], "ratio_iqr": ratio[1], "ratio_best": ratio[2],
                     **_moments(ratios, "ratio"),
                     "ratio_median_low": None if low_median is None else float(low_median),
                     "ratio_median_high": None if high_median is None else float(high_median),
                     "first_feasible_median": float(np.median(first)) if first else None,
                     "seconds_median": float(np.median(seconds)), **_moments(seconds, "seconds")})
    return rows


@dataclasses.dataclass(frozen=True)
class SeedSummary:
    """Best fitness over the seeds of one method, fitness maximized.

    :ivar runs: the number of seeds.
    :ivar success_rate: the share of seeds whose best route is collision-free.
    :ivar best: the largest best fitness over the seeds.
    :ivar median: the median best fitness.
    :ivar q1: the first quartile of the best fitness.
    :ivar q3: the third quartile.
    :ivar median_first_feasible: the median iteration at which a feasible route was first evaluated, over the
        seeds that found one (None if none did).
    """

    runs: int
    success_rate: float
    best: float
    median: float
    q1: float
    q3: float
    median_first_feasible: float | None

    @property
    def iqr(self) -> float:
        """The interquartile range q3 - q1."""
        return self.q3 - self.q1


def summarize(results: list[OptimizeResult]) -> SeedSummary:
    """Statistics of the best fitness of each run (quartiles by numpy's default linear interpolation)."""
    fun = np.array([r.fun for r in results], dtype=float)
    found = [r.first_feasible_iteration for r in results if r.first_feasible_iteration is not None]
    q1, median, q3 = np.percentile(fun, [25, 50, 75])
    return SeedSummary(runs=len(results), success_rate=float(np.mean([r.success for r in results])),
                       best=float(fun.max()), median=float(median), q1=float(q1), q3=float(q3),
                       median_first_feasible=float(np.median(found)) if found else None)


#: tests.csv's columns.
TEST_COLUMNS = ("scenario", "a", "b", "test", "n_a", "n_b", "statistic", "p", "p_holm", "a12", "median_a",
                "median_b")

#: ranks.csv's columns.
RANK_COLUMNS = ("label", "average_rank", "blocks", "blocked_by")


def groups(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, list[Mapping[str, Any]]]]:
    """scenario -> label -> records, in the study's order."""
    out: dict[str, dict[str, list[Mapping[str, Any]]]] = {}
    for r in records:
        out.setdefault(r["scenario"], {}).setdefault(r["label"], []).append(r)
    return out


def scores(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[int, float]]]:
    """scenario -> label -> seed -> score (the ratio; failed runs worse than every successful one)."""
    out: dict[str, dict[str, dict[int, float]]] = {}
    for scenario, cells in groups(records).items():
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
    from scipy import stats  # here: scipy.stats costs about a second to import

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
    from scipy import stats  # here: scipy.stats costs about a second to import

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
