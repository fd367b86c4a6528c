"""When a study's tests cannot reject: the smallest p-value each of its rank tests can give, from the number
of seeds alone, so that report.md warns where a comparison is powerless instead of reporting "no difference".

With n paired seeds the exact two-sided Wilcoxon signed-rank test's smallest p is 2 / 2^n (all n differences
of one sign: one of the 2^n equally likely sign patterns, doubled), so with 5 seeds no p is below 0.0625; the
exact two-sided Mann-Whitney U test's with samples of m and n runs is 2 / C(m + n, m) (the two samples wholly
apart). Holm's correction over k comparisons multiplies the smallest p by k. These bounds are the exact
tests', which scipy (``method="auto"``) uses at these sample sizes when there are no ties; with ties it
switches to the normal approximation, whose p may differ a little. Zero differences (two cells equally good
on a seed) are dropped by the Wilcoxon test, which leaves fewer pairs: the bound from the seeds is the best
case.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["ALPHA", "min_p", "min_p_wilcoxon", "min_p_mannwhitney", "powerless"]

#: The significance level report.md marks p-values against.
ALPHA = 0.05


def min_p_wilcoxon(pairs: int) -> float:
    """The smallest two-sided p of the exact Wilcoxon signed-rank test on *pairs* non-zero differences."""
    return min(1.0, 2.0 / 2.0**pairs) if pairs > 0 else 1.0


def min_p_mannwhitney(m: int, n: int) -> float:
    """The smallest two-sided p of the exact Mann-Whitney U test on samples of *m* and *n* values."""
    return min(1.0, 2.0 / math.comb(m + n, m)) if m > 0 and n > 0 else 1.0


def min_p(row: Mapping[str, Any]) -> float:
    """The smallest p the test of a tests.csv row could give with its sample sizes (``n_a`` pairs for
    Wilcoxon)."""
    if row["test"] == "wilcoxon":
        return min_p_wilcoxon(int(row["n_a"]))
    return min_p_mannwhitney(int(row["n_a"]), int(row["n_b"]))


def powerless(tests: Sequence[Mapping[str, Any]], alpha: float = ALPHA) -> list[dict[str, Any]]:
    """Per comparison group (a scenario's pairwise rows of tests.csv, Holm-corrected together), the groups in
    which no Holm-adjusted p can fall below *alpha*: ``{"scenario", "test", "n", "comparisons", "min_p",
    "min_p_holm"}`` with *n* the smallest sample (pairs for Wilcoxon) and *min_p* the smallest p any of its
    comparisons can reach, *min_p_holm* that times the number of comparisons (capped at 1)."""
    by_scenario: dict[str, list[Mapping[str, Any]]] = {}
    for row in tests:
        if row["a"]:  # the pairwise rows (the Friedman row has no pair)
            by_scenario.setdefault(row["scenario"], []).append(row)
    out = []
    for scenario, rows in by_scenario.items():
        smallest = min(min_p(r) for r in rows)
        holm = min(1.0, smallest * len(rows))
        if holm >= alpha:
            names = sorted({r["test"] for r in rows})
            out.append({"scenario": scenario, "test": " / ".join(names), "comparisons": len(rows),
                        "n": min(min(int(r["n_a"]), int(r["n_b"])) for r in rows),
                        "min_p": smallest, "min_p_holm": holm})
    return out
