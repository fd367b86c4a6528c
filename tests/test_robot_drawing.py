"""Figures of manipulator routes: the arm drawn at poses along a route in a MotionBenchMaker scene, the GIF,
and the generic extension point through which ``curveplan run`` (``path.png``, ``--animate``) reaches them."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest
import trimesh
import yourdfpy
from mpl_toolkits.mplot3d import proj3d
from PIL import Image

from curveplan import CurveplanError, load_config
from curveplan.plotting import write_animation
from curveplan_builtins.checkers.analytic import AnalyticModel
from curveplan_builtins.manipulator.drawing import (
    ArmDrawing,
    arm_triangles,
    draw_arm_route,
    link_hulls,
    shape_triangles,
    write_arm_animation,
)
from curveplan_builtins.manipulator.moveit_scene import SceneShape, read_request, read_scene
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.robots import builtin_problems, builtin_robot

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.builtin("panda")


@pytest.fixture(scope="module")
def box_problem(panda: RobotModel) -> tuple[tuple[SceneShape, ...], np.ndarray]:
    """box/0001's shapes and the straight joint-space route from its start to its goal, 40 configurations."""
    problem = next(p for p in builtin_problems("panda") if p.label == "box/0001")
    request = read_request(problem.request)
    names = panda.kinematics.joint_names
    start, goal = request.start_configuration(names), request.goal_configuration(names)
    return read_scene(problem.scene).shapes, start + np.linspace(0.0, 1.0, 40)[:, None] * (goal - start)


def _collections(fig, prefix: str) -> dict[str, object]:
    return {c.get_gid(): c for c in fig.axes[0].collections if (c.get_gid() or "").startswith(prefix)}


def _sorted(triangles: np.ndarray) -> np.ndarray:
    """Triangles (F, 3, 2) in a canonical order (mplot3d reorders them by depth)."""
    flat = triangles.reshape(len(triangles), -1)
    return flat[np.lexsort(flat.T[::-1])]


def test_each_pose_is_drawn_link_by_link_and_every_shape_once(panda, box_problem) -> None:
    shapes, route = box_problem
    fig = draw_arm_route(panda, shapes, route, poses=6)
    names = panda.kinematics.link_names
    links = [names[g.link] for g in panda.geometry]
    assert len(links) == 11  # link0..link7, the hand and two fingers
    arm = _collections(fig, "pose")
    assert sorted(arm) == sorted(f"pose{k}:{link}" for k in range(6) for link in links)
    obstacles = _collections(fig, "obstacle:")
    assert len([c for c in fig.axes[0].collections if c.get_gid().startswith("obstacle:")]) == len(shapes) == 7
    assert set(obstacles) == {f"obstacle:{s.object_id}" for s in shapes}
    # start and goal have their own colours, the poses between get lighter towards the start
    face = {k: arm[f"pose{k}:panda_link4"].get_facecolor() for k in range(6)}
    alpha = [face[k][:, 3].max() for k in range(6)]
    assert alpha[1] < alpha[2] < alpha[3] < alpha[4] < alpha[0] == alpha[5]
    assert not np.allclose(face[0][:, :3].mean(axis=0), face[5][:, :3].mean(axis=0), atol=0.2)


def test_the_drawn_links_are_the_hulls_moved_by_forward_kinematics(panda, box_problem) -> None:
    """What mplot3d draws (the projected triangles, after a draw) against the convex hull of each collision mesh
    (trimesh, here) moved by yourdfpy's scene graph (not curveplan's kinematics), projected by the axes."""
    shapes, route = box_problem
    fig = draw_arm_route(panda, shapes, route, poses=3)
    fig.draw_without_rendering()
    ax = fig.axes[0]
    graph = yourdfpy.URDF.load(str(builtin_robot("panda").urdf), load_meshes=False, build_scene_graph=True)
    names = panda.kinematics.link_names
    arm = _collections(fig, "pose")
    for k, q in enumerate(route[[0, 20, 39]]):  # the poses of 3 among 40 configurations: 0, 19.5 -> 20, 39
        graph.update_cfg(q)
        for g in panda.geometry:
            hull = trimesh.load(g.mesh, force="mesh").convex_hull
            pose = graph.get_transform(names[g.link]) @ g.origin
            world = (hull.vertices @ pose[:3, :3].T + pose[:3, 3])[hull.faces]
            x, y, _ = proj3d.proj_transform(*world.reshape(-1, 3).T, ax.get_proj())
            expected = np.c_[x, y].reshape(-1, 3, 2)
            drawn = np.array([p.vertices[:3] for p in arm[f"pose{k}:{names[g.link]}"].get_paths()])
            assert drawn.shape == expected.shape
            np.testing.assert_allclose(_sorted(drawn), _sorted(expected), atol=1e-9)


def test_the_end_effector_path_is_drawn_through_every_configuration(panda, box_problem) -> None:
    shapes, route = box_problem
    fig = draw_arm_route(panda, shapes, route, label="route")
    line = next(line for line in fig.axes[0].get_lines() if line.get_label() == "route")
    np.testing.assert_allclose(np.array(line.get_data_3d()).T, panda.end_effector(route), atol=1e-12)
    assert len(fig.legends) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["route", "start pose", "goal pose", "obstacles"]


def test_link_hulls_are_built_once_per_robot(panda) -> None:
    first = link_hulls(panda)
    assert link_hulls(panda) is first
    assert [h.link for h in first] == [g.link for g in panda.geometry]
    assert sum(len(h.faces) for h in first) == 2680  # 200 + 5 x 300 + 516 + 200 + 200 + 2 x 32
    assert link_hulls(RobotModel.builtin("panda")) is not first


def test_scene_shapes_are_drawn_at_their_poses() -> None:
    R = trimesh.transformations.rotation_matrix(0.7, [1.0, 2.0, 0.5])
    R[:3, 3] = [0.4, -0.2, 0.9]
    inverse = np.linalg.inv(R)
    tetra = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    shapes = [SceneShape("b", "box", R, (0.2, 0.4, 0.6)), SceneShape("c", "cylinder", R, (0.1, 0.5)),
              SceneShape("s", "sphere", R, (0.3,)),
              SceneShape("m", "mesh", R, (), tetra, np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]))]
    local = [shape_triangles(s).reshape(-1, 3) @ inverse[:3, :3].T + inverse[:3, 3] for s in shapes]
    np.testing.assert_allclose(np.abs(local[0]), np.broadcast_to([0.1, 0.2, 0.3], local[0].shape), atol=1e-12)
    radius = np.hypot(local[1][:, 0], local[1][:, 1])  # on the rim, or the centre of a cap
    assert np.all(np.isclose(radius, 0.1, atol=1e-12) | (radius < 1e-12)) and np.mean(radius > 0.05) > 0.5
    assert np.allclose(np.abs(local[1][:, 2]), 0.25) and len(local[1]) > 3 * 40
    np.testing.assert_allclose(np.linalg.norm(local[2], axis=1), 0.3, atol=1e-12)
    np.testing.assert_allclose(local[3], tetra[[0, 1, 2, 0, 1, 3, 0, 2, 3, 1, 2, 3]], atol=1e-12)


def test_the_animation_has_one_frame_per_configuration_and_moves_the_arm(panda, box_problem, tmp_path) -> None:
    shapes, route = box_problem
    path = tmp_path / "route.gif"
    assert write_arm_animation(panda, shapes, route, path, frames=5, fps=5, dpi=40) == 5
    with Image.open(path) as gif:
        assert gif.n_frames == 5
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"), dtype=int)
        gif.seek(4)
        last = np.asarray(gif.convert("RGB"), dtype=int)
    assert np.abs(first - last).sum(axis=2).astype(bool).mean() > 0.01  # the arm moved
    assert write_arm_animation(panda, shapes, route[:3], tmp_path / "short.gif", frames=10, dpi=30) == 3
    with Image.open(tmp_path / "short.gif") as gif:
        assert gif.n_frames == 3


@pytest.mark.parametrize(("route", "message"), [
    (np.zeros((10, 6)), r"expected configurations of panda's 7 joints, shaped \(T, 7\) with T >= 1; got shape "
                        r"\(10, 6\)"),
    (np.zeros((0, 7)), r"got shape \(0, 7\)"),
    (np.full((4, 7), np.nan), "non-finite joint values"),
    ([["a"] * 7], "not an array of numbers"),
])
def test_bad_configurations_are_refused_with_a_message(panda, route, message, tmp_path) -> None:
    with pytest.raises(CurveplanError, match=f"draw_arm_route: .*{message}"):
        draw_arm_route(panda, (), route)
    with pytest.raises(CurveplanError, match=f"write_arm_animation: .*{message}"):
        write_arm_animation(panda, (), route, tmp_path / "x.gif")
    with pytest.raises(CurveplanError, match=f"arm_triangles: .*{message}"):
        arm_triangles(panda, route)
    assert not (tmp_path / "x.gif").exists()


def test_bad_pose_and_frame_counts_are_refused(panda, box_problem, tmp_path) -> None:
    _, route = box_problem
    with pytest.raises(CurveplanError, match="poses must be at least 1, got 0"):
        draw_arm_route(panda, (), route, poses=0)
    with pytest.raises(CurveplanError, match="frames and fps must be at least 1, got 0 and 15"):
        write_arm_animation(panda, (), route, tmp_path / "x.gif", frames=0)


# ---- the extension point: curveplan.plotting hands routes to a model that draws its own -------------------


class _Line:
    """A path family stand-in: the straight joint-space segment from *a* to *b* whatever the parameters."""

    name = "line"

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        self.a, self.b = a, b

    def points(self, x: np.ndarray, t: np.ndarray) -> np.ndarray:
        return (self.a + np.asarray(t)[:, None] * (self.b - self.a))[None]


def _run(label: str, x: object, verified: bool) -> SimpleNamespace:
    result = SimpleNamespace(x=x, success=x is not None, fun=0.25)
    return SimpleNamespace(result=result, evaluation=SimpleNamespace(verified=np.array([verified])),
                           display_label=label)


def test_the_arm_drawing_draws_the_routes_core_hands_a_model(panda, box_problem) -> None:
    shapes, route = box_problem
    drawing = ArmDrawing(panda, shapes, poses=4)
    routes = [("gwo: not verified", route[::-1], False), ("de: verified", route, True)]
    fig = drawing.draw_routes(SimpleNamespace(name="box"), routes)
    assert len(_collections(fig, "pose")) == 4 * 11
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    assert lines["de: verified"].get_linestyle() == "-"  # the arm is drawn along the first verified route
    assert lines["gwo: not verified"].get_linestyle() == "--"
    np.testing.assert_allclose(np.array(lines["de: verified"].get_data_3d()).T, panda.end_effector(route))
    assert fig.axes[0].get_title() == "box"
    empty = drawing.draw_routes(SimpleNamespace(name="box"), [])  # no run found a route: the scene alone
    assert not _collections(empty, "pose") and len(_collections(empty, "obstacle:")) == len(shapes)
    assert empty.axes[0].get_title() == "box: no route"


def test_write_animation_asks_the_model_for_the_routes_gif(panda, box_problem, tmp_path) -> None:
    shapes, route = box_problem
    problem = SimpleNamespace(model=ArmDrawing(panda, shapes, frames=3), family=_Line(route[0], route[-1]),
                              scenario=SimpleNamespace(name="box"), test="continuous")
    runs = [_run("ga", None, False), _run("gwo", np.zeros(3), False), _run("de", np.ones(3), True)]
    assert write_animation(problem, runs, tmp_path / "path.gif")  # type: ignore[arg-type]
    with Image.open(tmp_path / "path.gif") as gif:
        assert gif.n_frames == 3
    assert not write_animation(problem, runs[:1], tmp_path / "none.gif")  # type: ignore[arg-type]
    plain = SimpleNamespace(model=AnalyticModel(()), family=problem.family, scenario=problem.scenario,
                            test="continuous")  # the default CollisionModel.animate_routes: nothing
    assert not write_animation(plain, runs, tmp_path / "plain.gif")  # type: ignore[arg-type]
    assert not (tmp_path / "none.gif").exists() and not (tmp_path / "plain.gif").exists()


_DRAWN_CHECKER = '''
import json
from pathlib import Path

import curveplan
from curveplan_builtins.checkers.analytic import Analytic, AnalyticModel


class DrawnModel(AnalyticModel):
    def animate_routes(self, scenario, routes, path):
        Path(path).write_text(json.dumps([[label, points.tolist(), verified] for label, points, verified in routes]))
        return True


class Drawn(Analytic):
    name = "drawn"
    description = "the analytic checker, animating its routes"

    def _compile(self, scenario):
        return DrawnModel(scenario.obstacles)


@curveplan.hookimpl
def curveplan_register_checkers():
    return [Drawn]
'''

_CONFIG = '''
[scenario]
name = "paper/triangle"

[path]
family = "bezier"

[checker]
backend = "{backend}"

[[optimizer]]
name = "gwo"
population = 8
iterations = 3
seed = 0
'''


def _cli(argv: list[str]) -> tuple[int, str, str]:
    from curveplan.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


def test_run_animate_asks_the_collision_model_for_path_gif(install_plugin, tmp_path) -> None:
    install_plugin("acme_drawn", _DRAWN_CHECKER)
    config = tmp_path / "drawn.toml"
    config.write_text(_CONFIG.format(backend="drawn"))
    status, out, err = _cli(["run", str(config), "--out", str(tmp_path / "out"), "--animate"])
    assert status == 0, err
    assert f"{tmp_path / 'out' / 'path.gif'}" in out and "warning" not in err
    [(label, points, verified)] = json.loads((tmp_path / "out" / "path.gif").read_text())
    assert label.startswith("gwo: ") and isinstance(verified, bool)
    route = np.array(points)
    assert route.shape == (200, 2)  # as many points as a joint_path
    scenario = load_config(config).scenario
    np.testing.assert_allclose(route[[0, -1]], [scenario.start, scenario.goal], atol=1e-12)
    assert (tmp_path / "out" / "path.png").stat().st_size > 0


def test_run_animate_warns_where_nothing_draws_an_animation(tmp_path) -> None:
    config = tmp_path / "plain.toml"
    config.write_text(_CONFIG.format(backend="analytic"))
    status, out, err = _cli(["run", str(config), "--out", str(tmp_path / "out"), "--animate"])
    assert status == 0
    assert err.strip().endswith("curveplan: warning: --animate: no path.gif written: paper/triangle's collision "
                                "model animates no routes (a robot arm's does)")
    assert not (tmp_path / "out" / "path.gif").exists() and "path.gif" not in out
    assert sorted(p.name for p in Path(tmp_path / "out").iterdir()) == ["convergence.png", "path.png", "result.json"]
