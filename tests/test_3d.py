"""3-D scenarios: parsing and its errors, the solids, path families in space, and the continuous test against a
dense reference (the solids' exact distances on a very fine polyline)."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from conftest import builtin_plugins
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import BSpline

import curveplan
from curveplan.cli import main
from curveplan.run import timeless

CITY = """
[scenario]
bounds = [0, 20, 0, 20, 0, 10]
start = [1, 1, 2]
goal = [19, 19, 3]
[[scenario.obstacles]]
kind = "box"
min = [6, 6, 0]
max = [10, 10, 8]
[[scenario.obstacles]]
kind = "sphere"
center = [14, 12, 4]
radius = 2
[[scenario.obstacles]]
kind = "cylinder"
center = [12, 4]
radius = 1.5
zmin = 0
zmax = 10
[[scenario.obstacles]]
kind = "prism"
vertices = [[3, 12], [7, 12], [7, 16], [5, 14], [3, 16]]
zmin = 0
zmax = 6
[optimizer]
name = "gwo"
population = 10
iterations = 4
seed = 2
"""


def _config(text: str = CITY, **tables: dict) -> curveplan.Config:
    import tomllib

    data = tomllib.loads(text)
    for name, table in tables.items():
        data[name] = table
    return curveplan.load_config(data, plugins=builtin_plugins())


# ------------------------------------------------------------------------------------------------------------
# Parsing: every mistake exits 2 with one line naming the file and the key.

BAD_3D = {
    "five bounds": (CITY.replace("bounds = [0, 20, 0, 20, 0, 10]", "bounds = [0, 20, 0, 20, 0]"),
                    "scenario.bounds: expected [xmin, xmax, ymin, ymax] or [xmin, xmax, ymin, ymax, zmin, zmax]"),
    "flat z": (CITY.replace("bounds = [0, 20, 0, 20, 0, 10]", "bounds = [0, 20, 0, 20, 5, 5]"),
               "scenario.bounds: empty or inverted box"),
    "2-D start": (CITY.replace("start = [1, 1, 2]", "start = [1, 1]"), "scenario.start: expected a point [x, y, z]"),
    "start above": (CITY.replace("start = [1, 1, 2]", "start = [1, 1, 12]"), "scenario.start: point [1.0, 1.0, 12.0] "
                    "lies outside the bounds"),
    "circle in 3-D": (CITY.replace('kind = "sphere"', 'kind = "circle"').replace("center = [14, 12, 4]",
                                                                                 "center = [14, 12]"),
                      "scenario.obstacles[1].kind: obstacle kind 'circle' is 2-D and the scenario is 3-D"),
    "empty box": (CITY.replace("max = [10, 10, 8]", "max = [10, 6, 8]"), "scenario.obstacles[0].max: an empty box"),
    "2-D box corner": (CITY.replace("max = [10, 10, 8]", "max = [10, 10]"),
                       "scenario.obstacles[0].max: expected a point [x, y, z]"),
    "flat sphere": (CITY.replace("radius = 2\n", "radius = 0\n"),
                    "scenario.obstacles[1].radius: expected a number > 0"),
    "upside-down cylinder": (CITY.replace("zmin = 0\nzmax = 10", "zmin = 10\nzmax = 0"),
                             "scenario.obstacles[2].zmax: expected zmax > zmin"),
    "crossed prism": (CITY.replace("[[3, 12], [7, 12], [7, 16], [5, 14], [3, 16]]",
                                   "[[3, 12], [7, 16], [7, 12], [3, 16]]"),
                      "scenario.obstacles[3].vertices: the polygon intersects itself"),
    "start in a box": (CITY.replace("start = [1, 1, 2]", "start = [8, 8, 2]"),
                       "scenario.start: the start [8.0, 8.0, 2.0] lies inside obstacle scenario.obstacles[0] (box)"),
    "polynomial": (CITY + '[path]\nfamily = "polynomial"\n', "path.family: path family 'polynomial' handles 2-D "
                   "scenarios only; this one is 3-D"),
    "shapely": (CITY + '[checker]\nbackend = "shapely"\n', "checker.backend", "2-D scenarios only"),
    "mesh with analytic": (CITY.replace('kind = "sphere"\ncenter = [14, 12, 4]\nradius = 2',
                                        'kind = "mesh"\nfile = "MESH"'),
                           "checker.backend: checker 'analytic' cannot handle obstacle kind 'mesh'"),
}


@pytest.mark.parametrize("case", sorted(BAD_3D))
def test_bad_3d_input_exits_2_with_one_line(case, rejects, tmp_path) -> None:
    text, *expected = BAD_3D[case]
    if "MESH" in text:
        _torus(tmp_path / "ring.stl")
        text = text.replace("MESH", "ring.stl")
    rejects(text, *expected)


def _torus(path, closed: bool = True) -> None:
    import trimesh

    ring = trimesh.creation.torus(major_radius=3.0, minor_radius=1.0, major_sections=24, minor_sections=10)
    ring.apply_translation([10.0, 10.0, 5.0])
    if not closed:
        ring.update_faces(np.arange(len(ring.faces)) > 3)  # four triangles gone: holes
    ring.export(path)


MESH = CITY.replace('kind = "sphere"\ncenter = [14, 12, 4]\nradius = 2', 'kind = "mesh"\nfile = "MESH"') + \
    '[checker]\nbackend = "CHECKER"\n'


@pytest.mark.parametrize("file, expected", [
    ("missing.stl", "scenario.obstacles[1].file: no such file"),
    ("open.stl", "is not watertight"),
    ("garbage.stl", "scenario.obstacles[1].file:"),
])
def test_bad_mesh_files_exit_2_naming_the_key(file, expected, rejects, tmp_path) -> None:
    _torus(tmp_path / "open.stl", closed=False)
    (tmp_path / "garbage.stl").write_bytes(b"solid nothing\nthis is not a mesh\x00\x01")
    rejects(MESH.replace("MESH", file).replace("CHECKER", "fcl"), expected)


def test_a_mesh_file_is_taken_relative_to_the_config(tmp_path, monkeypatch) -> None:
    folder = tmp_path / "scene"
    folder.mkdir()
    _torus(folder / "ring.stl")
    (folder / "config.toml").write_text(MESH.replace("MESH", "ring.stl").replace("CHECKER", "fcl"))
    monkeypatch.chdir(tmp_path)  # elsewhere: the file must still be found beside the config
    config = curveplan.load_config("scene/config.toml")
    ring = config.scenario.obstacles[1]
    assert ring.file == str(folder / "ring.stl")
    assert config.resolved["scenario"]["obstacles"][1]["file"] == str(folder / "ring.stl")
    assert np.allclose(ring.bbox(), (6.0, 14.0, 6.0, 14.0, 4.0, 6.0), atol=0.05)  # ten tube sections: z to +-0.95
    moved = curveplan.load_config({**config.resolved, "scenario": {
        **config.resolved["scenario"], "obstacles": [config.resolved["scenario"]["obstacles"][0],
                                                     {"kind": "mesh", "file": ring.file, "scale": 0.5,
                                                      "translation": [1.0, 2.0, 3.0]}]}})
    assert np.allclose(moved.scenario.obstacles[1].bbox(), (4.0, 8.0, 5.0, 9.0, 5.0, 6.0), atol=0.03)
    import tomllib

    data = tomllib.loads(MESH.replace("MESH", "ring.stl").replace("CHECKER", "fcl"))
    assert curveplan.load_config(data, base=folder).scenario.obstacles[1].file == str(folder / "ring.stl")
    with pytest.raises(curveplan.ConfigError, match="scenario.obstacles.1..file: no such file"):
        curveplan.load_config(data)  # a dict's relative names are taken from the current folder


@pytest.mark.parametrize("suffix", ["stl", "obj", "ply", "glb"])
def test_mesh_files_load_in_every_format_trimesh_writes(suffix, tmp_path) -> None:
    import trimesh

    _torus(tmp_path / "ring.stl")
    ring = trimesh.load(tmp_path / "ring.stl", force="mesh")
    ring.export(tmp_path / f"copy.{suffix}")
    config = curveplan.load_config(tomllib.loads(MESH.replace("MESH", f"copy.{suffix}").replace("CHECKER", "fcl")),
                                   base=tmp_path)
    vertices, faces = config.scenario.obstacles[1].mesh(0.0)
    assert len(faces) == len(ring.faces)
    assert np.allclose(np.sort(vertices, axis=0), np.sort(ring.vertices, axis=0), atol=1e-6)


def test_the_built_in_3d_scenes_parse_and_round_trip() -> None:
    for name in ("demo/city", "demo/mesh"):
        config = curveplan.load_config({"scenario": {"name": name}, "checker": {"backend": "fcl"},
                                        "optimizer": {"name": "gwo"}})
        assert config.scenario.dim == 3
        again = curveplan.load_config({**config.resolved, "scenario": config.resolved["scenario"]})
        assert again.scenario == config.scenario


# ------------------------------------------------------------------------------------------------------------
# The solids' exact tests against trimesh's (independent) queries on their meshes.

def test_solid_distances_agree_with_trimesh_on_their_meshes() -> None:
    import trimesh

    scenario = _config().scenario
    rng = np.random.default_rng(4)
    for ob in scenario.obstacles:
        vertices, faces = ob.mesh(1e-3)
        mesh = trimesh.Trimesh(vertices, faces)
        lo, hi = np.asarray(ob.bbox()[0::2]) - 1.0, np.asarray(ob.bbox()[1::2]) + 1.0
        pts = rng.uniform(lo, hi, (300, 3))
        sdf = ob.signed_distance(*pts.T)
        reference = -trimesh.proximity.signed_distance(mesh, pts)
        assert np.abs(sdf - reference).max() <= 1e-3 + 1e-9, ob.name
        assert np.array_equal(ob.contains(*pts.T), sdf <= 0.0)


def test_a_rotated_box_is_the_rotated_axis_aligned_box() -> None:
    from scipy.spatial.transform import Rotation

    from curveplan_builtins.solids import Box

    box = Box((0.0, 0.0, 0.0), (2.0, 1.0, 4.0), (10.0, -35.0, 60.0))
    plain = Box((-1.0, -0.5, -2.0), (1.0, 0.5, 2.0))
    rng = np.random.default_rng(1)
    pts = rng.uniform(-3, 5, (2000, 3))
    local = Rotation.from_euler("xyz", (10.0, -35.0, 60.0), degrees=True).inv().apply(pts - [1.0, 0.5, 2.0])
    assert np.allclose(box.signed_distance(*pts.T), plain.signed_distance(*local.T))
    assert np.array_equal(box.contains(*pts.T), plain.contains(*local.T))


# ------------------------------------------------------------------------------------------------------------
# Path families in space.

def _casteljau(control: np.ndarray, t: float) -> np.ndarray:
    points = control.copy()
    while len(points) > 1:
        points = (1 - t) * points[:-1] + t * points[1:]
    return points[0]


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 7), st.lists(st.floats(-5, 25, allow_nan=False), min_size=18, max_size=18),
       st.floats(0, 1))
def test_bezier_in_3d_is_de_casteljau(degree, values, t) -> None:
    config = _config(path={"family": "bezier", "degree": degree})
    problem = curveplan.build_problem(config)
    x = np.clip(np.asarray(values[: 3 * (degree - 1)]), problem.lower, problem.upper)
    control = problem.family.control_points(x)[0]
    assert control.shape == (degree + 1, 3)
    assert np.allclose(problem.family.points(x, np.array([t]))[0, 0], _casteljau(control, t), atol=1e-9)


def test_bspline_in_3d_is_scipys_bspline() -> None:
    problem = curveplan.build_problem(_config(path={"family": "bspline", "control_points": 5}))
    family = problem.family
    x = np.random.default_rng(0).uniform(problem.lower, problem.upper)
    control = family.control_points(x)[0]
    spline = BSpline(family.knots, control, 3)
    t = np.linspace(0, 1, 57)
    assert np.allclose(family.points(x, t)[0], spline(t))
    assert np.allclose(family.derivative(x, t, 2)[0], spline.derivative(2)(t))


def test_length_in_3d_is_quads_integral() -> None:
    problem = curveplan.build_problem(_config(path={"family": "bezier", "degree": 4, "samples": 701}))
    x = np.random.default_rng(3).uniform(problem.lower, problem.upper)
    speed = lambda t: float(np.linalg.norm(problem.family.derivative(x, np.array([t]))[0, 0]))  # noqa: E731
    assert problem.family.length(x)[0] == pytest.approx(quad(speed, 0, 1, limit=200)[0], rel=1e-6)


def test_curvature_in_3d_is_rotation_invariant_and_the_planar_one() -> None:
    """A planar curve turned in space keeps its curvature; in the plane z = const the 3-D formula is the 2-D
    one, computed here by the 2-D family on the same control points."""
    from scipy.spatial.transform import Rotation

    flat = curveplan.load_config({"scenario": {"bounds": [-50, 50, -50, 50], "start": [0, 0], "goal": [10, 3]},
                                  "path": {"family": "bezier", "degree": 4}, "optimizer": {"name": "gwo"}})
    plane = curveplan.build_problem(flat).family
    xy = np.array([2.0, 6.0, 5.0, -4.0, 9.0, 8.0])
    turn = Rotation.from_euler("xyz", (30.0, 50.0, -20.0), degrees=True)
    start, goal = turn.apply([0.0, 0.0, 0.0]), turn.apply([10.0, 3.0, 0.0])
    space = curveplan.load_config({"scenario": {"bounds": [-50, 50, -50, 50, -50, 50], "start": start.tolist(),
                                                "goal": goal.tolist()},
                                   "path": {"family": "bezier", "degree": 4}, "optimizer": {"name": "gwo"}})
    family = curveplan.build_problem(space).family
    inner = turn.apply(np.column_stack([xy.reshape(3, 2), np.zeros(3)])).ravel()
    t = np.linspace(0.01, 0.99, 50)
    assert np.allclose(family.points(inner, t)[0], turn.apply(np.column_stack([plane.points(xy, t)[0],
                                                                                np.zeros(50)])))
    assert np.allclose(family.curvature(inner, t), plane.curvature(xy, t), rtol=1e-9)


def test_a_3d_polyline_is_fitted() -> None:
    problem = curveplan.build_problem(_config(path={"family": "bspline", "control_points": 4}))
    x = np.random.default_rng(5).uniform(problem.lower, problem.upper)
    line = problem.family.points(x, np.linspace(0, 1, 400))[0]
    fitted = problem.family.fit(line)
    assert np.abs(problem.family.points(fitted, np.linspace(0, 1, 50))[0]
                  - problem.family.points(x, np.linspace(0, 1, 50))[0]).max() < 1e-2


# ------------------------------------------------------------------------------------------------------------
# The continuous test in 3-D: conservative and tight against a dense reference; the bounds are a wall.

def _reference_clearance(problem: curveplan.RouteProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per route, the smallest signed distance to any obstacle along the curve, by the solids' exact formulas:
    at 4,001 points, then for each obstacle refined around the closest one by scipy's bounded scalar
    minimization over t (to 1e-12); and a lower bound of the distance to the walls (the sampled one less half
    the largest step between samples, as each curve point is that close to a sample)."""
    from scipy.optimize import minimize_scalar

    t = np.linspace(0, 1, 4001)
    pts = problem.family.points(X, t)
    family, obstacles = problem.family, problem.scenario.obstacles
    out = np.full(len(X), np.inf)
    for ob in obstacles:
        gaps = ob.signed_distance(pts[..., 0], pts[..., 1], pts[..., 2])
        for p, k in enumerate(gaps.argmin(axis=1)):
            f = lambda u, p=p, ob=ob: float(ob.signed_distance(*family.points(X[p], np.array([u]))[0, 0]))  # noqa: E731
            low, high = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
            best = minimize_scalar(f, bounds=(low, high), method="bounded", options={"xatol": 1e-12})
            out[p] = min(out[p], gaps[p, k], best.fun)
    step = np.sqrt((np.diff(pts, axis=1) ** 2).sum(axis=-1)).max(axis=1)
    wall = np.minimum(pts - problem.scenario.lower, problem.scenario.upper - pts).min(axis=(1, 2)) - step / 2
    return out, wall


def test_the_continuous_test_in_3d_is_conservative_and_tight() -> None:
    problem = curveplan.build_problem(_config(path={"family": "bezier", "degree": 3}))
    rng = np.random.default_rng(11)
    X = rng.uniform(problem.lower, problem.upper, (200, problem.n_var))
    ev = problem.evaluate(X, verify=True)
    clearance, wall = _reference_clearance(problem, X)
    tau = problem.test_tolerance
    assert not np.any(ev.feasible & (clearance <= 0.0))  # conservative
    assert np.all(ev.feasible[(clearance > tau) & (wall > tau)])  # tight
    assert np.all(ev.verified[ev.feasible])  # every feasible route verified
    assert 0.05 < ev.feasible.mean() < 0.95  # both kinds of route are there
    ok = ev.feasible
    assert np.all(ev.clearance[ok] <= clearance[ok] + 1e-9)
    assert np.all(ev.clearance[ok] >= clearance[ok] - tau / 10)


def test_a_route_over_the_ceiling_is_infeasible_in_continuous_mode_only() -> None:
    """A Bezier stays in the hull of its control points, so it leaves the bounds only when control_bounds
    reach beyond them: then the continuous test's wall (z <= 10 here) rejects it; the samples test does not
    look at the bounds."""
    text = CITY.replace("goal = [19, 19, 3]", "goal = [19, 19, 3]\ncontrol_bounds = [0, 20, 0, 20, 0, 30]")
    problem = curveplan.build_problem(_config(text))
    over = np.array([1.0, 1.0, 25.0, 19.0, 19.0, 25.0])
    assert problem.family.points(over)[0, :, 2].max() > 10.0
    ev = problem.evaluate(over, verify=True)
    assert not ev.feasible[0] and not ev.verified[0] and ev.samples_feasible[0]


def test_lower_bound_in_3d_is_the_straight_line_and_results_carry_it() -> None:
    report = curveplan.run(_config())
    run = report.runs[0].to_dict()
    straight = float(np.linalg.norm(np.subtract((19, 19, 3), (1, 1, 2))))
    assert run["lower_bound"] == pytest.approx(straight)
    if run["feasible"]:
        assert run["ratio"] == pytest.approx(run["length"] / straight) and run["ratio"] >= 1.0
    json.dumps(report.to_dict(), allow_nan=False)


def test_a_3d_run_is_reproducible_and_reaches_a_verified_route() -> None:
    config = _config(optimizer={"name": "gwo", "population": 20, "iterations": 25, "seed": 7})
    first, second = curveplan.run(config), curveplan.run(_config(optimizer={"name": "gwo", "population": 20,
                                                                            "iterations": 25, "seed": 7}))
    a, b = timeless(first.runs[0].to_dict()), timeless(second.runs[0].to_dict())
    assert a == b
    assert a["feasible"] and a["verified"]


def test_evaluate_takes_3d_params(tmp_path, capsys) -> None:
    path = tmp_path / "city.toml"
    path.write_text(CITY)
    assert main(["evaluate", str(path), "--params", "2,12,8,18,12,8"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"feasible", "continuous_feasible", "samples_feasible", "verified", "lower_bound"}
