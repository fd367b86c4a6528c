"""The built-in Panda and its MotionBenchMaker problems ship with the package."""

from __future__ import annotations

import pytest

from curveplan_builtins.robots import ROBOTS_DIR, builtin_problems, builtin_robot

FAMILIES = {"bookshelf_small", "bookshelf_tall", "bookshelf_thin", "box", "cage", "table_pick", "table_under_pick"}


def test_panda_files_exist_with_licence() -> None:
    panda = builtin_robot("panda")
    for path in (panda.urdf, panda.spherized_urdf, panda.srdf):
        assert path.is_file()
    assert "Apache License" in (ROBOTS_DIR / "panda" / "LICENSE.txt").read_text()
    assert sorted(p.name for p in (ROBOTS_DIR / "panda" / "meshes" / "collision").glob("*.obj")) == [
        "finger.obj", "hand.obj", *[f"link{i}.obj" for i in range(8)]]


def test_two_problems_of_each_family() -> None:
    problems = builtin_problems("panda")
    assert len(problems) == 14
    assert {p.family for p in problems} == FAMILIES
    assert all(p.scene.is_file() and p.request.is_file() for p in problems)
    assert problems[0].label == "bookshelf_small/0001"


def test_unknown_robot_names_the_known_ones() -> None:
    with pytest.raises(KeyError, match="panda"):
        builtin_robot("ur5")
