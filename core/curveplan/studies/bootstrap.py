"""Bootstrap 95% intervals of a median (scipy.stats.bootstrap), for a study's tables and anytime curves.

The method is the **percentile** bootstrap, not BCa (scipy's default). A study's samples are few (5 to 30
seeds), tied (runs end on the same ratio, a curve is flat between improvements) and partly unbounded (a run
that has not reached a ratio yet counts as infinitely long): BCa's acceleration comes from a jackknife of the
median, which is not a smooth statistic and is undefined or degenerate for such samples (scipy warns and gives
NaN), while the percentile interval only needs the order of the resampled medians, so an infinite value is
just the largest one.

A sample of fewer than :data:`MIN_RUNS` values gets no interval: below that, the chance that a resample's
median is the sample's smallest value is at least 2.5% (:func:`min_tail`), so the "interval" would be the
sample's range whatever the data.

The random numbers come from the study's seeds (:func:`study_rng`): the same runs give the same intervals.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["MIN_RUNS", "CONFIDENCE", "RESAMPLES", "study_rng", "median_interval", "min_tail"]

#: The confidence level of every interval.
CONFIDENCE = 0.95

#: Resamples per interval (scipy's default is 9999; 2000 keep a study's report quick: the ends of a 95%
#: percentile interval move by about a hundredth of its width between draws).
RESAMPLES = 2000

#: The fewest values whose median gets an interval (see :func:`min_tail`).
MIN_RUNS = 6

#: Resamples scipy draws at once: (values, batch) per grid point, so memory stays a few megabytes.
_BATCH = 250


def study_rng(seeds: Iterable[int]) -> np.random.Generator:
    """The Generator of a study's bootstrap: seeded by its distinct seeds, sorted (the same study, or the same
    records, give the same numbers whatever order they come in)."""
    return np.random.default_rng(sorted({int(s) for s in seeds}))


def min_tail(n: int) -> float:
    """The probability that the median of a resample (n draws with replacement) of n distinct values is the
    smallest value: at least ``n // 2 + 1`` of the draws are it (for even n the median averages the two middle
    draws, and is the smallest value only when both are). :data:`MIN_RUNS` is the least n where this is below
    (1 - CONFIDENCE) / 2."""
    k = n // 2 + 1
    return sum(math.comb(n, j) * (1 / n) ** j * (1 - 1 / n) ** (n - j) for j in range(k, n + 1))


def median_interval(samples: Any, rng: np.random.Generator, *, n_resamples: int = RESAMPLES,
                    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The median of *samples* along its first axis and its percentile bootstrap interval (CONFIDENCE):
    arrays of the shape of the other axes (scalars' arrays for a 1-D sample); the interval None when there
    are fewer than :data:`MIN_RUNS` values. ``inf`` is a value like any other (larger than all): a median or
    an end of the interval may be ``inf``.

    scipy cannot interpolate between infinities (``inf - inf``), so infinite values are replaced, for scipy,
    by a finite stand-in above every finite value, and results above the largest finite value mapped back
    to ``inf``.
    """
    from scipy import stats  # here: scipy.stats costs about a second to import

    x = np.asarray(samples, dtype=float)
    if x.ndim == 0 or x.shape[0] == 0:
        raise ValueError("expected at least one value")
    finite = x[np.isfinite(x)]
    top = float(finite.max()) if finite.size else 0.0
    stand_in = top + 2.0 * abs(top) + 1.0
    y = np.where(np.isposinf(x), stand_in, x)

    def back(v: np.ndarray) -> np.ndarray:
        return np.where(v > top, np.inf, v)

    median = back(np.median(y, axis=0))
    if x.shape[0] < MIN_RUNS:
        return median, None, None
    if not finite.size:
        return median, median.copy(), median.copy()
    # the distinct columns only (an anytime curve is flat between improvements: many columns repeat), each
    # resampled with the same draws as every other, so a column's interval does not depend on its neighbours
    flat = y.reshape(y.shape[0], -1)
    distinct, inverse = np.unique(flat, axis=1, return_inverse=True)
    res = stats.bootstrap((distinct,), np.median, n_resamples=n_resamples, batch=_BATCH, vectorized=True, axis=0,
                          confidence_level=CONFIDENCE, method="percentile", rng=rng)
    low, high = (np.asarray(end).reshape(-1)[inverse.reshape(-1)].reshape(x.shape[1:])
                 for end in (res.confidence_interval.low, res.confidence_interval.high))
    return median, back(low), back(high)
