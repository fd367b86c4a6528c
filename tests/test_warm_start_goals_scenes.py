"""The scene generator of benchmarks/warm_start_goals.py: valid scenes, free ends, a finite lower bound,
the same scene for the same seed, and the issue's shape (20-50 obstacles, 3-5 turns, narrow gaps)."""

from __future__ import annotations

import importlib.util
import math
import pathlib
import sys

import pytest

_BENCHMARKS = pathlib.Path(__file__).parents[1] / "benchmarks"
sys.path.insert(0, str(_BENCHMARKS))  # warm_start_goals imports warm_start's budget
_spec = importlib.util.spec_from_file_location("warm_start_goals", _BENCHMARKS / "warm_start_goals.py")
goals = sys.modules.setdefault("warm_start_goals", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(goals)


@pytest.mark.parametrize("seed", [1, 4])
@pytest.mark.parametrize("make, clearance", [(goals.field_scene, 0.0), (goals.corridor_scene, 0.0),
                                             (goals.gaps_scene, 0.2)])
def test_scenes_are_valid_with_a_finite_lower_bound(make, clearance, seed):
    table = make(seed)
    assert table == make(seed)  # a function of the seed
    bound = goals.check_scene(table, clearance)
    straight = math.dist(table["start"], table["goal"])
    assert math.isfinite(bound) and bound >= straight - 1e-9


def test_scenes_have_the_issues_shape():
    for seed in range(1, 4):
        assert 20 <= len(goals.field_scene(seed)["obstacles"]) <= 50
        corridor = goals.corridor_scene(seed)
        assert corridor["description"].split(" turns")[0][-1] in "345"
        assert len(corridor["obstacles"]) == 2  # the corridor splits the box's rest in two
    gaps = goals.gaps_scene(1, clearance=0.2)["obstacles"]
    for low, high in zip(gaps[::2], gaps[1::2]):
        assert 1.1 * 0.4 - 1e-3 <= high["y"][0] - low["y"][1] <= 1.3 * 0.4 + 1e-3


def test_a_scene_without_a_route_is_refused():
    table = goals.gaps_scene(1, clearance=0.2)
    with pytest.raises(ValueError, match="no collision-free route"):
        goals.check_scene(table, clearance=0.3)  # every gap narrower than 2 x 0.3
