"""The public faces of the plugin hooks: PathFamily's validated wrappers of its underscore hooks, the
collision model's and the obstacle kinds' capability flags, and the fcl checker's 3-D kinds told apart by
class, not by name."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
import pytest
import trimesh

from curveplan import CollisionModel, Obstacle, Scenario, Solid
from curveplan.fit import fit
from curveplan_builtins.checkers._fcl3d import Fcl3dModel
from curveplan_builtins.paths.bezier import Bezier
from curveplan_builtins.paths.bspline import BSplinePath
from curveplan_builtins.solids import Box

SCENE = Scenario(name="test", bounds=(0.0, 10.0, 0.0, 10.0), start=(0.5, 1.0), goal=(9.5, 8.0))


class WrongBound(Bezier):
    name = "wrong-bound"

    def _acceleration_bound(self, params: np.ndarray) -> np.ndarray:
        return np.zeros(len(params) + 1)


class WrongBreaks(BSplinePath):
    name = "wrong-breaks"

    def _chord_breaks(self) -> np.ndarray:
        return np.array([0, self.samples])


class WrongFit(Bezier):
    name = "wrong-fit"

    def _fit(self, t: np.ndarray, target: np.ndarray, guess: np.ndarray | None) -> np.ndarray:
        return np.zeros(self.n_var + 1)


def test_the_wrappers_give_the_hooks_answers() -> None:
    family = BSplinePath(SCENE, BSplinePath.Options(control_points=4, degree=1), samples=101)
    X = np.random.default_rng(0).uniform(family.lower, family.upper, (5, family.n_var))
    np.testing.assert_array_equal(family.acceleration_bound(X), family._acceleration_bound(X))
    np.testing.assert_array_equal(family.chord_breaks(), [0, 20, 40, 60, 80, 100])  # the knots' samples
    assert family.chord_issue() is None
    assert "multiple of 5" in BSplinePath(SCENE, BSplinePath.Options(control_points=4, degree=1),
                                          samples=100).chord_issue()
    cubic = Bezier(SCENE, Bezier.Options(degree=3), samples=101)
    assert cubic.chord_breaks().size == 0
    t = np.linspace(0.0, 1.0, 11)
    x = cubic.fit_at(t, cubic.points(X[0, :4], t)[0])
    np.testing.assert_allclose(x, X[0, :4], atol=1e-9)  # the exact linear solve gives the curve back
    np.testing.assert_array_equal(fit(cubic, np.array([SCENE.start, SCENE.goal])),
                                  cubic.fit(np.array([SCENE.start, SCENE.goal])))


def test_the_wrappers_refuse_wrong_answers_and_arguments() -> None:
    X = np.full((3, 4), 5.0)
    with pytest.raises(ValueError, match=r"_acceleration_bound must give shape \(3,\)"):
        WrongBound(SCENE, Bezier.Options(), samples=51).acceleration_bound(X)
    with pytest.raises(ValueError, match=r"_chord_breaks must give sample indices in \[0, 50\]"):
        WrongBreaks(SCENE, BSplinePath.Options(), samples=51).chord_breaks()
    t, target = np.linspace(0.0, 1.0, 5), np.zeros((5, 2))
    with pytest.raises(ValueError, match=r"_fit must give shape \(4,\)"):
        WrongFit(SCENE, Bezier.Options(), samples=51).fit_at(t, target)
    cubic = Bezier(SCENE, Bezier.Options(), samples=51)
    with pytest.raises(ValueError, match=r"targets \(n, 2\)"):
        cubic.fit_at(t, np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"shape \(P, 4\)"):
        cubic.fit_at(t, target, guess=np.zeros(3))


class _Inside(CollisionModel):
    n_obstacles = 0

    def inside(self, points: np.ndarray) -> np.ndarray:
        return np.zeros((len(points), 0, points.shape[1]), dtype=bool)


class _Pieces(_Inside):
    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        return np.zeros((len(a), 0, a.shape[1]), dtype=bool)


class _Distance(_Inside):
    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.zeros((len(a), 0, a.shape[1]))


def test_a_model_tests_pieces_by_its_own_primitive_or_by_distances() -> None:
    assert not _Inside.can_test_pieces and not _Inside.has_distance
    assert _Pieces.can_test_pieces and not _Pieces.has_distance
    assert _Distance.can_test_pieces and _Distance.has_distance


def test_a_solids_contains_is_3d_and_not_the_2d_test() -> None:
    assert not hasattr(Obstacle, "contains")  # declared for the kinds that have it, not defined
    assert not Obstacle.has_contains() and not Solid.has_contains() and not Box.has_contains()
    assert Box.has_exact()


@dataclasses.dataclass(frozen=True)
class Cube(Solid):
    """A plugin's kind that happens to be called "box": not the built-in Box, so fcl takes its mesh."""

    name: ClassVar[str] = "box"
    description: ClassVar[str] = "cube: center, half"
    center: tuple[float, ...] = (5.0, 5.0, 5.0)
    half: float = 1.0

    def mesh(self, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
        cube = trimesh.creation.box(extents=[2 * self.half] * 3)
        return np.asarray(cube.vertices) + self.center, np.asarray(cube.faces)

    def bbox(self) -> tuple[float, float, float, float, float, float]:
        (x, y, z), h = self.center, self.half
        return (x - h, x + h, y - h, y + h, z - h, z + h)


def test_fcl_tells_the_builtin_box_from_a_kind_of_the_same_name() -> None:
    """The built-in Box has fields min and max, the plugin's kind centre and half: dispatched by name, the
    plugin's would be read as a Box (and fail); by class it is taken by its mesh, and both answer alike."""
    points = np.array([[[5.0, 5.0, 5.0], [5.0, 5.0, 5.9], [5.0, 5.0, 6.2], [3.0, 5.0, 5.0]]])
    expected = [[[True, True, False, False]]]
    for solid in (Cube(), Box(min=(4.0, 4.0, 4.0), max=(6.0, 6.0, 6.0))):
        model = Fcl3dModel((solid,), 1e-3)
        np.testing.assert_array_equal(model.inside(points), expected)
