"""The paper's seven built-in cases (curveplan_builtins/scenarios/paper.toml) against the rules of issue 3, and the
``curveplan paper`` command, which runs the study files shipped in curveplan_builtins/studies."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
import shapely
from conftest import unrender

import curveplan
from curveplan.cli import main
from curveplan_builtins.paper import PUBLISHED, cases, load_studies

ROOT = pathlib.Path(__file__).resolve().parent.parent
CASES = cases()

#: (1) the kinds each case has, as the paper describes it (a triangle is a polygon of three vertices).
KINDS = {
    "paper/rectangle": {"rectangle"},
    "paper/circle": {"circle"},
    "paper/triangle": {"polygon"},
    "paper/curve-two-lines": {"curve-two-lines"},
    "paper/two-curves": {"two-curves"},
}
WITH_ROUTES = sorted(PUBLISHED)


def _config(case: str, family: str = "bezier") -> dict:
    return {"scenario": {"name": case}, "path": {"family": family, "samples": 700}, "optimizer": {"name": "ga"}}


def _problem(case: str, family: str = "bezier") -> curveplan.RouteProblem:
    return curveplan.build_problem(_config(case, family))


def _geometries(problem: curveplan.RouteProblem) -> list[shapely.Polygon]:
    return [shapely.Polygon(ob.outline(1e-6)) for ob in problem.scenario.obstacles]


def test_all_seven_cases_are_built_in() -> None:
    names = curveplan.get_plugin_manager(autoload=False).scenarios.names()
    assert set(CASES) <= set(names) and len(CASES) == 7
    for case in CASES:
        scenario = _problem(case).scenario
        assert scenario.description and scenario.control_bounds is not None


@pytest.mark.parametrize("case", CASES)
def test_rule_1_the_kinds_are_the_papers(case) -> None:
    obstacles = _problem(case).scenario.obstacles
    kinds = {ob.name for ob in obstacles}
    if case.startswith("paper/combination"):
        assert len(kinds) >= 2 and len(obstacles) >= 3
    else:
        assert kinds == KINDS[case] and len(obstacles) == 1
    if case == "paper/triangle":
        assert len(obstacles[0].vertices) == 3


@pytest.mark.parametrize("case", CASES)
def test_rule_2_the_straight_segment_collides(case) -> None:
    problem = _problem(case)
    start, goal = np.array(problem.scenario.start), np.array(problem.scenario.goal)
    segment = start + np.linspace(0.0, 1.0, 700)[:, None] * (goal - start)
    assert problem.model.inside(segment[None]).any()


@pytest.mark.parametrize("case", WITH_ROUTES)
def test_rule_3_both_published_routes_are_collision_free(case) -> None:
    for method, (fitness, params) in PUBLISHED[case]["bezier"].items():
        ev = curveplan.evaluate(_config(case), params)
        assert ev.feasible[0], method
        assert ev.fitness[0] == pytest.approx(fitness, rel=1e-3), method


@pytest.mark.parametrize("case", WITH_ROUTES)
def test_rule_4_the_better_published_route_is_tight(case) -> None:
    problem = _problem(case)
    fitness, params = max(PUBLISHED[case]["bezier"].values(), key=lambda v: v[0])
    route = shapely.LineString(problem.family.points(params, np.linspace(0.0, 1.0, 5000))[0])
    gap = min(shapely.distance(route, g) for g in _geometries(problem))
    span = float(np.hypot(*np.subtract(problem.scenario.goal, problem.scenario.start)))
    assert 0.0 < gap < 0.02 * span


def test_rule_5_combination_2_has_a_real_narrow_passage() -> None:
    problem = _problem("paper/combination-2")
    geoms = _geometries(problem)
    span = float(np.hypot(*np.subtract(problem.scenario.goal, problem.scenario.start)))
    routes = [shapely.LineString(problem.family.points(p, np.linspace(0.0, 1.0, 5000))[0])
              for _, p in PUBLISHED["paper/combination-2"]["bezier"].values()]
    passages = []
    for i in range(len(geoms)):
        for j in range(i + 1, len(geoms)):
            width = shapely.distance(geoms[i], geoms[j])
            if 0.0 < width < 0.1 * span:
                mouth = shapely.shortest_line(geoms[i], geoms[j])
                if any(route.intersects(mouth) for route in routes):
                    passages.append((i, j, width))
    assert passages, "no gap narrower than 10% of |SG| lies on a published route"


def test_rule_6_the_two_combination_cases_share_one_environment() -> None:
    one, two = (_problem(c).scenario for c in ("paper/combination-1", "paper/combination-2"))
    assert one.obstacles == two.obstacles and one.bounds == two.bounds
    assert one.control_bounds == two.control_bounds and one.start != two.start


def test_table_vi_polynomial_is_collision_free_on_combination_1() -> None:
    fitness, params = PUBLISHED["paper/combination-1"]["polynomial"]["ga"]
    ev = curveplan.evaluate(_config("paper/combination-1", "polynomial"), params)
    assert ev.feasible[0] and ev.fitness[0] == pytest.approx(fitness, abs=1e-5)


def test_no_quartic_route_avoids_the_triangle_on_a_grid() -> None:
    # The topological reason the paper's polynomial fails there: the triangle spans every x between goal and
    # start, below the goal's height at one end and above the start's at the other.
    problem = _problem("paper/triangle", "polynomial")
    axes = [np.linspace(lo, hi, 15) for lo, hi in zip(problem.lower, problem.upper)]
    X = np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 3)
    assert not problem.evaluate(X).feasible.any()


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_the_example_config_runs(tmp_path) -> None:
    assert main(["run", str(ROOT / "examples" / "paper-triangle.toml"), "--out", str(tmp_path), "--quiet"]) == 0
    data = json.loads((tmp_path / "result.json").read_text())
    assert [r["optimizer"] for r in data["runs"]] == ["ga", "gwo"] and data["runs"][0]["scenario"] == "paper/triangle"


#: `curveplan paper --seeds 3 --cases paper/triangle,paper/combination-1` as made by the command before it ran the
#: shipped study files (its own loop over run_optimizer, main at f62b83b): the table must not change. (The
#: table's "paper/" prefixes and last "|" are left out here, to keep the lines short.)
TABLE_3_SEEDS = """\
| triangle | bezier | GA | 0.15987 | 0.166926 | 0.166037 | 0.007750 (0.158732-0.166482) | 100% | 100% | 100%
| triangle | bezier | GWO | 0.1614 | 0.168599 | 0.168368 | 0.001446 (0.167037-0.168483) | 100% | 33% | 33%
| combination-1 | bezier | GA | 0.064472 | 0.069415 | 0.069202 | 0.000920 (0.068388-0.069309) | 100% | 67% | 67%
| combination-1 | bezier | GWO | 0.071091 | 0.074049 | 0.069303 | 0.006462 (0.065214-0.071676) | 100% | 67% | 67%
| combination-1 | polynomial | GA | 0.070343 | 0.062201 | 0.059729 | 0.001924 (0.059041-0.060965) | 100% | 67% | 67%
| combination-1 | polynomial | GWO | 0.074111 | 0.075039 | 0.073501 | 0.004279 (0.069991-0.074270) | 100% | 100% | 100%
| triangle | polynomial | GA | - | 0.000000 | 0.000000 | 0.000000 (0.000000-0.000000) | 0% | 0% | 0%
| triangle | polynomial | GWO | - | 0.000000 | 0.000000 | 0.000000 (0.000000-0.000000) | 0% | 0% | 0%
- paper/triangle: reached: better median 0.168368 (GWO) vs published best 0.161400; success 100% (need 100%)
- paper/combination-1: NOT reached: better median 0.069303 (GWO) vs published best 0.071091; success 100% (need 100%)
"""


#: The paper command's figures test_the_paper_command_makes_todays_table reads.
FIGURES = ("triangle-bezier-routes.png", "triangle-bezier-evolution.png", "combination-1-polynomial-routes.png",
           "triangle-published.png")


def test_the_paper_command_makes_todays_table(tmp_path, capsys, monkeypatch) -> None:
    unrender(monkeypatch, keep=FIGURES)  # the figures read here; the studies' reports are not
    out = tmp_path / "paper"
    assert main(["paper", "--seeds", "3", "--cases", "triangle,combination-1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out  # results on stdout
    assert "[1/4] paper/triangle (bezier)" in printed and "[4/4] paper/triangle (polynomial)" in printed
    md = (out / "paper.md").read_text()
    table = [line.replace("| paper/", "| ").removesuffix(" |") for line in md.splitlines()
             if line.startswith(("| paper/", "- paper/"))]
    assert "".join(line + "\n" for line in table) == TABLE_3_SEEDS
    assert "curveplan paper --seeds 3 --cases triangle,combination-1" in md and "seeds 0..2." in md
    data = json.loads((out / "paper.json").read_text())
    assert data["settings"] == {"population": 20, "iterations": 25, "samples": 700,
                                "ga": {"bits": 10, "mutation_rate": 0.1, "selection_rate": 0.5}, "gwo": {},
                                "seeds": 3, "checker": "analytic", "test": "samples", "constraint": "death"}
    rows = {(r["case"], r["family"], r["method"]): r for r in data["results"]}
    assert len(rows) == 8
    row = rows[("paper/combination-1", "bezier", "gwo")]
    assert row["published"] == 0.071091 and len(row["fitness"]) == 3 and len(row["history"][0]) == 26
    assert row["best"] == max(row["fitness"]) and row["best_params"] is not None
    # the same runs as curveplan run of the paper's settings, to the last digit
    config = {"scenario": {"name": "paper/triangle"}, "path": {"family": "bezier", "samples": 700},
              "checker": {"backend": "analytic", "test": "samples"}, "objective": {"constraint": "death"},
              "optimizer": [{"name": "ga", "label": f"ga {s}", "population": 20, "iterations": 25, "seed": s,
                             "bits": 10, "mutation_rate": 0.1, "selection_rate": 0.5} for s in range(3)]}
    alone = curveplan.run(config).runs
    got = rows[("paper/triangle", "bezier", "ga")]
    assert got["fitness"] == [r.result.fun for r in alone]
    assert got["history"] == [list(r.result.history) for r in alone]
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    runs = (out / "study" / "paper" / "runs.csv").read_text().splitlines()
    assert len(runs) == 1 + 2 * 2 * 3 and (out / "study" / "paper-polynomial" / "runs.jsonl").exists()


def test_the_shipped_study_files_are_the_papers_experiments() -> None:
    bezier, polynomial = load_studies()
    assert len(bezier.cells) == 14 and len(bezier.runs()) == 420 and bezier.seeds == tuple(range(30))
    assert [c.scenario for c in bezier.cells[::2]] == list(CASES)
    assert [(c.scenario, c.label) for c in polynomial.cells] == [
        ("paper/combination-1", "ga"), ("paper/combination-1", "gwo"), ("paper/triangle", "ga"),
        ("paper/triangle", "gwo")]
    assert all(c.config["path"]["family"] == "polynomial" for c in polynomial.cells)
    (only,) = load_studies(2, ["paper/rectangle"])
    assert only.seeds == (0, 1) and [c.scenario for c in only.cells] == ["paper/rectangle"] * 2
    assert only.source == "curveplan_builtins.studies/paper.toml"


@pytest.mark.usefixtures("unrendered_figures")  # reads what is written beside the figures
def test_the_paper_command_is_quiet_on_request(tmp_path, capsys) -> None:
    assert main(["paper", "--seeds", "1", "--cases", "rectangle", "--out", str(tmp_path), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


@pytest.mark.parametrize("args, expected", [(["--cases", "hexagon"], "--cases: unknown case 'hexagon'"),
                                            (["--seeds", "0"], "--seeds: expected an integer >= 1")])
def test_bad_paper_arguments_exit_2(args, expected, tmp_path, capsys) -> None:
    assert main(["paper", *args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err


@pytest.mark.slow
def test_the_published_paper_results_are_what_the_paper_command_makes(tmp_path) -> None:
    """docs/paper-results/paper.json is reproduced by `curveplan paper --seeds 30` (a slow study: run with
    ``pytest -m slow``), to 1e-9 relative: the last digits may move with the BLAS build and its threads."""
    from curveplan.cli import main

    assert main(["paper", "--seeds", "30", "--out", str(tmp_path / "paper"), "--quiet"]) == 0
    published = json.loads((ROOT / "docs" / "paper-results" / "paper.json").read_text())
    made = json.loads((tmp_path / "paper" / "paper.json").read_text())
    assert made["settings"] == published["settings"]
    for want, got in zip(published["results"], made["results"], strict=True):
        assert got.keys() == want.keys()
        for key in (k for k in want if "seconds" not in k):
            same = want[key] == got[key] or np.allclose(np.asarray(want[key], dtype=float),
                                                         np.asarray(got[key], dtype=float), rtol=1e-9, atol=0)
            assert same, (want["case"], want["method"], key)
