"""A study's cells compared across scenes (curveplan.studies.across): the performance profile, the ECDF of
(scene, target) pairs, the ranks and the Friedman and post-hoc tests, against values worked out by hand, scipy
and properties that hold for any records; the [study] keys and the report's one figure per question."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import unrender
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy import stats
from test_studies import STUDY as BASE

import curveplan
from curveplan.cli import main
from curveplan.errors import ConfigError
from curveplan.studies.across import (
    ecdfs,
    friedman_across,
    has_times,
    performance_profile,
    posthoc_tests,
    scene_table,
    summary_across,
    write_across,
)
from curveplan.tables import parse_study

FAIL = None


def record(scenario: str, label: str, seed: int, length: float | None, history: list[list[Any]] | None = None,
           *, bound: float = 10.0, evaluations: int = 100, ratio: float | None = None) -> dict[str, Any]:
    """A run's record as runs.jsonl holds it, with only what the comparison reads; *length* None: failed."""
    ok = length is not None
    return {"scenario": scenario, "label": label, "seed": seed, "feasible": ok, "verified": True if ok else None,
            "length": length, "ratio": (ratio if ratio is not None else length / bound) if ok else None,
            "evaluations": evaluations, "seconds": 1.0,
            "evaluation_history": history or [[evaluations, 0.0, (length / bound) if ok else None]]}


#: Three scenes x three cells x two seeds. The cells' median lengths (failure: inf), and so by hand:
#:   scene A: x 10, y 11, z inf  -> performance ratios 1, 1.1, inf;  ranks 1, 2, 3
#:   scene B: x 12, y 12, z 15   -> ratios 1, 1, 1.25;               ranks 1.5, 1.5, 3
#:   scene C: x inf, y 20, z 10  -> ratios inf, 2, 1;                ranks 3, 2, 1
LENGTHS = {"A": {"x": (10, 10), "y": (11, 11), "z": (FAIL, FAIL)},
           "B": {"x": (12, 12), "y": (11, 13), "z": (15, 15)},
           "C": {"x": (FAIL, 10), "y": (20, 20), "z": (10, 10)}}


def hand_records() -> list[dict[str, Any]]:
    return [record(scene, label, seed, length) for scene, cells in LENGTHS.items() for label, runs in cells.items()
            for seed, length in enumerate(runs)]


def test_scene_table_profile_and_ranks_by_hand() -> None:
    table = scene_table(hand_records())
    assert table.scenes == ("A", "B", "C") and table.labels == ("x", "y", "z")
    inf = math.inf
    assert table.measure.tolist() == [[10, 11, inf], [12, 12, 15], [inf, 20, 10]]  # (inf + 10) / 2 is inf
    assert table.ratios() == pytest.approx(np.array([[1, 1.1, inf], [1, 1, 1.25], [inf, 2, 1]]))
    rho = performance_profile(table.ratios(), [1.0, 1.1, 1.2, 1.25, 2.0, 100.0])
    assert (rho * 3).tolist() == pytest.approx(np.array([[2, 2, 2, 2, 2, 2],  # scenes within tau, of 3
                                                         [1, 2, 2, 2, 3, 3],
                                                         [1, 1, 1, 2, 2, 2]]))
    assert table.average_ranks() == pytest.approx([5.5 / 3, 5.5 / 3, 7 / 3])
    summary = summary_across(hand_records(), table)
    assert [(r["runs"], r["successes"], r["scenes_solved"], r["scenes_best"]) for r in summary] == \
        [(6, 5, 2, 2), (6, 6, 3, 1), (6, 4, 2, 1)]
    assert summary[0]["ratio_median"] == pytest.approx(np.median([1.0, 1.0, 1.2, 1.2, 1.0]))


def test_friedman_matches_scipy_and_the_formula() -> None:
    table = scene_table(hand_records())
    row = friedman_across(table)
    assert row is not None and (row["scenes"], row["cells"]) == (3, 3)
    expected = stats.friedmanchisquare([10, 12, 1e9], [11, 12, 20], [1e9, 15, 10])  # inf: any larger length
    assert row["statistic"] == pytest.approx(expected.statistic) and row["p"] == pytest.approx(expected.pvalue)
    # without ties, the textbook statistic 12 / (N k (k + 1)) sum R_j^2 - 3 N (k + 1) over rank sums R_j
    ordered = [record(s, label, 0, length) for s in "ABCD"
               for label, length in zip("xyz", (10, 11, 12) if s != "D" else (11, 10, 12))]
    sums = np.array([1 + 1 + 1 + 2, 2 + 2 + 2 + 1, 3 * 4])
    by_hand = 12 / (4 * 3 * 4) * float(np.sum(sums ** 2)) - 3 * 4 * 4
    assert friedman_across(scene_table(ordered))["statistic"] == pytest.approx(by_hand)  # type: ignore[index]
    assert friedman_across(scene_table([r for r in ordered if r["label"] != "z"])) is None  # two cells


def _dominance(scenes: int = 4) -> list[dict[str, Any]]:
    """x shorter than y shorter than z on every scene: average ranks 1, 2, 3."""
    return [record(f"s{i}", label, 0, length) for i in range(scenes) for label, length in zip("xyz", (10, 11, 12))]


def test_posthoc_z_test_by_hand() -> None:
    table = scene_table(_dominance())
    # k = 3 cells, N = 4 scenes: standard error sqrt(k (k + 1) / (6 N)) = sqrt(1/2); z = rank difference / it
    rows = posthoc_tests(table, "all")
    assert [(r["a"], r["b"]) for r in rows] == [("x", "y"), ("x", "z"), ("y", "z")]
    assert [r["statistic"] for r in rows] == pytest.approx([-math.sqrt(2), -2 * math.sqrt(2), -math.sqrt(2)])
    assert [r["p"] for r in rows] == pytest.approx([0.157299, 0.004678, 0.157299], abs=1e-6)  # normal tables
    assert [r["p_holm"] for r in rows] == pytest.approx([0.314598, 0.014033, 0.314598], abs=1e-6)
    control = posthoc_tests(table, "control", "z")
    assert [(r["a"], r["b"]) for r in control] == [("z", "x"), ("z", "y")]
    assert [r["p_holm"] for r in control] == pytest.approx([0.009355, 0.157299], abs=1e-6)
    with pytest.raises(ValueError, match="'w' is not a cell; the cells: x, y, z"):
        posthoc_tests(table, "control", "w")


def test_ecdf_of_scene_target_pairs_by_hand() -> None:
    runs = [  # cell x: two scenes, two runs each, targets 1.05 and 1.2: 4 pairs, each run 1/8 of the total
        record("A", "x", 0, 10.2, [[10, 0, None, 0.1], [20, 0, 1.3, 0.2], [40, 0, 1.1, 0.4], [80, 0, 1.02, 0.8]]),
        record("A", "x", 1, FAIL, [[10, 0, 1.0, 0.1]]),  # reported no feasible route: reaches no target
        record("B", "x", 0, 11.0, [[5, 0, 1.1, 0.05]]),
        record("B", "x", 1, 10.4, [[5, 0, 1.5, 0.05], [50, 0, 1.3, 0.5]], evaluations=60),  # polished to 1.04
    ]
    runs[3]["seconds"] = 0.7
    curve = ecdfs(runs, [1.05, 1.2])["x"]
    assert curve.pairs == 4 and curve.points.tolist() == [5, 40, 60, 60, 80]
    budgets = [1, 5, 39, 40, 59, 60, 79, 80, 1000]
    assert (curve(np.array(budgets)) * 8).tolist() == pytest.approx([0, 1, 1, 2, 2, 4, 4, 5, 5])
    assert curve.final == pytest.approx(5 / 8)
    assert has_times(runs)
    timed = ecdfs(runs, [1.05, 1.2], "seconds")["x"]
    assert timed.points.tolist() == pytest.approx([0.05, 0.4, 0.7, 0.7, 0.8])
    three = [dict(r, evaluation_history=[row[:3] for row in r["evaluation_history"]]) for r in runs]
    assert not has_times(three)
    with pytest.raises(ValueError, match="no time"):
        ecdfs(three, [1.05], "seconds")


def test_a_route_that_fails_verification_reaches_no_target() -> None:
    run = record("A", "x", 0, 10.0)
    run["verified"] = False
    assert ecdfs([run], [1.5])["x"].final == 0.0


@st.composite
def studies_(draw: st.DrawFn) -> list[dict[str, Any]]:
    scenes, cells, seeds = draw(st.integers(1, 5)), draw(st.integers(2, 4)), draw(st.integers(1, 4))
    length = st.one_of(st.none(), st.floats(10.0, 30.0, allow_nan=False))
    return [record(f"s{s}", f"c{c}", seed, draw(length), bound=10.0) for s in range(scenes) for c in range(cells)
            for seed in range(seeds)]


@settings(max_examples=60, deadline=None)
@given(studies_(), st.lists(st.floats(1.0, 5.0), min_size=1, max_size=6))
def test_profile_properties(records, taus) -> None:
    table = scene_table(records)
    ratios = table.ratios()
    grid = np.sort(np.array([1.0, *taus, 1e12]))
    rho = performance_profile(ratios, grid)
    assert np.all(np.diff(rho, axis=1) >= 0)  # monotone in tau
    solved = np.isfinite(table.measure).mean(axis=0)
    assert rho[:, -1] == pytest.approx(solved)  # reaches the share of scenes the cell solves
    assert np.all(rho[:, 0] <= solved) and np.all(rho[:, 0] >= 0)
    ranks = table.average_ranks()
    k = len(table.labels)
    assert ranks.sum() == pytest.approx(k * (k + 1) / 2) and np.all((ranks >= 1) & (ranks <= k))
    row = friedman_across(table)
    if len(table.scenes) >= 2 and k >= 3:  # scipy on the medians, a failure any length above every success
        medians = np.where(np.isfinite(table.measure), table.measure, 1e6)
        tied = np.all(medians == medians[:, :1])
        expected = (0.0, 1.0) if tied else tuple(stats.friedmanchisquare(*medians.T))
        assert row is not None and (row["statistic"], row["p"]) == pytest.approx(expected)
    else:
        assert row is None
    curves = ecdfs(records, [1.1, 2.0])
    tight, loose = ecdfs(records, [1.1]), ecdfs(records, [2.0])
    for label in curves:  # a looser target is reached no later; the pairs' ECDF is the targets' mean
        budgets = np.array([0.0, 100.0, 1e9])
        assert np.all(tight[label](budgets) <= loose[label](budgets))
        assert curves[label](budgets) == pytest.approx((tight[label](budgets) + loose[label](budgets)) / 2)
    for label, curve in curves.items():
        values = curve(np.array([0.0, 50.0, 100.0, 1e9]))
        assert np.all(np.diff(values) >= 0) and values[-1] == pytest.approx(curve.final)
        assert 0.0 <= curve.final <= 1.0 + 1e-12
        runs = [r for r in records if r["label"] == label]
        reached = np.mean([[r["ratio"] is not None and r["ratio"] <= t for r in runs] for t in (1.1, 2.0)])
        assert curve.final == pytest.approx(reached)  # every scene has as many runs: the share of (run, target)


@settings(max_examples=40, deadline=None)
@given(studies_(), st.integers(0, 3))
def test_a_cell_best_everywhere_has_profile_one_at_tau_one(records, best) -> None:
    labels = sorted({r["label"] for r in records})
    assume(best < len(labels))
    for r in records:  # the chosen cell: every run succeeds, shorter than any run of the others
        if r["label"] == labels[best]:
            r.update(feasible=True, verified=True, length=5.0, ratio=0.5)
    table = scene_table(records)
    c = table.labels.index(labels[best])
    assert performance_profile(table.ratios(), [1.0])[c, 0] == 1.0
    assert table.average_ranks()[c] == 1.0


# --- [study] keys and the report ----------------------------------------------------------------------------------

#: test_studies.py's study (two variants x two optimizers x two seeds) on three inline scenes instead of one.
STUDY = BASE[:BASE.index("[scenario]")] + BASE[BASE.index("[path]"):] + "".join(f"""
[[study.scenarios]]
name = "test/circle-{i}"
bounds = [0.0, 10.0, 0.0, 10.0]
start = [0.5, 0.5]
goal = [9.5, 9.5]
[[study.scenarios.obstacles]]
kind = "circle"
center = [{4.0 + i}, {5.5 - i}]
radius = 1.5
""" for i in range(3))


def _base() -> dict[str, Any]:
    return {"scenario": {"name": "demo/slalom"}, "optimizer": {"name": "ga"}, "study": {"seeds": 1}}


@pytest.mark.parametrize(("study", "message"), [
    ({"posthoc": "some"}, "study.posthoc: expected one of 'all', 'control', got 'some'"),
    ({"posthoc": "control"}, 'study.control: missing: posthoc = "control" compares every cell with'),
    ({"control": "ga"}, "study.control: is read only with posthoc = \"control\", not 'all'"),
    ({"posthoc": "control", "control": 3}, "study.control: expected a string or nothing, got 3"),
])
def test_posthoc_keys_are_checked(study, message) -> None:
    data = _base()
    data["study"].update(study)
    with pytest.raises(ConfigError) as err:
        parse_study(data)
    assert str(err.value).startswith(message)


def test_posthoc_keys_are_read() -> None:
    data = _base()
    data["study"].update(posthoc="control", control="ga")
    table, _ = parse_study(data)
    assert (table.posthoc, table.control) == ("control", "ga") and parse_study(_base())[0].posthoc == "all"
    checked = curveplan.load_study(data)
    assert (checked.posthoc, checked.control) == ("control", "ga")


def test_an_unknown_control_exits_2_naming_the_key_and_the_labels(tmp_path, capsys) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY.replace("seeds = 2", 'seeds = 2\nposthoc = "control"\ncontrol = "bezier/de"'))
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == (f"curveplan: error: {path}: study.control: 'bezier/de' is not a cell's label; the labels: "
                   "bezier/ga, bezier/gwo, bspline-5/ga, bspline-5/gwo\n")
    assert not (tmp_path / "out").exists()


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_a_three_scenario_study_writes_one_figure_per_question(tmp_path) -> None:
    from PIL import Image

    path, out = tmp_path / "study.toml", tmp_path / "out"
    path.write_text(STUDY.replace("seeds = 2", 'seeds = 2\nposthoc = "control"\ncontrol = "bezier/gwo"'))
    assert main(["study", str(path), "--out", str(out), "--quiet"]) == 0
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    timed = has_times(records)  # when the records carry time, the time ECDF is the fourth figure
    across = sorted(p.name for p in out.glob("across-*.png"))
    expected = ["across-ecdf-evaluations.png", "across-profile.png", "across-ranks.png"]
    assert across == sorted(expected + (["across-ecdf-seconds.png"] if timed else []))
    per_question = ["anytime.png", "ecdf.png", "ratio.png", "routes.png"]
    # every PNG in the folder: the four per-question figures and the across ones, none per scenario
    assert sorted(p.name for p in out.rglob("*.png")) == sorted(per_question + across)
    assert all((out / name).stat().st_size > 1000 for name in per_question + across)
    assert len(list(out.glob("*profile*"))) == 1 and len(list(out.glob("*ranks*.png"))) == 1
    report = (out / "report.md").read_text()
    assert report.count("## Across scenes") == 1 and all(f"![{name}]({name})" in report for name in across)
    assert all(report.count(f"![{name}]({name})") == 1 for name in per_question)
    # a row per scenario (figure size = panels x rows + the legend's and title's margins, at 110 dpi; 100 for
    # routes.png): the two targets make ecdf.png three panels wide, the four cells routes.png four
    sizes = {name: Image.open(out / name).size for name in per_question}
    assert sizes["ratio.png"] == (round(max(5.0, 0.9 * 4 + 2) * 110), round(3 * 4.0 * 110))
    assert sizes["anytime.png"] == (round((2 * 6.0 + 2.5) * 110), round((3 * 4.5 + 0.3) * 110))
    assert sizes["ecdf.png"] == (round((3 * 5.5 + 2.0) * 110), round((3 * 4.0 + 0.3) * 110))
    assert sizes["routes.png"] == (round(4 * 4.6 * 100), round((3 * 4.4 + 0.4) * 100))
    assert ("No ECDF against time" in report) is not timed
    tests = _csv(out / "across-tests.csv")
    assert tests[0]["test"] == "friedman" and [(t["a"], t["b"]) for t in tests[1:]] == \
        [("bezier/gwo", "bezier/ga"), ("bezier/gwo", "bspline-5/ga"), ("bezier/gwo", "bspline-5/gwo")]
    table = scene_table(records)
    assert table.scenes == ("test/circle-0", "test/circle-1", "test/circle-2")
    ranks = _csv(out / "across-ranks.csv")
    assert [float(r["average_rank"]) for r in ranks] == pytest.approx(table.average_ranks().tolist())
    summary = _csv(out / "across-summary.csv")
    assert [int(r["runs"]) for r in summary] == [6] * 4


@pytest.mark.xdist_group("cli-study")
def test_one_scenario_has_no_across_section(cli_study) -> None:
    out = cli_study["out"]  # test_studies.py's study of one scenario, with its report
    assert cli_study["status"] == 0 and (out / "report.md").exists()
    assert not list(out.glob("across-*")) and "Across scenes" not in (out / "report.md").read_text()


def test_write_across_draws_time_only_from_times(tmp_path, monkeypatch) -> None:
    # the one figure this test reads is rendered; the others (drawn by the three-scenario study's test) are
    # still built and written, as 1 x 1 PNGs
    unrender(monkeypatch, keep=("across-ecdf-seconds.png",))
    records = hand_records()
    lines = write_across(records, tmp_path, targets=[1.05, 1.2])
    assert not (tmp_path / "across-ecdf-seconds.png").exists() and any("No ECDF against time" in s for s in lines)
    for r in records:
        r["evaluation_history"] = [[*row, 0.5] for row in r["evaluation_history"]]
    lines = write_across(records, tmp_path, targets=[1.05, 1.2])
    assert (tmp_path / "across-ecdf-seconds.png").stat().st_size > 1000
    assert "![across-ecdf-seconds.png](across-ecdf-seconds.png)" in lines


def test_the_scenes_example_expands_as_documented() -> None:
    checked = curveplan.load_study(Path(__file__).parent.parent / "examples" / "study-scenes.toml")
    assert len(checked.cells) == 28 and len(checked.runs()) == 280
    assert len({c.scenario for c in checked.cells}) == 7 and (checked.posthoc, checked.control) == ("control",
                                                                                                    "bezier/ga")


def test_a_cell_has_one_colour_in_every_row_and_the_figure_one_legend() -> None:
    from curveplan.studies.anytime import anytime_figure
    from curveplan.studies.bootstrap import study_rng
    from curveplan.studies.figures import ecdf_figure
    from curveplan.studies.stats import groups

    # scene B lacks cell x and lists z first: colours by position in the row would give z x's colour there
    records = [dict(r, first_feasible_evaluation=50 if r["feasible"] else None,
                    evaluation_history=[[*row, 0.5] for row in r["evaluation_history"]])
               for r in hand_records() if (r["scenario"], r["label"]) != ("B", "x")]
    records.sort(key=lambda r: (r["scenario"], r["scenario"] == "B" and r["label"] != "z"))
    scenarios = groups(records)
    assert list(scenarios["B"]) == ["z", "y"]
    for fig, columns in ((anytime_figure(scenarios, (1.05,), study_rng([0, 1])), 2),
                         (ecdf_figure(scenarios, (1.05, 1.2)), 3)):
        assert len(fig.axes) == 3 * columns and len(fig.legends) == 1
        assert all(ax.get_legend() is None for ax in fig.axes)
        legend = [t.get_text().split(" ")[0] for t in fig.legends[0].get_texts()]
        assert legend == ["x", "y", "z"]  # each cell once, in the order the cells first appear
        for row, scene in enumerate("ABC"):
            ax = fig.axes[row * columns]
            assert ax.get_title().startswith(scene)
            colours = {line.get_label().split(" ")[0]: line.get_color() for line in ax.get_lines()
                       if not line.get_label().startswith("_")}
            assert colours == {label: f"C{'xyz'.index(label)}" for label in scenarios[scene]}


def test_a_figure_grows_with_its_rows_up_to_max_rows() -> None:
    from curveplan.studies.layout import MAX_COLUMNS, MAX_ROWS, rows_figure

    fig, panels = rows_figure(3, 2, 6.0, 4.5, extra_width=1.0, extra_height=0.5)
    assert panels.shape == (3, 2) and tuple(fig.get_size_inches()) == pytest.approx((13.0, 14.0))
    # beyond the caps, each cap on its own (a figure over both, 40 x 10 panels, cost 4 s to build)
    fig, panels = rows_figure(MAX_ROWS + 1, 1, 2.0, 1.0)
    assert panels.shape == (MAX_ROWS + 1, 1) and tuple(fig.get_size_inches()) == pytest.approx((2.0, 1.0 * MAX_ROWS))
    fig, panels = rows_figure(2, MAX_COLUMNS + 1, 2.0, 1.0)
    assert panels.shape == (2, MAX_COLUMNS + 1)
    assert tuple(fig.get_size_inches()) == pytest.approx((2.0 * MAX_COLUMNS, 2.0))
