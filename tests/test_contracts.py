"""Every registered plugin keeps its contract (curveplan.testing), and the checks catch a broken plugin."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import curveplan
from curveplan.testing import (
    ContractCase,
    check_checker,
    check_command,
    check_constraint,
    check_obstacle_kind,
    check_optimizer,
    check_path_family,
    check_scenario,
    contract_cases,
)

PLUGINS = curveplan.get_plugin_manager(autoload=False)
CASES = contract_cases()


def test_every_builtin_has_a_contract_case() -> None:
    kinds = {"obstacle kind": PLUGINS.obstacle_kinds, "path family": PLUGINS.path_families,
             "checker": PLUGINS.checkers, "optimizer": PLUGINS.optimizers, "constraint handler": PLUGINS.constraints,
             "scenario": PLUGINS.scenarios, "command": PLUGINS.commands}
    assert sorted((c.kind, c.name) for c in CASES) == sorted((k, n) for k, r in kinds.items() for n in r.names())


@pytest.mark.parametrize("case", CASES, ids=str)
def test_builtin_contract(case: ContractCase) -> None:
    case.check()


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


class NoBest(curveplan.Optimizer):
    name = "no-best"
    description = "evaluates, then returns a result without its best point"

    def optimize(self, search, rng):
        return dataclasses.replace(super().optimize(search, rng), x=None)

    def _optimize(self, search, rng):
        for _ in range(search.iterations + 1):
            search.evaluate(search.initial_population(rng))
            search.end_iteration()


class Lenient(curveplan.ConstraintHandler):
    name = "lenient"
    description = "forgives a few violations"

    def _fitness(self, length, violated):
        return 1.0 / length - 0.01 * violated.mean(axis=(1, 2))


def _broken(name: str, description: str, changes):
    """A checker whose model answers as the analytic checker's but for the methods ``changes(inner,
    scenario)`` gives (a dict of them)."""

    def _compile(self, scenario):
        inner = PLUGINS.checkers.get("analytic")().compile(scenario)
        attrs = {"n_obstacles": inner.n_obstacles, "inside": lambda self, points: inner.inside(points),
                 "distance": lambda self, a, b: inner.distance(a, b),
                 "pieces_violate": lambda self, a, b, radius: inner.pieces_violate(a, b, radius),
                 **changes(inner, scenario)}
        return type("Model", (curveplan.CollisionModel,), attrs)()

    return type(name.title().replace("-", ""), (curveplan.Checker,), {
        "name": name, "description": description, "kinds": ("rectangle", "circle", "polygon"),
        "_compile": _compile})


def _without_circles(inner, scenario):
    circles = [i for i, ob in enumerate(scenario.obstacles) if ob.name == "circle"]

    def inside(self, points):
        out = inner.inside(points)
        out[:, circles] = False
        return out

    return {"inside": inside, "distance": curveplan.CollisionModel.distance,
            "pieces_violate": curveplan.CollisionModel.pieces_violate}


def _every_second_pair(inner, scenario):
    def pairs(self, a, b, radius):
        piece, obstacle = inner.pieces_violate_pairs(a, b, radius)
        return piece[::2], obstacle[::2]

    return {"pieces_violate_pairs": pairs}


Leaky = _broken("leaky", "ignores circles", _without_circles)
ShortReach = _broken("short-reach", "pieces_violate with half the radius", lambda inner, scenario: {
    "pieces_violate": lambda self, a, b, radius: inner.pieces_violate(a, b, np.asarray(radius) / 2)})
Forgetful = _broken("forgetful", "pieces_violate_pairs drops every second pair", _every_second_pair)


Bezier = PLUGINS.path_families.get("bezier")


class LooseBound(Bezier):
    name = "loose-bound"
    description = "claims half the true bound of |P''|"

    def _acceleration_bound(self, params):
        return super()._acceleration_bound(params) / 2


class BentSecond(Bezier):
    name = "bent-second"
    description = "a second derivative 10% too large"

    def _derivative(self, params, t, order):
        return super()._derivative(params, t, order) * (1.1 if order == 2 else 1.0)


def _help(parser):
    parser.add_argument("--help")


@pytest.mark.parametrize("check, plugin, message", [
    (check_optimizer, GlobalRandom, "the same seed gave a different run"),
    (check_optimizer, Outside, "outside the bounds"),
    (check_optimizer, NoBest, r"its result has no best point \(x is None\)"),
    (check_constraint, Lenient, "an infeasible route ranks at or above a feasible one"),
    (check_checker, Leaky, "inside disagrees with shapely for obstacle 1 \\(circle\\)"),
    (check_checker, ShortReach, "pieces_violate must be True wherever distance <= radius"),
    (check_checker, Forgetful, "pieces_violate_pairs must name exactly the True entries of pieces_violate"),
    (check_path_family, LooseBound, r"_acceleration_bound .* is below \|P''\| = .* sampled on route 0"),
    (check_path_family, BentSecond, "the second derivative disagrees with central differences"),
    (check_command, curveplan.Command("hello", "say hello", _help, print), "add_arguments fails on a fresh parser"),
    (check_command, curveplan.Command("Hello", "say hello", print, print), "name 'Hello' must be lowercase"),
    (check_command, curveplan.Command("hello", "", print, print), "needs a one-line description"),
])
def test_the_checks_catch_a_broken_plugin(check, plugin, message) -> None:
    with pytest.raises((AssertionError, ValueError), match=message):
        check(plugin)


@dataclasses.dataclass(frozen=True)
class Bowtie(curveplan.Obstacle):
    name = "bowtie"
    description = "an outline that crosses itself"

    def outline(self, tolerance):
        return np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])


class Closed(curveplan.Rectangle):
    name = "closed"
    description = "an outline that repeats its first vertex"

    def outline(self, tolerance):
        ring = super().outline(tolerance)
        return np.concatenate([ring, ring[:1]])


class Coarse(curveplan.Circle):
    name = "coarse"
    description = "an outline 100 times coarser than asked for"

    def outline(self, tolerance):
        return super().outline(100 * tolerance)


class Narrow(curveplan.Rectangle):
    name = "narrow"
    description = "a box half as wide as the rectangle"

    def bbox(self):
        return (self.x[0], (self.x[0] + self.x[1]) / 2, self.y[0], self.y[1])


class Loose(curveplan.Rectangle):
    name = "loose"
    description = "a box reaching far beyond the rectangle"

    def bbox(self):
        return (self.x[0] - 1.0, self.x[1], self.y[0], self.y[1])


class Shrunk(curveplan.Circle):
    name = "shrunk"
    description = "contains() answers for a smaller disc than the outline"

    def contains(self, x, y):
        return (x - self.center[0]) ** 2 + (y - self.center[1]) ** 2 <= (0.9 * self.radius) ** 2


class Swollen(curveplan.Circle):
    name = "swollen"
    description = "contains() answers for a larger disc than bbox() and outline"

    def contains(self, x, y):
        return (x - self.center[0]) ** 2 + (y - self.center[1]) ** 2 <= (1.1 * self.radius) ** 2


class Doubled(curveplan.Circle):
    name = "doubled"
    description = "doubles its radius, so it reads back another disc"

    def __post_init__(self):
        object.__setattr__(self, "radius", 2 * self.radius)


class Cached(curveplan.Circle):
    name = "cached"
    description = "keeps a lambda, which does not pickle"

    def __post_init__(self):
        object.__setattr__(self, "_f", lambda x: x)


@dataclasses.dataclass(frozen=True)
class Listed(curveplan.Obstacle):
    name = "listed"
    description = "a field of a type a config cannot give"
    corners: list = dataclasses.field(default_factory=list)

    def outline(self, tolerance):
        return np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


class Plain:
    name = "plain"
    description = "not an Obstacle"


DISC = {"center": [0.0, 0.0], "radius": 1.0}
BOX = {"x": [0.0, 2.0], "y": [0.0, 1.0]}


@pytest.mark.parametrize("kind, fields, message", [
    (Bowtie, {}, "is not a simple ring"),
    (Closed, BOX, "repeats its first vertex"),
    (Coarse, DISC, "strays .* from the boundary"),
    (Narrow, BOX, "does not hold the outline"),
    (Loose, BOX, "is loose"),
    (Shrunk, DISC, r"contains\(\) disagrees with the polygon of its outline"),
    (Swollen, DISC, "outside bbox"),
    (Doubled, DISC, "reads back another obstacle"),
    (Cached, DISC, "does not pickle"),
    (Listed, {}, "does not build from and read back"),
    (curveplan.Circle, {"center": [0.0, 0.0], "radius": -1.0}, "radius: expected a number > 0"),
    (Plain, {}, "must be a dataclass deriving from curveplan.Obstacle"),
])
def test_check_obstacle_kind_catches_a_broken_kind(kind, fields, message) -> None:
    with pytest.raises(AssertionError, match=f"obstacle kind '{kind.name}': .*{message}"):
        check_obstacle_kind(kind, **fields)


ROOM = {"bounds": [0, 10, 0, 10], "start": [0.5, 0.5], "goal": [9.5, 9.5],
        "obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1}]}


def test_check_scenario_passes_a_good_one() -> None:
    scenario = check_scenario(curveplan.ScenarioEntry("test/room", ROOM, "a room"), PLUGINS)
    assert scenario.obstacles == (curveplan.Circle(center=(5.0, 5.0), radius=1.0),)


@pytest.mark.parametrize("name, change, message", [
    ("test/room", {"start": [5.5, 5.0]}, r"the start \[5.5, 5.0\] lies inside obstacle 0 \(circle\)"),
    ("test/room", {"goal": [4.0, 5.0]}, r"the goal \[4.0, 5.0\] lies inside obstacle 0"),
    ("test/room", {"goal": [9.5, 10.5]}, "does not parse as a config would: scenario.goal: point"),
    ("test/room", {"obstacles": [{"kind": "ellipse"}]}, r"obstacles\[0\].kind: unknown obstacle kind 'ellipse'"),
    ("test/room", {"obstacles": [{"kind": "circle", "center": [5, 5], "radius": "1"}]},
     r"obstacles\[0\].radius: expected a number"),
    ("test/room", {"name": "test/other"}, "its table names it 'test/other'"),
    ("Test/Room", {}, "name 'Test/Room' must be lowercase"),
])
def test_check_scenario_catches_a_broken_scenario(name, change, message) -> None:
    with pytest.raises(AssertionError, match=message):
        check_scenario(curveplan.ScenarioEntry(name, {**ROOM, **change}, "a room"), PLUGINS)


class _Contributions:
    """A plugin object with one good and one broken optimizer, an obstacle kind and a scenario using it."""

    @curveplan.hookimpl
    def curveplan_register_optimizers(self):
        return [PLUGINS.optimizers.get("random"), Outside]

    @curveplan.hookimpl
    def curveplan_register_obstacle_kinds(self):
        return [Shrunk]

    @curveplan.hookimpl
    def curveplan_register_scenarios(self):
        table = {**ROOM, "obstacles": [{"kind": "shrunk", "center": [5, 5], "radius": 1}]}
        return [curveplan.ScenarioEntry("test/shrunk", table, "a room with a shrunk disc")]


def test_contract_cases_cover_exactly_a_plugins_contributions() -> None:
    class Own(_Contributions):
        @curveplan.hookimpl
        def curveplan_register_optimizers(self):
            return [Outside]

    cases = {str(c): c for c in contract_cases(Own())}
    assert sorted(cases) == ["obstacle-kind:shrunk", "optimizer:outside", "scenario:test/shrunk"]
    cases["scenario:test/shrunk"].check()  # the plugin's own kind parses it
    with pytest.raises(AssertionError, match="obstacle kind 'shrunk': contains"):
        cases["obstacle-kind:shrunk"].check()  # checked with the fields its scenario gives
    with pytest.raises(ValueError, match="outside the bounds"):
        cases["optimizer:outside"].check()
    with pytest.raises(curveplan.DuplicatePluginError, match="optimizer 'random'"):
        contract_cases(_Contributions())  # a name the built-ins use


@dataclasses.dataclass(frozen=True)
class Ellipse(curveplan.Obstacle):
    """An ellipse with required fields and no scenario using it (a third-party kind as a new user writes it)."""

    name = "ellipse"
    description = "ellipse: center = [x, y], semi-axes a, b"
    center: tuple[float, ...]
    a: float
    b: float

    def __post_init__(self) -> None:
        curveplan.options.check_point(self.center, "center")
        curveplan.options.check_positive(self.a, "a")
        curveplan.options.check_positive(self.b, "b")

    def outline(self, tolerance: float) -> np.ndarray:
        # a chord of angle h deviates from a circle of radius r by about r h^2 / 8: at most the tolerance
        step = np.sqrt(8.0 * tolerance / max(self.a, self.b))
        angle = np.linspace(0.0, 2.0 * np.pi, max(16, int(np.ceil(2.0 * np.pi / step))), endpoint=False)
        return np.column_stack([self.center[0] + self.a * np.cos(angle), self.center[1] + self.b * np.sin(angle)])

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return ((x - self.center[0]) / self.a) ** 2 + ((y - self.center[1]) / self.b) ** 2 <= 1.0


def test_a_kind_with_required_fields_passes_the_kit_without_a_scenario() -> None:
    class EllipsePlugin:
        @curveplan.hookimpl
        def curveplan_register_obstacle_kinds(self):
            return [Ellipse]

    cases = contract_cases(EllipsePlugin())
    assert [str(c) for c in cases] == ["obstacle-kind:ellipse"]
    cases[0].check()
    assert curveplan.testing.sample_fields(Ellipse) == {"center": (0.5, 0.5), "a": 0.25, "b": 0.25}


def test_a_kind_the_kit_cannot_sample_names_its_fields() -> None:
    @dataclasses.dataclass(frozen=True)
    class FromFile(curveplan.Obstacle):
        name = "from-file"
        path: str

        def __post_init__(self) -> None:
            raise curveplan.ConfigError("path", "no such file")

    with pytest.raises(AssertionError, match=r"obstacle kind 'from-file': the kit cannot build an example of its "
                                             r"required fields \['path'\]"):
        curveplan.testing.sample_fields(FromFile)
