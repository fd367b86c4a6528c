"""The 3-D checkers (analytic, fcl, trimesh) against each other and against dense references: inside on random
points away from surfaces, distances, and the continuous test's verdicts on random routes, per solid kind."""

from __future__ import annotations

import fcl  # noqa: F401 - required: a broken install fails here, it is not skipped
import numpy as np
import pytest
import trimesh  # noqa: F401 - required: a broken install fails here, it is not skipped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from curveplan.run import build_problem

TORUS = "torus.stl"
BOUNDS = [0.0, 20.0, 0.0, 20.0, 0.0, 20.0]
KINDS = {
    "box": {"kind": "box", "min": [7.0, 6.0, 5.0], "max": [13.0, 14.0, 15.0]},
    "sphere": {"kind": "sphere", "center": [10.0, 10.0, 10.0], "radius": 4.0},
    "cylinder": {"kind": "cylinder", "center": [10.0, 10.0], "radius": 3.5, "zmin": 4.0, "zmax": 16.0},
    "prism": {"kind": "prism", "vertices": [[6.0, 6.0], [14.0, 6.0], [14.0, 9.0], [9.0, 9.0], [9.0, 14.0], [6.0, 14.0]],
              "zmin": 3.0, "zmax": 15.0},
    "mesh": {"kind": "mesh", "file": TORUS},
}
SETTINGS = settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def problems(obstacle: dict, clearance: float = 0.0, tolerance: float = 4e-2) -> dict:
    """The scene of one solid, compiled by each 3-D checker that takes it (fcl and trimesh at *tolerance*)."""
    import curveplan_builtins.scenarios as scenarios

    base = scenarios.__file__.rsplit("/", 1)[0]
    ob = dict(obstacle)
    if ob["kind"] == "mesh":
        ob["file"] = f"{base}/{TORUS}"
    out = {}
    for backend in ("analytic", "fcl", "trimesh"):
        if backend == "analytic" and ob["kind"] == "mesh":
            continue
        out[backend] = build_problem({
            "scenario": {"bounds": BOUNDS, "start": [1.0, 1.0, 1.0], "goal": [19.0, 19.0, 19.0], "obstacles": [ob]},
            "checker": {"backend": backend, **({} if backend == "analytic" else {"tolerance": tolerance})},
            "optimizer": {"name": "ga"}, "path": {"family": "bezier", "samples": 60},
            "objective": {"clearance": clearance}})
    return out


def reference_clearance(problem, X: np.ndarray, reach: float = 1.0) -> np.ndarray:
    """Each curve's distance to the obstacle on a dense sampling, where it is below *reach* (points farther from
    the obstacle's box than that get the box's distance): the exact formula, or the torus's own surface."""
    from curveplan_builtins.checkers._fields import MeshSurface

    pts = problem.family.points(X, np.linspace(0.0, 1.0, 4001)).reshape(-1, 3)
    ob = problem.scenario.obstacles[0]
    box = np.asarray(ob.bbox())
    d = np.sqrt((np.maximum(np.maximum(box[0::2] - pts, pts - box[1::2]), 0.0) ** 2).sum(axis=1))
    near = np.flatnonzero(d <= reach)
    if ob.has_exact():
        d[near] = ob.signed_distance(*pts[near].T)
    else:
        # every curve starts outside, so one that keeps clear of the surface stays outside
        d[near] = MeshSurface(*ob.mesh(0.0)).distance(*pts[near].T)
    return np.maximum(d, 0.0).reshape(len(X), -1).min(axis=1)


def routes(problem, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(problem.lower, problem.upper, (n, problem.n_var))


@pytest.mark.parametrize("kind", list(KINDS))
def test_continuous_verdicts_agree_and_never_accept_a_colliding_route(kind):
    by = problems(KINDS[kind], clearance=0.3)
    first = next(iter(by.values()))
    X = routes(first, 200, 1)
    verdict = {name: ~p.violations(X)[:, :-1].any(axis=(1, 2)) for name, p in by.items()}
    check_verdicts(by, X, verdict, 0.3, kind)


def check_verdicts(by: dict, X: np.ndarray, verdict: dict, clearance: float, what: str) -> None:
    """No route accepted below the clearance (dense reference); where the checkers' verdicts differ, the
    route's true clearance lies in the band (c, c + tau] where the continuous test may answer either way (tau
    the largest of the checkers' tolerances; analytic's is 1e-4 of the extent, the others' set here); and
    they differ on few routes (at most 2% here; benchmarks/checkers_3d.py counts 10,000 per kind)."""
    first = next(iter(by.values()))
    accepted = np.flatnonzero(np.any(list(verdict.values()), axis=0))
    assert accepted.size and accepted.size < len(X), "the sample needs feasible and infeasible routes"
    true = reference_clearance(first, X[accepted])
    assert np.all(true > clearance), (what, true.min())
    tau = max(p.test_tolerance for p in by.values())
    differ = np.flatnonzero(np.any([v != verdict["trimesh"] for v in verdict.values()], axis=0))
    assert differ.size <= max(1, len(X) // 50), (what, differ.size)
    if differ.size:
        assert np.all(reference_clearance(first, X[differ]) <= clearance + tau), what


@SETTINGS
@given(angles=st.lists(st.floats(-90.0, 90.0), min_size=3, max_size=3))
def test_rotated_box_inside_and_distance_agree(angles):
    ob = {**KINDS["box"], "rotation": angles}
    by = problems(ob)
    box = by["analytic"].scenario.obstacles[0]
    rng = np.random.default_rng(len(angles))
    pts = rng.uniform(2.0, 18.0, (1, 3000, 3))
    sdf = box.signed_distance(*pts[0].T)
    far = np.abs(sdf) > 0.05
    for name, p in by.items():
        assert np.array_equal(p.model.inside(pts)[0, 0][far], (sdf <= 0)[far]), name
    X = routes(by["analytic"], 40, 2)
    exact = by["analytic"].model.clearance(by["analytic"].family.polyline(X, 1e-3))
    for name in ("fcl", "trimesh"):
        got = by[name].model.clearance(by[name].family.polyline(X, 1e-3))
        tol = by[name].test_tolerance
        assert np.all(got <= exact + 1e-6) and np.all(got >= exact - tol), name
    verdict = {n: ~p.violations(X)[:, :-1].any(axis=(1, 2)) for n, p in by.items()}
    check_verdicts(by, X, verdict, 0.0, f"box rotated by {angles}")


def test_a_chord_wholly_inside_the_torus_tube_violates():
    by = problems(KINDS["mesh"])
    # the torus: major radius 4 about the x axis through (10, 10, 10), tube radius 1.2
    a = np.array([[[9.8, 14.0, 10.0], [9.9, 14.1, 10.1]]])
    b = np.array([[[10.2, 13.9, 10.3], [10.1, 14.0, 9.9]]])
    for name, p in by.items():
        assert p.model.pieces_violate(a, b, np.zeros(1)).all(), name
        assert p.model.inside(a).all(), name
        assert np.all(p.model.distance(a, b) == 0.0), name
    # and one in the hole of the ring, clear of it
    hole = np.array([[[10.0, 10.0, 10.0]]])
    for name, p in by.items():
        assert not p.model.pieces_violate(hole, hole + 0.5, np.full(1, 0.5)).any(), name


def test_inside_agrees_per_kind_away_from_surfaces():
    from curveplan_builtins.checkers._fields import MeshSurface

    rng = np.random.default_rng(3)
    pts = rng.uniform(2.0, 18.0, (1, 600, 3))
    for kind, ob in KINDS.items():
        by = problems(ob)
        solid = next(iter(by.values())).scenario.obstacles[0]
        if solid.has_exact():
            sdf = solid.signed_distance(*pts[0].T)
        else:
            surface = MeshSurface(*solid.mesh(0.0))
            sdf = np.where(surface.contains_winding(*pts[0].T), -1.0, 1.0) * surface.distance(*pts[0].T)
        far = np.abs(sdf) > 0.05
        for name, p in by.items():
            assert np.array_equal(p.model.inside(pts)[0, 0][far], (sdf <= 0)[far]), (kind, name)


def test_shapely_says_it_is_2d_only(tmp_path):
    from curveplan.cli import main

    config = tmp_path / "c.toml"
    config.write_text('[scenario]\nname = "demo/city"\n[checker]\nbackend = "shapely"\n[optimizer]\nname = "ga"\n')
    assert main(["run", str(config)]) == 2


def test_inside_of_route_samples_in_the_torus_matches_a_ray_test_per_sample():
    """fcl and trimesh decide samples in a mesh's box by the chords between them (one ray test per run of
    samples whose chords do not cross the surface); the reference tests every sample."""
    from curveplan_builtins.checkers._fields import MeshSurface

    by = problems(KINDS["mesh"])
    X = routes(by["fcl"], 20, 5)
    pts = by["fcl"].family.points(X)
    surface = MeshSurface(*by["fcl"].scenario.obstacles[0].mesh(0.0))
    reference = surface.contains_rays(*pts.reshape(-1, 3).T).reshape(pts.shape[:2])
    assert reference.any()
    for name, p in by.items():
        assert np.array_equal(p.model.inside(pts)[:, 0], reference), name
