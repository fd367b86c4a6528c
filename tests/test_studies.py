"""Study files: parsing and checking, expansion into cells and runs, execution, resumption and the tables."""

from __future__ import annotations

import copy
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import curveplan
import curveplan.studies as studies
from curveplan.cli import main
from curveplan.errors import ConfigError
from curveplan.run import TIME_FIELDS, timeless
from curveplan.studies import runner

#: A small study: the mixed scenario, two variants x two optimizers x two seeds (8 runs, about a second).
STUDY = """
[scenario]
name = "test/mixed"
bounds = [0.0, 10.0, 0.0, 10.0]
start = [0.5, 0.5]
goal = [9.5, 9.5]
[[scenario.obstacles]]
kind = "circle"
center = [5.0, 5.0]
radius = 1.5

[path]
samples = 100

[optimizer]
name = "ga"
population = 10
iterations = 4

[study]
seeds = 2

[study.grid]
"optimizer.name" = ["ga", "gwo"]

[[study.variants]]
label = "bezier"
"path.family" = "bezier"

[[study.variants]]
label = "bspline-5"
"path.family" = "bspline"
"path.control_points" = 5
"""


def write(tmp_path: Path, text: str = STUDY, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def rows(path: Path, drop: tuple[str, ...] = TIME_FIELDS) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return [{k: v for k, v in row.items() if k not in drop} for row in csv.DictReader(fh)]


#: The study the CLI runs once per worker (conftest's cli_study): STUDY with six seeds (24 runs), enough for
#: the Wilcoxon tests of tests.csv.
SIX_SEEDS = STUDY.replace("seeds = 2", "seeds = 6")


def test_expansion_counts_and_labels(tmp_path) -> None:
    grid = '"optimizer.name" = ["ga", "gwo"]'
    text = STUDY.replace("seeds = 2", "seeds = [5, 7, 11]").replace(
        grid, grid + '\n"objective.constraint" = ["death", "graded"]')
    checked = curveplan.load_study(write(tmp_path, text))
    assert checked.seeds == (5, 7, 11)
    assert len(checked.cells) == 2 * 2 * 2 and len(checked.runs()) == 24
    labels = [c.label for c in checked.cells]
    assert labels[:4] == ["bezier/ga/death", "bezier/ga/graded", "bezier/gwo/death", "bezier/gwo/graded"]
    cell = checked.cells[-1]
    assert cell.label == "bspline-5/gwo/graded" and cell.config["path"]["family"] == "bspline"
    assert cell.config["path"]["control_points"] == 5 and cell.config["optimizer"][0]["name"] == "gwo"
    assert cell.config["objective"]["constraint"] == "graded"
    assert len({c.key(5) for c in checked.cells}) == 8 and cell.key(5) != cell.key(7)


def test_scenarios_cross_the_cells(tmp_path) -> None:
    scenario = STUDY[STUDY.index("[scenario]"):STUDY.index("[path]")]
    inline = scenario.replace("[scenario]", "[[study.scenarios]]").replace("[[scenario.obstacles]]",
                                                                          "[[study.scenarios.obstacles]]")
    text = STUDY.replace(scenario, "") + "\n" + inline + '\n[[study.scenarios]]\nname = "demo/five-obstacles"\n'
    checked = curveplan.load_study(write(tmp_path, text))
    assert [c.scenario for c in checked.cells] == ["test/mixed"] * 4 + ["demo/five-obstacles"] * 4
    assert len(checked.runs()) == 16
    with pytest.raises(ConfigError, match="one or the other"):
        curveplan.load_study(write(tmp_path, scenario + text))


def test_no_grid_no_variants_is_one_cell_named_by_the_optimizer(tmp_path) -> None:
    text = STUDY.split("[study.grid]")[0]
    checked = curveplan.load_study(write(tmp_path, text))
    assert [c.label for c in checked.cells] == ["ga"] and checked.seeds == (0, 1)
    assert curveplan.load_study(write(tmp_path, text.replace("seeds = 2\n", ""))).seeds == tuple(range(30))


@pytest.mark.parametrize(("change", "fragments"), [
    (('"path.control_points" = 5', '"path.control_points" = 0'),
     ("path.control_points", "cell 'bspline-5/ga'")),
    (('label = "bezier"\n"path.family" = "bezier"', 'label = "bezier"\n"path.family" = "bezier"\n"path.degree" = 0'),
     ("path.degree", "cell 'bezier/ga'")),
    (('"optimizer.name" = ["ga", "gwo"]', '"optimizer.name" = ["ga", "nope"]'),
     ("optimizer.name", "cell 'bezier/nope'")),
    (("seeds = 2", "seeds = 0"), ("study.seeds",)),
    (("seeds = 2", "seeds = [1, 1]"), ("study.seeds", "twice")),
    (("seeds = 2", "seeds = 2\nrepeats = 3"), ("study.repeats", "unknown key")),
    (("iterations = 4", "iterations = 4\nseed = 3"), ("optimizer.seed",)),
    (('"optimizer.name" = ["ga", "gwo"]', '"optimizer.name" = []'), ('study.grid."optimizer.name"', "non-empty")),
    (('"optimizer.name" = ["ga", "gwo"]', '"name" = ["ga"]'), ('study.grid."name"', "dotted")),
    (('label = "bspline-5"', 'label = "bezier"'), ("study.variants[1].label", "two variants")),
    (('"path.family" = "bspline"', '"optimizer.name" = "gwo"'), ('study.variants[1]."optimizer.name"', "grid")),
    (("start = [0.5, 0.5]", "start = [5.0, 5.0]"), ("scenario.start", "inside obstacle", "cell 'bezier/ga'")),
])
def test_mistakes_exit_2_naming_key_and_cell(tmp_path, capsys, change, fragments) -> None:
    path = write(tmp_path, STUDY.replace(*change))
    assert STUDY.replace(*change) != STUDY
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and err.startswith(f"curveplan: error: {path}: ")
    for fragment in fragments:
        assert fragment in err
    assert not (tmp_path / "out").exists()  # nothing ran


def test_an_optimizer_that_is_not_a_table_is_refused() -> None:
    with pytest.raises(ConfigError, match="optimizer: expected a table"):
        curveplan.load_study({"scenario": {"name": "demo/slalom"}, "optimizer": "ga", "study": {"seeds": 1}})
    with pytest.raises(ConfigError, match="study: missing required table"):
        curveplan.load_study({"scenario": {"name": "demo/slalom"}, "optimizer": {"name": "ga"}})


def test_two_optimizer_tables_are_refused(tmp_path) -> None:
    text = STUDY.replace("[optimizer]", "[[optimizer]]").replace("iterations = 4", "iterations = 4\n\n"
                                                                   "[[optimizer]]\nname = \"gwo\"")
    with pytest.raises(ConfigError, match="single \\[optimizer\\] table"):
        curveplan.load_study(write(tmp_path, text))


def test_a_run_equals_curveplan_run_of_its_config(tmp_path) -> None:
    checked = curveplan.load_study(write(tmp_path))
    cell = checked.cells[1]
    record = studies.execute({"key": "k", "label": cell.label, "config": cell.run_config(7), "seed": 7})
    run = curveplan.run(cell.run_config(7)).runs[0]
    alone = run.to_dict()
    for key in ("length", "fitness", "feasible", "verified", "ratio", "params", "evaluations", "samples_feasible",
                "continuous_feasible"):
        assert record[key] == alone[key], key
    assert timeless(record) == {**timeless(alone), "key": "k", "label": "bezier/gwo"}
    assert record["fun"] == run.result.fun and record["iteration_history"] == list(run.result.history)
    assert record["evaluation_history"][-1][0] == record["evaluations"]
    assert record["evaluation_history"][-1][1] == pytest.approx(max(run.result.history))


@pytest.fixture(scope="module")
def serial_study(tmp_path_factory) -> curveplan.StudyResult:
    """``curveplan.study`` of :data:`STUDY` (8 runs, no report) in one process, once for the tests that read
    it (in the xdist group "serial-study", so one worker runs it); they only read its folder."""
    folder = tmp_path_factory.mktemp("serial")
    return curveplan.study(write(folder), folder / "out", report=False)


@pytest.mark.xdist_group("serial-study")
def test_study_writes_tables(serial_study) -> None:
    result = serial_study
    out = result.folder
    assert result.ran == 8 and len(result.records) == 8
    assert {p.name for p in out.iterdir()} >= {"runs.csv", "runs.jsonl", "study.json", "summary.csv"}
    table = rows(out / "runs.csv", drop=())
    # the variant's label and what the cells set, as columns beside the label
    design = ["variant", "path.family", "optimizer.name", "path.control_points"]  # in the order cells set them
    assert list(table[0]) == [*studies.RUN_COLUMNS[:2], *design, *studies.RUN_COLUMNS[2:]] and len(table) == 8
    assert [(t["label"], t["variant"], t["path.family"], t["path.control_points"], t["optimizer.name"])
            for t in table[::2]] == [("bezier/ga", "bezier", "bezier", "", "ga"),
                                     ("bezier/gwo", "bezier", "bezier", "", "gwo"),
                                     ("bspline-5/ga", "bspline-5", "bspline", "5", "ga"),
                                     ("bspline-5/gwo", "bspline-5", "bspline", "5", "gwo")]
    lines = (out / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 8 and all(json.loads(line)["evaluation_history"] for line in lines)
    summary = rows(out / "summary.csv", drop=())
    assert [s["label"] for s in summary] == ["bezier/ga", "bezier/gwo", "bspline-5/ga", "bspline-5/gwo"]
    assert list(summary[0]) == [*studies.SUMMARY_COLUMNS[:2], *design, *studies.SUMMARY_COLUMNS[2:]]
    assert [s["path.control_points"] for s in summary] == ["", "", "5", "5"]
    for s in summary:
        runs = [r for r in result.records if r["label"] == s["label"]]
        ok = [r for r in runs if studies.success(r)]
        assert int(s["runs"]) == 2 and int(s["successes"]) == len(ok)
        if ok:
            assert float(s["ratio_median"]) == pytest.approx(np.median([r["ratio"] for r in ok]))
            assert float(s["length_best"]) == pytest.approx(min(r["length"] for r in ok))
    meta = json.loads((out / "study.json").read_text())
    assert len(meta["cells"]) == 4 and meta["seeds"] == [0, 1] and "numpy" in meta["versions"]


def test_wilson_interval() -> None:
    low, high = studies.wilson(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert studies.wilson(0, 5)[0] == 0.0 and studies.wilson(5, 5)[1] == 1.0
    assert all(math.isnan(v) for v in studies.wilson(0, 0))


@pytest.mark.xdist_group("serial-study")
def test_interrupted_study_resumes_with_only_the_missing_runs(tmp_path, monkeypatch, serial_study) -> None:
    path, out = write(tmp_path), tmp_path / "out"
    full = serial_study  # the same study, run without interruption
    real, calls = studies.execute, []

    def interrupted(task):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(task["key"])
        return real(task)

    monkeypatch.setattr(runner, "execute", interrupted)
    with pytest.raises(KeyboardInterrupt):
        curveplan.study(path, out, report=False)
    assert len((out / "runs.jsonl").read_text().splitlines()) == 3
    with open(out / "runs.jsonl", "a") as fh:  # a line cut short by a crash
        fh.write('{"key": "abc", "scen')
    monkeypatch.setattr(runner, "execute", lambda task: (calls.append(task["key"]), real(task))[1])
    resumed = curveplan.study(path, out, report=False)
    assert resumed.ran == 5 and len(set(calls)) == 8
    assert rows(out / "runs.csv") == rows(full.folder / "runs.csv")
    assert [r["key"] for r in resumed.records] == [r["key"] for r in full.records]
    again = curveplan.study(path, out, report=False)
    assert again.ran == 0 and rows(out / "runs.csv") == rows(full.folder / "runs.csv")


def test_a_changed_config_is_rerun_never_mixed_in(tmp_path) -> None:
    out = tmp_path / "out"
    first = curveplan.study(write(tmp_path), out, report=False)
    changed = STUDY.replace('"path.control_points" = 5', '"path.control_points" = 5\n"optimizer.population" = 12')
    second = curveplan.study(write(tmp_path, changed), out, report=False)
    assert second.ran == 4 and second.discarded == 4  # the two bspline cells, two seeds each
    assert [r["key"] for r in second.records[:4]] == [r["key"] for r in first.records[:4]]
    assert all(r["evaluations"] > 50 for r in second.records[4:])
    assert len((out / "runs.jsonl").read_text().splitlines()) == 8


@pytest.mark.parametrize("args", [["--jobs", "0"], []])
def test_bad_jobs_or_missing_file_exit_2(tmp_path, capsys, args) -> None:
    path = write(tmp_path) if args else tmp_path / "missing.toml"
    assert main(["study", str(path), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ("--jobs" in err if args else "no such file" in err)


def test_out_must_be_a_study_folder(tmp_path, capsys) -> None:
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main(["study", str(write(tmp_path)), "--out", str(tmp_path / "other")]) == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.xdist_group("cli-study")
def test_cli_study_prints_a_summary(cli_study, capsys) -> None:
    assert cli_study["status"] == 0
    printed = cli_study["stdout"]
    assert "4 cells x 6 seeds = 24 runs\n  24 run now" in printed and "bspline-5/gwo" in printed
    assert main(["study", str(cli_study["path"]), "--out", str(cli_study["out"]), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


def test_import_curveplan_leaves_heavy_modules_alone() -> None:
    import subprocess
    import sys

    code = ("import sys, curveplan; heavy = [m for m in ('tqdm', 'dask', 'scipy.stats', 'matplotlib.pyplot') "
            "if m in sys.modules]; print(heavy)")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "[]\n"


def test_studies_helpers_unchanged(mixed) -> None:
    config = curveplan.load_config(copy.deepcopy(mixed))
    assert len(studies.run_seeds(curveplan.build_problem(config), config.optimizers[0], [1, 2])) == 2


@pytest.mark.xdist_group("serial-study")
def test_jobs_give_the_same_runs_as_serial(tmp_path, serial_study) -> None:
    serial = serial_study
    pooled = curveplan.study(write(tmp_path), tmp_path / "pooled", jobs=2, report=False)
    assert pooled.ran == 8
    assert rows(tmp_path / "pooled" / "runs.csv") == rows(serial.folder / "runs.csv")
    assert [timeless(r) for r in pooled.records] == [timeless(r) for r in serial.records]


#: A plugin for the interruption tests: optimizer ``gate``, the built-in GWO, except where the environment has
#: STUDY_GATE="N,RECORDS,SIGNAL": a run that starts when the file RECORDS holds N lines (runs.jsonl: N runs
#: recorded) first sends SIGNAL to the process STUDY_GATE_PID (default: its own), once per study (a marker
#: file beside RECORDS). In its own process the signal stops it there and then (exactly N runs recorded); in
#: a Dask worker the run then never ends, so the study cannot end before the signal (at most one more run,
#: the other worker's, is recorded). No race with the study's end, however fast or loaded the machine.
_GATE = """
import os
import time
from pathlib import Path

import curveplan
from curveplan_builtins.optimizers.gwo import GreyWolf


class Gate(GreyWolf):
    name = "gate"

    def _optimize(self, search, rng):
        if os.environ.get("STUDY_GATE"):
            after, records, sig = os.environ["STUDY_GATE"].split(",")
            if Path(records).exists() and Path(records).read_text().count("\\n") >= int(after):
                pid = int(os.environ.get("STUDY_GATE_PID", os.getpid()))
                try:
                    os.close(os.open(records + ".gate", os.O_CREAT | os.O_EXCL))
                    os.kill(pid, int(sig))
                except FileExistsError:
                    pass
                if pid != os.getpid():
                    time.sleep(600)
        super()._optimize(search, rng)


@curveplan.hookimpl
def curveplan_register_optimizers():
    return [Gate]
"""

#: The interruption tests' study: 2 variants x 6 seeds, every run through the gate.
_GATED = STUDY.replace("seeds = 2", "seeds = 6").replace('["ga", "gwo"]', '["gate"]')


def _interrupted_study(folder: Path, path: Path, out: Path, options: list[str], after: int, sig: int,
                       ) -> tuple[int, str, int]:
    """``curveplan study`` in a subprocess that finds the gate plugin in *folder*, signalled by the gate with
    *sig* once *after* runs are recorded; its exit status, its stderr and how many runs it recorded."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "STUDY_GATE": f"{after},{out / 'runs.jsonl'},{int(sig)}",
           "PYTHONPATH": os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")])}
    code = ("import os, sys; os.environ['STUDY_GATE_PID'] = str(os.getpid()); from curveplan.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    done = subprocess.run([sys.executable, "-c", code, "study", str(path), "--out", str(out), *options, "--quiet"],
                          capture_output=True, text=True, env=env, timeout=300)  # a hang guard, not a measurement
    return done.returncode, done.stderr, (out / "runs.jsonl").read_text().count("\n")


def test_sigterm_then_rerun_does_only_the_missing_runs(tmp_path, install_plugin) -> None:
    import signal

    path, out = write(tmp_path, _GATED), tmp_path / "out"
    status, err, finished = _interrupted_study(install_plugin("study_gate", _GATE), path, out, [], 5, signal.SIGTERM)
    assert status == 130 and err.strip().splitlines()[-1] == (
        f"curveplan: error: interrupted: 5 of 12 runs are saved in {out}; run the same command again to do the "
        "other 7")
    assert finished == 5
    resumed = curveplan.study(path, out, report=False)
    assert resumed.ran == 12 - 5 and len(resumed.records) == 12
    reference = curveplan.study(path, tmp_path / "reference", report=False)
    assert rows(out / "runs.csv") == rows(tmp_path / "reference" / "runs.csv") and reference.ran == 12


def test_holm_and_vargha_delaney() -> None:
    from curveplan.studies.stats import holm, vargha_delaney

    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, float("nan")]) == pytest.approx([1.0, 1.0])
    assert vargha_delaney([1, 2], [3, 4]) == 1.0 and vargha_delaney([3, 4], [1, 2]) == 0.0
    assert vargha_delaney([1, 2], [1, 2]) == 0.5


@pytest.mark.xdist_group("cli-study")
def test_tests_csv_matches_scipy(cli_study) -> None:
    from scipy import stats

    from curveplan.studies.stats import scores

    out = cli_study["out"]
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(records) == 24
    table = rows(out / "tests.csv", drop=())
    pairs = [t for t in table if t["a"]]
    assert len(pairs) == 6 and all(t["test"] == "wilcoxon" for t in pairs)
    score = scores(records)["test/mixed"]
    for t in pairs:
        a, b = score[t["a"]], score[t["b"]]
        x, y = np.array([a[s] for s in range(6)]), np.array([b[s] for s in range(6)])
        expected = 1.0 if np.all(x == y) else stats.wilcoxon(x, y).pvalue
        assert float(t["p"]) == pytest.approx(expected)
        assert float(t["p_holm"]) >= float(t["p"]) - 1e-12
    friedman = [t for t in table if t["test"].startswith("friedman")]
    assert len(friedman) == 1 and friedman[0]["test"] == "friedman (blocks: seeds)"
    matrix = np.array([[score[label][s] for label in score] for s in range(6)])
    assert float(friedman[0]["p"]) == pytest.approx(stats.friedmanchisquare(*matrix.T).pvalue)
    ranks = rows(out / "ranks.csv", drop=())
    assert float(ranks[0]["average_rank"]) == pytest.approx(np.apply_along_axis(stats.rankdata, 1, matrix).mean(0)[0])
    report = (out / "report.md").read_text()
    for fragment in ("## Summary", "## Pairwise tests", "Friedman test"):
        assert fragment in report
    for name in ("ratio.png", "anytime.png", "ecdf.png"):
        assert report.count(f"![{name}]({name})") == 1 and (out / name).stat().st_size > 1000


def test_curves_follow_the_history() -> None:
    from curveplan.studies.figures import curves

    run = {"evaluation_history": [[10, 0.0, None], [20, 0.5, 1.3], [30, 0.6, 1.1]], "first_feasible_evaluation": 14}
    ratio, feasible, _ = curves([run], np.array([5, 10, 14, 20, 29, 30]))
    assert ratio[0].tolist() == [np.inf, np.inf, np.inf, 1.3, 1.3, 1.1]
    assert feasible[0].tolist() == [False, False, True, True, True, True]


@pytest.mark.slow
def test_dask_local_gives_the_same_runs_as_serial(tmp_path) -> None:
    """About 10 s, most of it two local clusters' start (run with ``pytest -m slow``)."""
    pytest.importorskip("dask.distributed")
    path = write(tmp_path)
    curveplan.study(path, tmp_path / "serial", report=False)
    result = curveplan.study(path, tmp_path / "dask", dask="local", report=False)
    assert result.ran == 8
    assert rows(tmp_path / "dask" / "runs.csv") == rows(tmp_path / "serial" / "runs.csv")
    again = curveplan.study(path, tmp_path / "dask", dask="local", report=False)
    assert again.ran == 0  # resumable there too: nothing left to do, no cluster needed


def test_the_worked_example_expands_as_documented() -> None:
    example = Path(__file__).parent.parent / "examples" / "study-families.toml"
    checked = curveplan.load_study(example)
    assert len(checked.cells) == 6 and len(checked.runs()) == 30 and checked.targets == (1.1, 1.05)
    assert {c.config["path"]["family"] for c in checked.cells} == {"bezier", "bspline"}
    assert [c.label for c in checked.cells][:2] == ["bezier/ga", "bezier/gwo"]


@pytest.mark.xdist_group("cli-study")
def test_progress_bar_on_stderr(cli_study) -> None:
    assert cli_study["status"] == 0
    err = cli_study["stderr"]
    assert "24/24" in err and "run" in err


@pytest.mark.parametrize("address, expected", [
    ("tcp://127.0.0.1:9", "no Dask scheduler answered at 'tcp://127.0.0.1:9' within 1s"),
    ("nonsense://x", "'nonsense://x' is not a scheduler address"),
])
def test_an_unusable_dask_address_exits_2_naming_it(tmp_path, address, expected) -> None:
    import os
    import subprocess
    import sys

    pytest.importorskip("dask.distributed")
    # Dask's default connect timeout is 30 s; the message names the 1 s given here, so the error comes from that
    # timeout (the subprocess's own timeout is only a guard against a hang)
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}
    done = subprocess.run([sys.executable, "-m", "curveplan.cli", "study", str(write(tmp_path)), "--out",
                           str(tmp_path / "out"), "--dask", address], capture_output=True, text=True, env=env,
                          timeout=300)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("curveplan: error: --dask: ")
    assert expected in done.stderr and done.stdout == ""


@pytest.mark.slow
def test_sigint_on_dask_local_then_rerun_does_only_the_missing_runs(tmp_path, install_plugin) -> None:
    """About 8 s, most of it the local cluster's start (run with ``pytest -m slow``)."""
    import signal

    pytest.importorskip("dask.distributed")
    path, out = write(tmp_path, _GATED), tmp_path / "out"
    status, err, finished = _interrupted_study(install_plugin("study_gate", _GATE), path, out, ["--dask", "local"],
                                               4, signal.SIGINT)
    assert status == 130 and err.strip().splitlines()[-1] == (
        f"curveplan: error: interrupted: {finished} of 12 runs are saved in {out}; run the same command again to "
        f"do the other {12 - finished}")
    assert finished in (4, 5)  # the other worker's run may finish before the client stops
    resumed = curveplan.study(path, out, report=False)
    assert resumed.ran == 12 - finished and len(resumed.records) == 12


def test_ratio_box_plot_says_how_many_runs_succeeded() -> None:
    from curveplan.studies.figures import ratio_figure

    def record(feasible: bool, verified: bool | None, ratio: float | None) -> dict:
        return {"feasible": feasible, "verified": verified, "ratio": ratio}

    cells = {"ga": [record(True, True, 1.2), record(False, None, None), record(True, False, 1.1)],
             "gwo": [record(True, True, 1.3), record(True, None, 1.4)],
             "de": [record(False, None, None)]}
    ax = ratio_figure({"demo/x": cells}).axes[0]
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert ticks == ["ga\n1/3 successful", "gwo\n2/2 successful", "de\n0/1 successful"]


@pytest.mark.xdist_group("cli-study")
def test_a_study_says_what_runs_before_the_runs(cli_study) -> None:
    assert cli_study["status"] == 0
    printed = cli_study["before"]  # stdout when each run started: the plan first, nothing between the runs
    assert len(printed) == 24 and printed[0].endswith("study.toml: 4 cells x 6 seeds = 24 runs\n")
    assert printed[1:] == [printed[0]] * 23


def test_a_family_options_key_crossed_with_a_grid_of_families_hints_at_variants(tmp_path, capsys) -> None:
    text = STUDY.replace("[path]\n", "[path]\ncontrol_points = 5\n").replace(
        '[study.grid]\n"optimizer.name" = ["ga", "gwo"]', '[study.grid]\n"path.family" = ["bspline", "bezier"]')
    text = text.split("[[study.variants]]")[0]
    assert main(["study", str(write(tmp_path, text)), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "path.control_points: unknown key" in err and "cell 'bezier'" in err
    assert "[[study.variants]]" in err and "path.family" in err.split("(in ")[1]
