"""Every registered plugin keeps its contract (curveplan.testing), and the checks catch a broken plugin."""

from __future__ import annotations

import numpy as np
import pytest

import curveplan
from curveplan.testing import check_checker, check_constraint, check_optimizer, check_path_family

PLUGINS = curveplan.get_plugin_manager(autoload=False)


@pytest.mark.parametrize("name", PLUGINS.path_families.names())
def test_path_family_contract(name: str) -> None:
    check_path_family(PLUGINS.path_families.get(name))


@pytest.mark.parametrize("name", PLUGINS.checkers.names())
def test_checker_contract(name: str) -> None:
    check_checker(PLUGINS.checkers.get(name))


@pytest.mark.parametrize("name", PLUGINS.optimizers.names())
def test_optimizer_contract(name: str) -> None:
    check_optimizer(PLUGINS.optimizers.get(name))


@pytest.mark.parametrize("name", PLUGINS.constraints.names())
def test_constraint_contract(name: str) -> None:
    check_constraint(PLUGINS.constraints.get(name))


# The checks must be able to fail: each broken plugin below breaks one rule.

class GlobalRandom(curveplan.Optimizer):
    name = "global-random"
    description = "draws from a fresh generator each time, ignoring the rng it is given"

    def _optimize(self, search, rng):
        local = np.random.default_rng()
        for _ in range(search.iterations + 1):
            search.evaluate(local.uniform(search.lower, search.upper, (search.population, search.n_var)))
            search.end_iteration()


class Outside(curveplan.Optimizer):
    name = "outside"
    description = "evaluates outside the box"

    def _optimize(self, search, rng):
        search.evaluate(np.full((search.population, search.n_var), 2.0))


class Lenient(curveplan.ConstraintHandler):
    name = "lenient"
    description = "forgives a few violations"

    def _fitness(self, length, violated):
        return 1.0 / length - 0.01 * violated.mean(axis=(1, 2))


class Leaky(curveplan.Checker):
    name = "leaky"
    description = "ignores circles"
    kinds = ("rectangle", "circle", "polygon")

    def _compile(self, scenario):
        inner = PLUGINS.checkers.get("analytic")().compile(scenario)
        circles = [i for i, ob in enumerate(scenario.obstacles) if ob.name == "circle"]

        class Model(curveplan.CollisionModel):
            n_obstacles = inner.n_obstacles

            def inside(self, points):
                out = inner.inside(points)
                out[:, circles] = False
                return out

        return Model()


@pytest.mark.parametrize("check, plugin, message", [
    (check_optimizer, GlobalRandom, "the same seed gave a different run"),
    (check_optimizer, Outside, "outside the bounds"),
    (check_constraint, Lenient, "an infeasible route ranks at or above a feasible one"),
    (check_checker, Leaky, "inside disagrees with shapely for obstacle 1 \\(circle\\)"),
])
def test_the_checks_catch_a_broken_plugin(check, plugin, message) -> None:
    with pytest.raises((AssertionError, ValueError), match=message):
        check(plugin)
