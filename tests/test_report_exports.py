"""What a study's report writes beside report.md: the IOHprofiler export (read back as IOHanalyzer reads it),
the OMPL benchmark logs for Planner Arena (OMPL's parser reads them in tests/test_planner_arena.py) and the
figures of each cell's best and median route."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import unrender

import curveplan
from curveplan.studies import success
from curveplan.studies.ioh import IOH_HEADER, write_ioh
from curveplan.studies.routes import picks, routes_figure

#: This module on one worker (xdist group): its module fixture, the study, is computed once.
pytestmark = pytest.mark.xdist_group("report-exports")

#: Two families whose numbers of decision variables differ (4 and 10 in 2-D, 6 and 15 in 3-D) on a 2-D and a
#: 3-D scenario, three seeds (about 5 s with the report).
STUDY = {
    "path": {"samples": 100},
    "optimizer": {"name": "gwo", "population": 10, "iterations": 4},
    "study": {"seeds": 3,
              "variants": [{"label": "bezier", "path.family": "bezier"},
                           {"label": "bspline-5", "path.family": "bspline", "path.control_points": 5}],
              "scenarios": [
                  {"name": "test/circle", "bounds": [0.0, 10.0, 0.0, 10.0], "start": [0.5, 0.5], "goal": [9.5, 9.5],
                   "obstacles": [{"kind": "circle", "center": [5.0, 5.0], "radius": 1.5}]},
                  {"name": "test/small 3d", "bounds": [0.0, 10.0, 0.0, 10.0, 0.0, 6.0], "start": [0.5, 0.5, 1.0],
                   "goal": [9.5, 9.5, 2.0],
                   "obstacles": [{"kind": "prism", "vertices": [[3.0, 3.0], [6.0, 3.0], [6.0, 5.0], [3.0, 5.0]],
                                  "zmin": 0.0, "zmax": 4.0},
                                 {"kind": "sphere", "center": [3.0, 7.0, 3.0], "radius": 1.0}]}]},
}


@pytest.fixture(scope="module")
def done(tmp_path_factory: pytest.TempPathFactory) -> curveplan.StudyResult:
    """The study with its report; of the report's figures only routes.png (read below) is rendered."""
    with pytest.MonkeyPatch.context() as patch:
        unrender(patch, keep=("routes.png",))
        return curveplan.study(STUDY, tmp_path_factory.mktemp("study"))


# -- IOHprofiler -------------------------------------------------------------------------------------------------

def _read_info(path: Path) -> list[dict[str, Any]]:
    """A meta-data file as IOHanalyzer's read_IndexFile_IOH reads it: blocks of three lines, the first one
    name = value pairs (split at commas as CSV, then each at its first =, quotes ' removed), the second a
    comment starting with %, the third the data file's path and each run's instance:evaluations|best f(x)."""
    lines = path.read_text().splitlines()
    assert len(lines) % 3 == 0
    out = []
    for i in range(0, len(lines), 3):
        pairs = next(csv.reader([lines[i]], quotechar="'", skipinitialspace=True))
        header = {k.strip(): v.strip().replace("'", "") for k, v in (p.split("=", 1) for p in pairs)}
        assert lines[i + 1].startswith("%")
        datafile, *runs = [s.strip() for s in lines[i + 2].split(",")]
        out.append({**header, "datafile": path.parent / datafile,
                    "runs": [(int(r.split(":")[0]), int(r.split(":")[1].split("|")[0]), float(r.split("|")[1]))
                             for r in runs]})
    return out


def _blocks(path: Path) -> list[np.ndarray]:
    """The runs of a raw-data file: the rows between its separation lines, as (rows, 5) arrays."""
    blocks: list[list[list[float]]] = []
    for line in path.read_text().splitlines():
        if line.startswith('"function evaluation"'):
            assert line == IOH_HEADER
            blocks.append([])
        else:
            blocks[-1].append([float(v) for v in line.split(" ")])
    return [np.array(b) for b in blocks]


def test_ioh_export_puts_every_cell_on_one_problem_per_scenario(done) -> None:
    infos = [entry for path in sorted((done.folder / "ioh").rglob("*.info")) for entry in _read_info(path)]
    assert len(infos) == 4  # 2 cells x 2 scenarios
    by_function: dict[int, list[dict[str, Any]]] = {}
    for entry in infos:
        assert {"funcId", "DIM", "algId"} <= entry.keys() and entry["maximization"] == "T"
        by_function.setdefault(int(entry["funcId"]), []).append(entry)
    assert sorted(by_function) == [1, 2]
    for fid, scenario, dim in ((1, "test/circle", "2"), (2, "test/small 3d", "3")):
        entries = by_function[fid]
        # the fix: the families are two algorithms on one (function, dimension), not one dimension each
        assert sorted(e["algId"] for e in entries) == ["bezier", "bspline-5"]
        assert {e["DIM"] for e in entries} == {dim} and {e["funcName"] for e in entries} == {scenario.replace(
            "/", "-").replace(" ", "-")}
        variables = {e["algId"]: e["algInfo"].rsplit("; ", 1)[1] for e in entries}
        assert variables["bezier"] != variables["bspline-5"]  # what DIM used to be
        for entry in entries:
            records = [r for r in done.records if r["scenario"] == scenario and r["label"] == entry["algId"]]
            assert entry["datafile"].name == f"IOHprofiler_f{fid}_DIM{dim}.dat"
            blocks = _blocks(entry["datafile"])
            assert len(blocks) == len(records) == len(entry["runs"]) == 3
            for block, record, (instance, evaluations, best) in zip(blocks, records, entry["runs"]):
                assert instance == 1 and evaluations == record["evaluations"]
                assert best == pytest.approx(record["fitness"], rel=1e-9)
                assert block[-1, 0] == record["evaluations"]  # a block ends with the last evaluation
                assert np.all(np.diff(block[:, 0]) > 0) and np.all(np.diff(block[:, 2]) >= 0)  # best so far, max
                assert block[-1, 2] == pytest.approx(record["fitness"], rel=1e-9)


def test_ioh_export_replaces_the_last_one_and_keeps_labels_apart(done, tmp_path) -> None:
    stale = tmp_path / "ioh" / "a-cell-no-longer-there"
    stale.mkdir(parents=True)
    clash = [{**r, "label": "x/y" if r["label"] == "bezier" else "x-y"} for r in done.records]
    written = write_ioh(dataclasses.replace(done, records=tuple(clash)), tmp_path)
    assert not stale.exists()
    folders = sorted({p.relative_to(tmp_path / "ioh").parts[0] for p in written})
    assert folders == ["x-y", "x-y-2"]
    ids = {f: {e["algId"] for p in (tmp_path / "ioh" / f).glob("*.info") for e in _read_info(p)} for f in folders}
    assert ids == {"x-y": {"x/y"}, "x-y-2": {"x-y"}}


# -- Planner Arena -----------------------------------------------------------------------------------------------

def test_a_report_again_leaves_no_stale_log(done, tmp_path) -> None:
    from curveplan.studies.report import write_planner_arena

    (tmp_path / "planner-arena").mkdir()
    (tmp_path / "planner-arena" / "gone_scenario.log").write_text("old")
    written = write_planner_arena(done, tmp_path)
    assert sorted(p.name for p in (tmp_path / "planner-arena").iterdir()) == sorted(p.name for p in written)


# -- routes ------------------------------------------------------------------------------------------------------

def _run(seed: int, ratio: float | None, verified: bool | None = True) -> dict[str, Any]:
    return {"seed": seed, "ratio": ratio, "feasible": ratio is not None, "verified": verified, "params": [0.0]}


def test_picks_are_the_lowest_and_the_median_successful_ratio() -> None:
    runs = [_run(0, 1.3), _run(1, 1.1), _run(2, None, None), _run(3, 1.2), _run(4, 1.05, verified=False),
            _run(5, 1.4, verified=None)]
    chosen = picks(runs)
    assert [(which, r["seed"]) for which, r in chosen] == [("best", 1), ("median", 3)]  # 1.1 1.2 | 1.3 1.4
    assert [(w, r["seed"]) for w, r in picks([_run(0, 1.2), _run(1, 1.1)])] == [("best = median", 1)]
    assert picks([_run(0, None, None), _run(1, 1.0, verified=False)]) == []


def test_each_cell_s_routes_are_drawn_from_its_records(done) -> None:
    report = (done.folder / "report.md").read_text()
    assert report.count("![routes.png](routes.png)") == 1 and (done.folder / "routes.png").stat().st_size > 10_000
    assert not list(done.folder.glob("*-routes.png"))
    cells = {c.label: c for c in done.study.cells if c.scenario == "test/circle"}
    runs = {label: [r for r in done.records if r["scenario"] == "test/circle" and r["label"] == label]
            for label in cells}
    problems = {label: cell.problem() for label, cell in cells.items()}
    fig = routes_figure({"test/circle": runs}, {"test/circle": problems})
    drawn = 0
    for ax, (label, cell_runs) in zip(fig.axes, runs.items()):
        assert ax.get_title().startswith(f"test/circle\n{label}: {sum(success(r) for r in cell_runs)}/3 successful")
        lines = {line.get_label(): line for line in ax.get_lines()}
        for which, run in picks(cell_runs):
            line = lines[f"{which}: seed {run['seed']}, ratio {run['ratio']:.4f}"]
            xy = np.asarray(line.get_xydata())
            assert xy[0] == pytest.approx([0.5, 0.5]) and xy[-1] == pytest.approx([9.5, 9.5])
            # the drawn route is the run's: its length is the record's (sampled on 400 points, not 100)
            assert np.linalg.norm(np.diff(xy, axis=0), axis=1).sum() == pytest.approx(run["length"], rel=2e-3)
            drawn += 1
    assert drawn >= 2
