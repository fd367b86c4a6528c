"""Robot scenarios as ordinary runs: the scenario keys and their errors, the arm checker's piece test against
dense sampling, a whole run verified with the meshes, and a study over families on one MotionBenchMaker
problem. Budgets are tiny: the search is not judged here (benchmarks/manipulator.py does that)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import curveplan
from curveplan import ConfigError
from curveplan.cli import main
from curveplan.run import problem_for
from curveplan_builtins.manipulator.moveit_scene import read_request
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.robots import builtin_problems, builtin_robot

BOX = {p.label: p for p in builtin_problems("panda")}["box/0001"]
PANDA = RobotModel.builtin("panda")
JOINTS = PANDA.kinematics.joint_names

#: the smallest run: a cubic B-spline of 3 free control points, 32 samples, the warm start's RRT, 2 x 5 routes
TINY = {"scenario": {"robot": "panda", "problem": "box/0001"},
        "path": {"family": "bspline", "control_points": 3, "samples": 32},
        "checker": {"backend": "arm", "planner_seconds": 20.0},
        "objective": {"constraint": "graded"},
        "optimizer": {"name": "de", "population": 5, "iterations": 1, "seed": 0, "init": "shortest-path",
                      "polish": False}}


def test_a_built_in_problem_is_a_scenario_of_the_joint_space() -> None:
    scenario = curveplan.load_config(TINY).scenario
    request = read_request(BOX.request)
    assert scenario.name == "panda/box/0001" and scenario.dim == 7
    np.testing.assert_array_equal(scenario.lower, PANDA.lower)
    np.testing.assert_array_equal(scenario.upper, PANDA.upper)
    np.testing.assert_array_equal(scenario.start, request.start_configuration(JOINTS))
    np.testing.assert_array_equal(scenario.goal, request.goal_configuration(JOINTS))
    # the same problem as files, and as the registered scenario's name
    files = curveplan.load_config({**TINY, "scenario": {"robot": "panda", "moveit_scene": str(BOX.scene),
                                                        "moveit_request": str(BOX.request)}}).scenario
    named = curveplan.load_config({**TINY, "scenario": {"name": "panda/box/0001"}}).scenario
    assert files.start == named.start == scenario.start and files.bounds == named.bounds == scenario.bounds
    # written back as plain data that loads again
    again = curveplan.load_config({**TINY, "scenario": scenario.to_dict()}).scenario
    assert again.goal == scenario.goal and again.name == scenario.name


def test_a_urdf_file_is_a_robot(tmp_path) -> None:
    files = builtin_robot("panda")
    shutil.copytree(files.urdf.parent, tmp_path / "arm", ignore=shutil.ignore_patterns("problems"))
    table = {"robot": "arm/panda.urdf", "srdf": "arm/panda.srdf", "spherized_urdf": "arm/panda_spherized.urdf",
             "group": "panda_arm", "moveit_scene": str(BOX.scene), "moveit_request": str(BOX.request)}
    scenario = curveplan.load_config({**TINY, "scenario": table}, base=tmp_path).scenario
    assert scenario.dim == 7 and scenario.world is not None and scenario.world.robot == "panda"
    assert scenario.to_dict()["robot"] == str(tmp_path / "arm" / "panda.urdf")
    np.testing.assert_array_equal(scenario.upper, PANDA.upper)


def _broken_scene(tmp_path: Path) -> Path:
    doc = yaml.safe_load(BOX.scene.read_text())
    doc["world"]["collision_objects"][1]["primitive_poses"][0]["position"] = [0.1, "up"]
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _request_into_the_box(tmp_path: Path) -> Path:
    doc = yaml.safe_load(BOX.request.read_text())
    doc["start_state"]["joint_state"]["position"][:7] = [1.58, -1.437, -2.005, -1.979, 2.043, 1.804, 0.232]
    path = tmp_path / "request.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("table, where", [
    ({"robot": "pandaa", "problem": "box/0001"}, r"scenario\.robot: unknown robot 'pandaa'; did you mean 'panda'"),
    ({"robot": "panda", "problem": "box/0009"}, r"scenario\.problem: robot 'panda' has no built-in problem "
                                                r"'box/0009'; known: bookshelf_small/0001"),
    ({"robot": "panda"}, r"scenario\.moveit_scene: missing"),
    ({"robot": "panda", "problem": "box/0001", "moveit_scene": "s.yaml"}, r"scenario\.moveit_scene: give problem"),
    ({"robot": "panda", "problem": "box/0001", "bounds": [0, 1, 0, 1]}, r"scenario\.bounds: not in a robot scenario"),
    ({"robot": "panda", "problem": "box/0001", "srdf": "x.srdf"}, r"scenario\.srdf: the built-in panda"),
    ({"bounds": [0, 1, 0, 1], "start": [0, 0], "goal": [1, 1], "problem": "box/0001"},
     r"scenario\.problem: only in a robot scenario"),
    ({"robot": "arm.urdf", "problem": "box/0001"}, r"scenario\.robot: no such robot file: .*arm\.urdf"),
    ({"robot": "panda", "moveit_scene": "nowhere.yaml", "moveit_request": "nowhere.yaml"},
     r"scenario\.moveit_scene: no such file: .*nowhere\.yaml"),
    ({"robot": "panda", "moveit_scene": "scene.yaml", "moveit_request": str(BOX.request)},
     r"scene\.yaml: world\.collision_objects\[1\]\.primitive_poses\[0\]\.position"),
    ({"robot": "panda", "moveit_scene": str(BOX.scene), "moveit_request": "request.yaml"},
     r"request\.yaml: start_state: the start configuration .* puts robot 'panda' into the scene"),
])
def test_a_bad_robot_scenario_is_one_line_naming_the_file_and_key(tmp_path, table, where) -> None:
    _broken_scene(tmp_path)
    _request_into_the_box(tmp_path)
    config = tmp_path / "config.toml"
    lines = ["[scenario]", *(f"{k} = {json.dumps(v)}" for k, v in table.items()), "[checker]", 'backend = "arm"',
             "[optimizer]", 'name = "de"']
    config.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match=where) as err:
        curveplan.load_config(config)
    assert "\n" not in str(err.value)


def test_the_cli_exits_2_with_one_line(tmp_path, capsys) -> None:
    _broken_scene(tmp_path)
    config = tmp_path / "config.toml"
    config.write_text(f'[scenario]\nrobot = "panda"\nmoveit_scene = "scene.yaml"\nmoveit_request = "{BOX.request}"\n'
                      '[checker]\nbackend = "arm"\n[optimizer]\nname = "de"\n')
    assert main(["run", str(config), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "scene.yaml: world.collision_objects[1].primitive_poses[0].position" in err


def test_other_checkers_and_planar_families_refuse_a_robot_scenario() -> None:
    with pytest.raises(ConfigError, match=r"checker\.backend: checker 'analytic' handles 2-D and 3-D scenarios only; "
                       "this one is 7-D"):
        curveplan.load_config({**TINY, "checker": {"backend": "analytic"}})
    with pytest.raises(ConfigError, match=r"path\.family: .*'polynomial' handles 2-D"):
        curveplan.load_config({**TINY, "path": {"family": "polynomial"}})
    with pytest.raises(ConfigError, match=r"checker\.backend: checker 'arm' compiles robot scenarios only"):
        curveplan.build_problem({"scenario": {"name": "demo/slalom"}, "checker": {"backend": "arm"},
                                 "optimizer": {"name": "de"}})


def test_the_piece_test_is_conservative_against_dense_samples() -> None:
    """No piece the arm model passes, with its joint-space radius, has a configuration within that radius of it
    whose spheres come closer than the clearance: 65 samples along each of 40 random pieces, each moved by a
    random offset of length r (3e-4 rad, about what the continuous test asks at its default tolerance)."""
    problem = problem_for(curveplan.load_config(TINY))
    model, rng = problem.model, np.random.default_rng(0)
    start, goal = np.asarray(problem.scenario.start), np.asarray(problem.scenario.goal)
    a = start + rng.uniform(-0.3, 0.3, (1, 40, 7))
    b = a + rng.uniform(-0.25, 0.25, (1, 40, 7)) + (goal - start) * rng.uniform(0, 0.3, (1, 40, 1))
    r = np.array([3e-4])
    passed = ~model.pieces_violate(a, b, r)[0, 0]
    assert 5 <= passed.sum() < 40  # both verdicts occur
    s = np.linspace(0.0, 1.0, 65)[:, None]
    offsets = rng.normal(size=(65, 7))
    offsets *= r[0] / np.linalg.norm(offsets, axis=1, keepdims=True)
    for j in np.flatnonzero(passed):
        q = a[0, j] + s * (b[0, j] - a[0, j]) + offsets
        assert model.spheres.distance(q).min() >= model.options.clearance
    # and the samples test agrees with the spheres at the points themselves
    inside = model.inside(a)[0, 0]
    np.testing.assert_array_equal(inside, model.spheres.distance(a[0]) < model.options.clearance)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> tuple[int, Path, list[Any]]:
    """``curveplan run`` of :data:`TINY` once for the tests of its output (one xdist group keeps them on one
    worker): the exit status, the output folder and the figure the command drew into path.png."""
    from curveplan import plotting

    folder = tmp_path_factory.mktemp("tiny")
    config = folder / "panda.toml"
    config.write_text(_toml(TINY))
    real, drawn = plotting.routes_figure, []

    def recording(problem: Any, runs: Any) -> Any:
        drawn.append(real(problem, runs))
        return drawn[-1]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plotting, "routes_figure", recording)
        status = main(["run", str(config), "--out", str(folder / "run"), "--quiet"])
    return status, folder / "run", drawn


@pytest.mark.xdist_group("robot-tiny-run")
def test_a_run_is_verified_with_the_meshes_and_reports_its_joint_path(tiny_run) -> None:
    status, out, _ = tiny_run
    assert status == 0
    run = json.loads((out / "result.json").read_text())["runs"][0]
    assert run["feasible"] and run["verified"] is True and run["clearance"] >= 0.0
    path = np.array(run["joint_path"])
    assert path.shape == (200, 7) and run["joint_names"] == list(JOINTS)
    np.testing.assert_allclose(path[0], read_request(BOX.request).start_configuration(JOINTS), atol=1e-12)
    # the joint-space length is the path's own (within the polyline's chord error and Simpson's rule's over the
    # 32 samples, either sign), above the straight line
    chords = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert abs(run["length"] - chords) < 1e-3 * chords and run["length"] >= run["lower_bound"]
    tip = PANDA.end_effector(path)
    np.testing.assert_allclose(run["end_effector_length"], np.linalg.norm(np.diff(tip, axis=0), axis=1).sum())
    assert (out / "path.png").stat().st_size > 0


def _toml(data: dict) -> str:
    lines = []
    for table, values in data.items():
        lines.append(f"[{table}]")
        lines.extend(f"{k} = {json.dumps(v)}" for k, v in values.items())
    return "\n".join(lines) + "\n"


def test_a_study_runs_unchanged_on_a_robot_problem(tmp_path) -> None:
    """Two families x one seed on one MotionBenchMaker problem, through the same study code as every scene."""
    optimizer = {k: v for k, v in TINY["optimizer"].items() if k != "seed"}
    study = {**{k: v for k, v in TINY.items() if k not in ("path", "optimizer")}, "path": {"samples": 32},
             "optimizer": optimizer,
             "study": {"seeds": 1, "variants": [{"label": "bezier", "path.family": "bezier"},
                                                {"label": "bspline-3", "path.family": "bspline",
                                                 "path.control_points": 3}]}}
    result = curveplan.study(study, tmp_path / "study", report=False)
    rows = [json.loads(line) for line in (tmp_path / "study" / "runs.jsonl").read_text().splitlines()]
    assert sorted(r["family"] for r in rows) == ["bezier", "bspline"] and result is not None
    assert all(r["scenario"] == "panda/box/0001" and len(r["joint_path"]) == 200 for r in rows)
    assert all(r["verified"] is not None for r in rows)


def test_ompl_can_give_the_warm_start() -> None:
    pytest.importorskip("ompl")  # the optional extra
    config = curveplan.load_config({**TINY, "checker": {"backend": "arm", "planner": "ompl", "planner_seconds": 10.0}})
    problem = problem_for(config)
    [path] = problem.model.plan_polylines(problem.scenario)
    np.testing.assert_allclose(path[[0, -1]], [problem.scenario.start, problem.scenario.goal], atol=1e-9)
    assert not problem.model.spheres.in_collision(path).any()  # its states are valid (its edges checked discretely)


@pytest.mark.xdist_group("robot-tiny-run")
def test_path_png_draws_the_arm_along_the_route(tiny_run) -> None:
    # the arm checker's model draws path.png (the arm's links at poses along the route), not the joints
    # against t: one collection per link and pose, gid "pose<i>:<link>"
    status, out, drawn = tiny_run
    assert status == 0 and len(drawn) == 1 and (out / "path.png").stat().st_size > 0
    gids = [c.get_gid() or "" for ax in drawn[0].axes for c in ax.collections]
    first = [g for g in gids if g.startswith("pose0:")]
    assert len(first) == 11  # the Panda's links with collision meshes
    assert sum(g.startswith("pose") for g in gids) == 11 * len({g.split(":")[0] for g in gids if g.startswith("pose")})
