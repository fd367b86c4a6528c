"""Figures of 3-D scenarios: `curveplan run` writes them, path.png has a 3-D view and a top view, unverified
routes are dashed in both, and a 3-D study writes its report."""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest

import curveplan
from curveplan.cli import main
from curveplan.plotting import draw_route, draw_scene, figure, routes_figure

#: This module on one worker (xdist group): its module fixture, the 3-D run, is computed once.
pytestmark = pytest.mark.xdist_group("plots-3d")

ROOT = pathlib.Path(__file__).resolve().parents[1]

SMALL = """\
[scenario]
name = "test/small-3d"
bounds = [0.0, 10.0, 0.0, 10.0, 0.0, 6.0]
start = [0.5, 0.5, 1.0]
goal = [9.5, 9.5, 2.0]

[[scenario.obstacles]]
kind = "prism"
vertices = [[3.0, 3.0], [6.0, 3.0], [6.0, 5.0], [3.0, 5.0]]
zmin = 0.0
zmax = 4.0

[[scenario.obstacles]]
kind = "cylinder"
center = [7.0, 7.0]
radius = 1.0
zmin = 0.0
zmax = 6.0

[[scenario.obstacles]]
kind = "sphere"
center = [3.0, 7.0, 3.0]
radius = 1.0

[path]
family = "bezier"
samples = 100

[checker]
backend = "analytic"

[[optimizer]]
name = "gwo"
population = 8
iterations = 3
seed = 0
"""


@pytest.fixture(scope="module")
def report() -> curveplan.Report:
    plugins = curveplan.get_plugin_manager(autoload=False)
    return curveplan.run(curveplan.load_config(curveplan.config.tomllib.loads(SMALL), plugins=plugins))


def test_run_writes_path_png_and_result_json(tmp_path, capsys) -> None:
    config = tmp_path / "small.toml"
    config.write_text(SMALL)
    assert main(["run", str(config), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert (tmp_path / "out" / "path.png").stat().st_size > 10_000
    assert (tmp_path / "out" / "convergence.png").exists()
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["runs"][0]["optimizer"] == "gwo"
    assert capsys.readouterr().err == ""


def _views(fig):  # type: ignore[no-untyped-def]
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    return [ax for ax in axes if ax.name == "3d"], [ax for ax in axes if ax.name != "3d"]


def test_the_figure_has_a_3d_view_and_a_top_view_with_heights(report) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = routes_figure(report.problem, report.runs)
    (view,), (top,) = _views(fig)
    # one translucent mesh per obstacle in the 3-D view, and a footprint patch per obstacle seen from above
    meshes = [c for c in view.collections if isinstance(c, Poly3DCollection)]
    assert len(meshes) == 3 and all(m.get_alpha() < 1 for m in meshes)
    assert len(top.patches) == 3
    assert any(ax.get_label() == "<colorbar>" for ax in fig.axes)
    # heights: the sphere floats (2 to 4), the buildings stand on the ground; the route's z along it
    texts = {t.get_text() for t in top.texts}
    assert {"4", "6", "2-4"} <= texts
    assert any(t.startswith("start (z 1") for t in texts)
    assert view.get_zlim() == (0.0, 6.0)


@pytest.mark.parametrize("verified", [True, False])
def test_an_unverified_route_is_dashed_in_both_views(report, verified) -> None:
    run = report.runs[0]
    ev = dataclasses.replace(run.evaluation, verified=np.array([verified]))
    run = dataclasses.replace(run, result=dataclasses.replace(run.result, success=True), evaluation=ev)
    fig = routes_figure(report.problem, [run])
    (view,), (top,) = _views(fig)
    style = "-" if verified else "--"
    # the route: the widest line in each view, coloured C0
    route3d = max((ln for ln in view.get_lines() if ln.get_color() == "C0"), key=lambda ln: ln.get_linewidth())
    route2d = max((ln for ln in top.get_lines() if ln.get_color() == "C0"), key=lambda ln: ln.get_linewidth())
    assert type(route3d).__name__ == "Line3D" and type(route2d).__name__ == "Line2D"
    assert route3d.get_linestyle() == route2d.get_linestyle() == style
    label = route3d.get_label()
    assert ("NOT verified" in label) is not verified


def test_draw_scene_and_route_pick_the_view_from_the_axes(report) -> None:
    problem = report.problem
    fig = figure(8.0, 4.0)
    view, top = fig.add_subplot(1, 2, 1, projection="3d"), fig.add_subplot(1, 2, 2)
    x = np.asarray(report.runs[0].result.x)
    for ax in (view, top):
        draw_scene(ax, problem.scenario)
        draw_route(ax, problem.family, x, "C3", "route", dashed=True)
    assert [type(ln).__name__ for ln in view.get_lines() if ln.get_label() == "route"] == ["Line3D"]
    assert [ln.get_linestyle() for ln in top.get_lines() if ln.get_label() == "route"] == ["--"]


def test_a_mesh_obstacle_is_drawn_from_its_mesh() -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plugins = curveplan.get_plugin_manager(autoload=False)
    entry = next(e for e in plugins.scenarios if e.name == "demo/mesh")
    scenario = curveplan.Scenario.from_table(entry.table, plugins.obstacle_kinds, base=entry.base)
    fig = figure(8.0, 4.0)
    view, top = fig.add_subplot(1, 2, 1, projection="3d"), fig.add_subplot(1, 2, 2)
    draw_scene(view, scenario)
    draw_scene(top, scenario)
    torus = [c for c in view.collections if isinstance(c, Poly3DCollection)][1]
    assert len(torus.get_facecolor()) == 1280  # shaded face by face
    # the ring's footprint (drawn after the lower ball) spans the ring's bbox
    extents = top.patches[1].get_path().get_extents()
    xmin, xmax, ymin, ymax = scenario.obstacles[1].bbox()[:4]
    assert (extents.x0, extents.x1, extents.y0, extents.y1) == pytest.approx((xmin, xmax, ymin, ymax), abs=1e-9)


STUDY = SMALL.split("[path]")[0] + """\
[path]
samples = 100

[checker]
backend = "analytic"

[optimizer]
name = "gwo"
population = 6
iterations = 2

[study]
seeds = 2

[[study.variants]]
label = "bezier"
"path.family" = "bezier"

[[study.variants]]
label = "bspline-4"
"path.family" = "bspline"
"path.control_points" = 4
"""


def test_a_3d_study_writes_its_report(tmp_path) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    result = curveplan.study(path, tmp_path / "out")
    assert len(result.records) == 4
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| test/small-3d | bspline-4 |" in report
    for name in ("ratio.png", "anytime.png", "ecdf.png", "routes.png"):
        assert (tmp_path / "out" / name).exists() and f"![{name}]({name})" in report
    assert (tmp_path / "out" / "summary.csv").exists()


EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def test_the_3d_examples_check() -> None:
    city = curveplan.load_config(EXAMPLES / "city.toml")
    assert city.scenario.dim == 3 and [o.name for o in city.optimizers] == ["ga", "gwo"]
    study = curveplan.load_study(EXAMPLES / "study-3d.toml")
    assert len(study.cells) == 8 and len(study.seeds) == 5
    mesh = curveplan.load_config(EXAMPLES / "mesh.toml")  # checked; running it needs fcl in 3-D
    assert mesh.scenario.obstacles[1].name == "mesh" and mesh.checker.name == "fcl"


def test_the_top_views_labels_do_not_overlap() -> None:
    """Two routes that run side by side (demo/city's GA and GWO) write their heights apart from each other
    and from the obstacles' heights."""
    plugins = curveplan.get_plugin_manager(autoload=False)
    config = curveplan.load_config(ROOT / "examples" / "city.toml", plugins=plugins)
    problem = curveplan.build_problem(config)
    runs = curveplan.run(config).runs
    fig = routes_figure(problem, runs)
    _, (top,) = _views(fig)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()  # the canvas savefig uses
    fig.draw_without_rendering()  # the final layout
    boxes = [t.get_window_extent(renderer) for t in top.texts]
    heights = [t for t in top.texts if t.get_gid() == "curveplan-route-height"]
    assert len(heights) == 5 * len(runs)
    overlapping = [(a.get_text(), b.get_text()) for i, a in enumerate(top.texts) for b in top.texts[i + 1:]
                   if a.get_gid() == "curveplan-route-height"
                   and a.get_window_extent(renderer).overlaps(b.get_window_extent(renderer))]
    assert overlapping == [] and len(boxes) > len(heights)
