"""Growing the search's spheres where the mesh verification found them short (the warm start's cover rounds)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from curveplan.errors import ConfigError
from curveplan_builtins.manipulator.arm_checker import ArmChecker
from curveplan_builtins.manipulator.mesh_verifier import MeshVerifier
from curveplan_builtins.manipulator.moveit_scene import read_scene
from curveplan_builtins.manipulator.robot import RobotModel
from curveplan_builtins.manipulator.sphere_model import SphereCollisionModel
from curveplan_builtins.robots import builtin_problems


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel.builtin("panda")


def _posed_meshes(robot: RobotModel, q: np.ndarray) -> dict[int, trimesh.Trimesh]:
    """Each link's collision mesh at configuration q, posed by the kinematics (trimesh, independently of fcl)."""
    T = robot.kinematics.link_transforms(q)
    out = {}
    for g in robot.geometry:
        mesh = trimesh.load(g.mesh, force="mesh", process=False)
        mesh.vertices = np.asarray(mesh.vertices) * g.scale
        mesh.apply_transform(T[g.link] @ g.origin)
        out[g.link] = mesh
    return out


def test_cover_makes_the_spheres_reject_what_the_meshes_rejected(panda: RobotModel) -> None:
    """The first of 400 random configurations in bookshelf_tall/0002's scene that the spheres pass (5 mm of
    clearance) and the meshes reject: the verifier's witnesses lie in the collision meshes of the links they
    name (trimesh, the convex meshes' face planes); after `cover` each lies at least the margin inside a
    sphere of its link, only those links' spheres grew, and the spheres reject the configuration; `uncover`
    restores every gap."""
    scene = read_scene(next(p for p in builtin_problems("panda") if p.label == "bookshelf_tall/0002").scene)
    spheres = SphereCollisionModel(panda, scene.shapes, scene.allowed_pairs, clearance=0.005)
    meshes = MeshVerifier(panda, scene.shapes, tau=0.002, allowed_pairs=scene.allowed_pairs)
    q_all = np.random.default_rng(0).uniform(panda.lower, panda.upper, (400, panda.n))
    q = next(q for q in q_all[~spheres.in_collision(q_all)] if not meshes.state_free(q))
    before = spheres.sphere_distances(q)
    links, points = meshes.witnesses(q)
    assert len(links) == len(points) > 0
    posed = _posed_meshes(panda, q)
    for link, point in zip(links, points):  # each link's collision mesh is convex: its hull is the solid
        hull = posed[link].convex_hull
        assert (hull.face_normals @ point - np.einsum("fi,fi->f", hull.face_normals, hull.triangles[:, 0])).max() < 1e-4
    grown = spheres.cover(q, links, points, margin=0.002)
    assert grown.any() and set(panda.sphere_link[grown > 0]) <= set(links)
    centers = panda.spheres(q)
    radius = panda.sphere_radius + spheres.padding
    for link, point in zip(links, points):
        own = panda.sphere_link == link
        assert (radius[own] - np.linalg.norm(centers[own] - point, axis=1)).max() >= 0.002 - 1e-12
    assert spheres.in_collision(q)
    spheres.uncover(grown)
    after = spheres.sphere_distances(q)
    assert np.allclose(after[0], before[0], atol=1e-12) and np.allclose(after[1], before[1], atol=1e-12)


def test_cover_rounds_is_checked() -> None:
    assert ArmChecker.Options(cover_rounds=0).cover_rounds == 0
    with pytest.raises(ConfigError, match="cover_rounds"):
        ArmChecker.Options(cover_rounds=-1)


def test_the_warm_start_leaves_spheres_whose_growth_would_block_the_ends(panda: RobotModel) -> None:
    """`plan_polylines` on bookshelf_tall/0002 with a planner whose path the meshes reject by self-collision
    (through a configuration the spheres pass, link5 against link7): covering the witnesses would grow a link5
    sphere by 32 mm into the start's and the goal's other spheres, so the growth is undone, the spheres are as
    before, the planner is not asked again and its path is what the warm start gets (the search and the
    final verification judge it)."""
    import curveplan

    problem = curveplan.build_problem({"scenario": {"robot": "panda", "problem": "bookshelf_tall/0002"},
                                       "path": {"family": "bspline", "control_points": 5},
                                       "checker": {"backend": "arm"}, "optimizer": {"name": "de"}})
    model = problem.model
    ends = np.array([problem.scenario.start, problem.scenario.goal])
    q_all = np.random.default_rng(0).uniform(panda.lower, panda.upper, (400, panda.n))
    spheres = model.spheres
    bad = next(q for q in q_all[~spheres.in_collision(q_all)] if not model.verifier.state_free(q))
    path = np.stack([ends[0], bad, ends[1]])
    assert model.verifier.verify(path).reason == "self"
    before = spheres.sphere_distances(ends)
    asked = []

    def planner(a: np.ndarray, b: np.ndarray, raw: list) -> list[np.ndarray]:
        asked.append(1)
        return [path]

    model._plan = planner
    out = model.plan_polylines(problem.scenario)
    assert len(asked) == 1 and len(out) == 1 and np.array_equal(out[0], path)
    assert not spheres.padding.any() and not spheres.in_collision(ends).any()
    assert np.allclose(spheres.sphere_distances(ends)[1], before[1], atol=1e-12)


def test_refine_rejected_grows_the_spheres_where_the_meshes_reject_a_route_and_undoes_it(panda: RobotModel) -> None:
    """The run's refinement after a rejected verification (`refine_rejected`) on bookshelf_tall/0002: for a
    route start -> q -> goal through a configuration q the spheres pass and the meshes reject, the spheres grow
    at the meshes' witnesses where the route is first rejected, until they reject that pose (so the search
    again avoids it), and the undo returned leaves every sphere as built; a route the meshes pass is not
    refined."""
    import curveplan

    problem = curveplan.build_problem({"scenario": {"robot": "panda", "problem": "bookshelf_tall/0002"},
                                       "path": {"family": "bspline", "control_points": 5},
                                       "checker": {"backend": "arm"}, "optimizer": {"name": "de"}})
    model, spheres = problem.model, problem.model.spheres
    ends = np.array([problem.scenario.start, problem.scenario.goal])
    assert model.refine_rejected(np.stack([ends[0], ends[0]])) is None  # the meshes pass it
    before = spheres.sphere_distances(ends)
    q_all = np.random.default_rng(1).uniform(panda.lower, panda.upper, (400, panda.n))
    refined = 0
    for q in q_all[~spheres.in_collision(q_all)][:60]:
        path = np.stack([ends[0], q, ends[1]])
        verdict = model.verifier.verify(path)
        if verdict.ok:
            continue
        undo = model.refine_rejected(path)
        if undo is None:  # the growth would block an end: nothing changed
            assert not spheres.padding.any()
            continue
        k = min(int(verdict.where), 1)
        rejected = path[k] + (verdict.where - k) * (path[k + 1] - path[k])
        assert spheres.padding.any() and spheres.in_collision(rejected)
        assert not spheres.in_collision(ends).any()
        undo()
        assert not spheres.padding.any()
        refined += 1
        if refined == 2:
            break
    assert refined == 2
    assert np.allclose(spheres.sphere_distances(ends)[0], before[0], atol=1e-12)
