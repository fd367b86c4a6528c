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

#: This module on one worker (xdist group), so that :func:`drawn_once`'s scenes are drawn once.
pytestmark = pytest.mark.xdist_group("warm-start-goals-scenes")

#: The scene makers as the parametrized test below calls them: the generator itself, every call a fresh draw.
MAKERS = {"field_scene": goals.field_scene, "corridor_scene": goals.corridor_scene, "gaps_scene": goals.gaps_scene}


@pytest.fixture(scope="module", autouse=True)
def drawn_once():
    """Each scene drawn once for the module, where the benchmark's own code asks for it (goals.cases() draws
    every generated scene, once per _from_raw; a field takes 0.2-0.4 s of rejection sampling): a scene is a
    function of its arguments, which test_scenes_are_valid_with_a_finite_lower_bound checks on two fresh
    draws of the unmemoized generator (MAKERS). Each call gets its own copy."""
    import copy
    import functools

    with pytest.MonkeyPatch.context() as patch:
        for name, make in MAKERS.items():
            memo = functools.cache(make)
            patch.setattr(goals, name, functools.wraps(make)(lambda *a, memo=memo, **k: copy.deepcopy(memo(*a, **k))))
        yield


@pytest.mark.parametrize("seed", [1, 4])
@pytest.mark.parametrize("make, clearance", [(MAKERS["field_scene"], 0.0), (MAKERS["corridor_scene"], 0.0),
                                             (MAKERS["gaps_scene"], 0.2)])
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


def _row(init, seed, ratio, warm=1.0, reference=False):
    return {"case": "paper/rectangle", "family": "cubic bezier", "lower_bound": 10.0, "warm_seconds": warm,
            "reference": reference, "optimizer": "gwo", "init": init, "seed": seed, "iterations": 100,
            "ratio": ratio, "seconds": 0.1, "reached": {"1.05": None, "1.01": None, "1.005": None}}


def test_a_rerun_of_one_init_replaces_its_runs_and_keeps_the_others(tmp_path):
    import json

    first, second = tmp_path / "first.jsonl", tmp_path / "second.jsonl"
    first.write_text("".join(json.dumps(r) + "\n" for r in [_row("random", 0, 1.2), _row("shortest-path", 0, 1.1),
                                                            _row("random", 1, 1.3)]))
    second.write_text(json.dumps(_row("shortest-path", 0, 1.01, warm=2.0)) + "\n")
    (res,) = goals._from_raw([str(first), str(second)])
    assert sorted((r.init, r.seed, r.ratio) for r in res.runs) == [("random", 0, 1.2), ("random", 1, 1.3),
                                                                    ("shortest-path", 0, 1.01)]
    assert res.warm_seconds == 2.0
    tables = goals._tables([res])
    assert "| paper/rectangle | cubic bezier | gwo | shortest-path | 100% | 1.0100 |" in tables
    (alone,) = goals._from_raw([str(second)])  # only one init's cells: the tables leave the other out
    assert "| gwo | random |" not in goals._tables([alone])
