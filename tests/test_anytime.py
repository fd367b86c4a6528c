"""A study against time and its tables: the history's clock, the anytime curves and their bootstrap bands, the
time to target, summary.csv's statistics, the cells' columns and report.md's warnings where the seeds make a
test powerless; each against an independent reference (hand-computed medians, numpy, scipy.stats.bootstrap,
exact p-values by enumeration)."""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from conftest import unrender
from scipy import stats
from test_studies import STUDY as SMALL

import curveplan
from curveplan.cli import main
from curveplan.schema import study_schema
from curveplan.studies import anytime, bootstrap, power, summary_rows
from curveplan.studies.store import current

CONFIG = {"scenario": {"name": "demo/slalom"}, "path": {"family": "bezier", "samples": 100},
          "optimizer": [{"name": "gwo", "population": 10, "iterations": 5, "seed": 3},
                        {"name": "ga", "population": 10, "iterations": 5, "seed": 4}]}


def test_the_history_records_the_runs_clock() -> None:
    for run in curveplan.run(CONFIG).runs:
        history = run.evaluation_history
        times = [row[3] for row in history]
        assert all(len(row) == 4 for row in history) and times[0] > 0
        assert all(a <= b for a, b in zip(times, times[1:]))  # non-decreasing
        assert times[-1] <= run.seconds  # the same clock as the run's seconds, which ends after verifying
        assert [row[0] for row in history][-1] == run.result.nfev
        assert run.to_dict()["evaluation_history"] == [list(row) for row in history]


def _record(history: list[list[Any]], *, seed: int = 0, label: str = "a", ok: bool = True) -> dict[str, Any]:
    return {"scenario": "s", "label": label, "seed": seed, "feasible": ok, "verified": ok if ok else False,
            "evaluation_history": history}


#: Three runs by hand: evaluations, fitness, ratio (None before a feasible route), seconds.
RUNS = [_record([[10, 0.1, None, 0.5], [20, 0.2, 1.30, 0.7], [30, 0.3, 1.04, 0.9]], seed=0),
        _record([[10, 0.1, 1.20, 0.2], [20, 0.2, 1.008, 0.4], [30, 0.2, 1.008, 0.6]], seed=1),
        # its final route failed verification: its history counts for nothing
        _record([[10, 0.5, 1.001, 0.1], [30, 0.5, 1.001, 0.3]], seed=2, ok=False)]


def test_best_ratio_follows_the_history_on_both_axes() -> None:
    ratio = anytime.best_ratio(RUNS, "evaluations", np.array([5, 10, 19, 20, 30, 40]))
    inf = math.inf
    assert ratio.tolist() == [[inf, inf, inf, 1.30, 1.04, 1.04], [inf, 1.20, 1.20, 1.008, 1.008, 1.008],
                              [inf] * 6]
    ratio = anytime.best_ratio(RUNS, "seconds", np.array([0.1, 0.2, 0.5, 0.7, 0.95]))
    assert ratio.tolist() == [[inf, inf, inf, 1.30, 1.04], [inf, 1.20, 1.008, 1.008, 1.008], [inf] * 5]


def test_grids_span_the_histories() -> None:
    evaluations = anytime.grid(RUNS, "evaluations")
    assert evaluations[0] == 1 and evaluations[-1] == 30 and np.all(np.diff(evaluations) > 0)
    seconds = anytime.grid(RUNS, "seconds")
    assert seconds[0] == pytest.approx(0.1) and seconds[-1] == pytest.approx(0.9) and seconds.size == 200
    assert np.allclose(np.diff(np.log(seconds)), np.log(9) / 199)  # evenly spaced on a log scale


def test_time_to_target_by_hand() -> None:
    assert anytime.time_to_target(RUNS[0], 1.05) == (30, 0.9)
    assert anytime.time_to_target(RUNS[1], 1.05) == (20, 0.4)
    assert anytime.time_to_target(RUNS[0], 1.01) is None
    assert anytime.time_to_target(RUNS[2], 1.05) is None  # failed verification: reaches nothing
    rows = anytime.target_rows(RUNS, (1.05, 1.01))
    assert [(r["target"], r["runs"], r["reached"]) for r in rows] == [(1.05, 3, 2), (1.01, 3, 1)]
    assert rows[0]["evaluations_median"] == 25.0 and rows[0]["seconds_median"] == pytest.approx(0.65)
    assert rows[1]["evaluations_median"] == 20.0 and rows[1]["seconds_median"] == pytest.approx(0.4)
    assert rows[0]["reached_rate"] == pytest.approx(2 / 3)
    none = anytime.target_rows(RUNS[2:], (1.05,))
    assert none[0]["reached"] == 0 and none[0]["evaluations_median"] is None


@pytest.mark.parametrize("runs", [RUNS[2:], [RUNS[2]] * 7, [_record([[10, 0.1, 1.2, 0.3]])], RUNS],
                         ids=["failed", "failed-7", "one-row", "mixed"])
def test_the_figure_draws_whatever_the_runs_reached(runs) -> None:
    import io

    fig = anytime.anytime_figure({"s": {"a": runs, "b": RUNS[:2]} if len(runs) > 1 else {"a": runs}}, (1.05,),
                                 bootstrap.study_rng([0]))
    fig.savefig(io.BytesIO(), format="png")  # drawing is where an empty log-scaled panel fails
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[0] == (f"a ({len(runs)} runs)" if len(runs) >= bootstrap.MIN_RUNS
                         else f"a ({len(runs)} runs: no band, needs {bootstrap.MIN_RUNS})")


def test_median_interval_is_scipys_percentile_bootstrap() -> None:
    sample = np.array([1.31, 1.02, 1.17, 1.05, 1.44, 1.09, 1.21, 1.03])
    median, low, high = bootstrap.median_interval(sample, bootstrap.study_rng(range(8)))
    reference = stats.bootstrap((sample,), np.median, method="percentile", n_resamples=bootstrap.RESAMPLES,
                                rng=np.random.default_rng(list(range(8))))
    assert median == pytest.approx(1.13)  # the mean of the two middle values, 1.09 and 1.17
    assert low == pytest.approx(reference.confidence_interval.low)
    assert high == pytest.approx(reference.confidence_interval.high)
    # column by column (repeated columns bootstrapped once): each column's interval is scipy's of that column
    columns = np.stack([sample, sample[::-1] + 0.5, sample, np.full(8, 1.2)], axis=1)
    medians, lows, highs = bootstrap.median_interval(columns, bootstrap.study_rng([0]))
    for j in range(columns.shape[1]):
        alone = stats.bootstrap((columns[:, j],), np.median, method="percentile", n_resamples=bootstrap.RESAMPLES,
                                rng=np.random.default_rng([0])).confidence_interval
        assert medians[j] == pytest.approx(np.median(columns[:, j]))
        assert (lows[j], highs[j]) == pytest.approx((alone.low, alone.high))


def test_infinite_values_are_the_largest() -> None:
    sample = np.array([1.2, 1.1, np.inf, 1.4, np.inf, 1.05, 1.3, np.inf])
    median, low, high = bootstrap.median_interval(sample, bootstrap.study_rng([1]))
    # any stand-in above the finite values gives the same order statistics: 1e9 here
    stand_in = np.where(np.isinf(sample), 1e9, sample)
    reference = stats.bootstrap((stand_in,), np.median, method="percentile", n_resamples=bootstrap.RESAMPLES,
                                rng=np.random.default_rng([1])).confidence_interval
    back = [math.inf if v > 1.4 else v for v in (reference.low, reference.high)]
    assert median == pytest.approx(1.35) and [low, high] == pytest.approx(back)
    assert high == math.inf  # some resamples' medians are runs that reached nothing
    never, lo, hi = bootstrap.median_interval(np.full(8, np.inf), bootstrap.study_rng([1]))
    assert never == lo == hi == math.inf


def test_too_few_runs_get_no_interval_and_why_six() -> None:
    median, low, high = bootstrap.median_interval([1.1, 1.3, 1.2, 1.5, 1.0], bootstrap.study_rng([0]))
    assert median == pytest.approx(1.2) and low is None and high is None
    # the chance that a resample's median is the smallest value, by enumerating every resample
    for n in range(2, 7):
        draws = np.array(list(itertools.product(range(n), repeat=n)))
        share = np.mean(np.median(draws, axis=1) == 0)
        assert bootstrap.min_tail(n) == pytest.approx(share)
    tails = {n: bootstrap.min_tail(n) for n in range(2, 12)}
    assert bootstrap.MIN_RUNS == min(n for n, t in tails.items() if t < (1 - bootstrap.CONFIDENCE) / 2)
    assert all(tails[n] < 0.025 for n in range(bootstrap.MIN_RUNS, 12))


def _wilcoxon_min_p(n: int) -> float:
    """The exact two-sided p of n differences all of one sign, by enumerating the 2^n sign patterns."""
    ranks = np.arange(1, n + 1)
    w = np.array([ranks[np.array(signs, dtype=bool)].sum() for signs in itertools.product((0, 1), repeat=n)])
    return min(1.0, 2 * np.mean(w <= 0))


def test_smallest_p_values_by_enumeration_and_scipy() -> None:
    for n in range(1, 11):
        assert power.min_p_wilcoxon(n) == pytest.approx(_wilcoxon_min_p(n))
    assert power.min_p_wilcoxon(5) == 0.0625
    for n in (5, 6, 8):
        diffs = np.arange(1.0, n + 1)  # all positive, distinct: the most extreme sample
        assert power.min_p_wilcoxon(n) == pytest.approx(stats.wilcoxon(diffs).pvalue)
    for m, n in ((3, 3), (2, 5), (4, 4)):
        splits = list(itertools.combinations(range(m + n), m))  # every assignment of ranks to the first sample
        extreme = sum(1 for s in splits if set(s) in (set(range(m)), set(range(n, m + n))))
        assert power.min_p_mannwhitney(m, n) == pytest.approx(extreme / len(splits))
        a, b = np.arange(m), np.arange(m, m + n)
        assert power.min_p_mannwhitney(m, n) == pytest.approx(stats.mannwhitneyu(a, b).pvalue)


def _tests(seeds: int, pairs: int) -> list[dict[str, Any]]:
    rows = [{"scenario": "s", "a": f"x{i}", "b": f"y{i}", "test": "wilcoxon", "n_a": seeds, "n_b": seeds}
            for i in range(pairs)]
    return [*rows, {"scenario": "s", "a": "", "b": "", "test": "friedman (blocks: seeds)", "n_a": seeds, "n_b": 3}]


def test_powerless_groups() -> None:
    (five,) = power.powerless(_tests(5, 1))
    assert five["min_p"] == 0.0625 and five["min_p_holm"] == 0.0625 and five["n"] == 5
    assert power.powerless(_tests(6, 1)) == []  # 0.03125 < 0.05 with a single comparison
    (six,) = power.powerless(_tests(6, 3))  # but Holm over three: 0.09375
    assert six["min_p_holm"] == pytest.approx(0.09375) and six["comparisons"] == 3
    assert power.powerless(_tests(10, 6)) == []


def test_summary_statistics_against_numpy_and_scipy() -> None:
    ratios = [1.31, 1.02, 1.17, 1.05, 1.44, 1.09, 1.21]
    records = [{"scenario": "s", "label": "a", "seed": i, "feasible": True, "verified": True, "ratio": r,
                "length": 10 * r, "first_feasible_evaluation": 5, "seconds": 0.5 + i}
               for i, r in enumerate(ratios)]
    records.append({**records[0], "seed": 7, "feasible": False, "verified": None, "ratio": None, "length": None,
                    "seconds": 3.0})
    (row,) = summary_rows(records)
    x = np.array(ratios)
    assert row["ratio_median"] == 1.17 and row["ratio_mean"] == pytest.approx(x.mean())
    assert row["ratio_sd"] == pytest.approx(x.std(ddof=1))
    assert row["ratio_q1"] == pytest.approx(1.07) and row["ratio_q3"] == pytest.approx(1.26)  # linear: by hand
    reference = stats.bootstrap((x,), np.median, method="percentile", n_resamples=bootstrap.RESAMPLES,
                                rng=np.random.default_rng(list(range(8)))).confidence_interval
    assert (row["ratio_median_low"], row["ratio_median_high"]) == pytest.approx((reference.low, reference.high))
    seconds = np.array([0.5 + i for i in range(7)] + [3.0])
    assert row["seconds_median"] == pytest.approx(np.median(seconds))
    assert row["seconds_mean"] == pytest.approx(seconds.mean()) and row["seconds_sd"] == pytest.approx(
        seconds.std(ddof=1))
    assert (row["seconds_q1"], row["seconds_q3"]) == pytest.approx(tuple(np.percentile(seconds, [25, 75])))
    (few,) = summary_rows(records[:2])
    assert few["ratio_median_low"] is None and few["ratio_sd"] == pytest.approx(np.std(ratios[:2], ddof=1))


def test_older_records_are_rerun() -> None:
    fields = {k: None for k in curveplan.studies.RECORD_FIELDS}
    assert current({**fields, "evaluation_history": [[10, 0.1, None, 0.2]]})
    assert not current({**fields, "evaluation_history": [[10, 0.1, None]]})  # schema 2: no clock
    assert not current({k: v for k, v in fields.items() if k != "fun"})


def test_the_study_schema_takes_targets() -> None:
    validator = jsonschema.Draft202012Validator(study_schema())
    study = {"scenario": {"name": "demo/slalom"}, "optimizer": {"name": "ga"}, "study": {"targets": [1.05]}}
    assert not list(validator.iter_errors(study))
    for bad in ([1.0], [], [1.05, 1.05], 1.05):
        assert list(validator.iter_errors({**study, "study": {"targets": bad}})), bad


#: test_studies' small study at 3 seeds, two targets and a grid key of one value (a column all the same).
STUDY = SMALL.replace("seeds = 2", "seeds = 3\ntargets = [1.1, 1.02]").replace(
    '"optimizer.name" = ["ga", "gwo"]', '"optimizer.name" = ["ga", "gwo"]\n"optimizer.population" = [10]')
STUDY = STUDY[:STUDY.index("[[study.variants]]")]  # no variants


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_curveplan_study_writes_the_tables_against_time(tmp_path, capsys, monkeypatch) -> None:
    unrender(monkeypatch, keep=("anytime.png",))  # the one figure read here
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out), "--quiet"]) == 0
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    runs = _csv(out / "runs.csv")
    assert list(runs[0])[:4] == ["scenario", "label", "optimizer.name", "optimizer.population"]
    assert [(r["optimizer.name"], r["optimizer.population"]) for r in runs] == [("ga", "10")] * 3 + [("gwo", "10")] * 3
    # targets.csv: the first history row at or below each target, medians by hand
    targets = _csv(out / "targets.csv")
    assert [(t["label"], float(t["target"])) for t in targets] == [
        ("ga/10", 1.1), ("ga/10", 1.02), ("gwo/10", 1.1), ("gwo/10", 1.02)]
    for t in targets:
        hits = []
        for r in (r for r in records if r["label"] == t["label"] and r["feasible"] and r["verified"]):
            first = next((row for row in r["evaluation_history"]
                          if row[2] is not None and row[2] <= float(t["target"])), None)
            if first is not None:
                hits.append(first)
        assert int(t["reached"]) == len(hits) and int(t["runs"]) == 3
        if hits:
            assert float(t["evaluations_median"]) == np.median([h[0] for h in hits])
            assert float(t["seconds_median"]) == pytest.approx(np.median([h[3] for h in hits]))
    summary = _csv(out / "summary.csv")
    for s in summary:
        ok = [float(r["ratio"]) for r in runs if r["label"] == s["label"] and r["feasible"] == "true"
              and r["verified"] != "false"]
        assert float(s["ratio_mean"]) == pytest.approx(np.mean(ok)) and s["ratio_median_low"] == ""  # 3 < 6
    report = (out / "report.md").read_text()
    assert "## Time to target" in report and "| test/mixed | ga/10 | 1.1 |" in report
    assert "Wilcoxon signed-rank" in report and "Holm" in report
    assert ("**Warning, test/mixed**: with 3 pairs the smallest p the wilcoxon test can give is 0.25, 0.25 after "
            "Holm over 1 comparison(s)") in report
    assert (out / "anytime.png").stat().st_size > 1000
    assert json.loads((out / "study.json").read_text())["targets"] == [1.1, 1.02]
