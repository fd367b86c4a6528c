"""The OMPL baseline (curveplan_builtins.optimizers.ompl_planner): OMPL's planners in the problem's free space,
their paths recorded as polyline routes and verified by the same independent test as every curve.

The tests that plan are skipped when the optional dependency ompl is not installed; the polyline conversion
and the missing-dependency error are tested without it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import curveplan
from curveplan import ConfigError, InapplicableError, Search
from curveplan_builtins.optimizers import ompl_planner
from curveplan_builtins.optimizers.ompl_planner import OmplPlanner, plan, polyline_variables

try:
    import ompl.geometric  # noqa: F401

    HAVE_OMPL = True
except ImportError:
    HAVE_OMPL = False

needs_ompl = pytest.mark.skipif(not HAVE_OMPL, reason="the optional dependency ompl is not installed")

#: The polyline family: a degree-1 B-spline whose 29 free control points are the inner vertices; 600 sample
#: steps are a multiple of its 30 spans, as the continuous test needs.
POLYLINE = {"family": "bspline", "degree": 1, "control_points": 29, "samples": 601}

#: A wall 0.1 thick between start and goal, with a gap at the top: a straight edge through it misses every
#: state OMPL's discrete check tests at a coarse resolution.
WALL = {"name": "test/thin-wall", "bounds": [0.0, 10.0, 0.0, 10.0], "start": [1.0, 5.0], "goal": [9.0, 5.0],
        "obstacles": [{"kind": "rectangle", "x": [4.95, 5.05], "y": [0.0, 9.0]}]}


def _plugins() -> Any:
    """The registries with the ompl optimizer (a built-in)."""
    return curveplan.get_plugin_manager(autoload=False)


def _problem(scenario: Any = "demo/five-obstacles", path: dict[str, Any] | None = None) -> curveplan.RouteProblem:
    table = {"name": scenario} if isinstance(scenario, str) else scenario
    return curveplan.build_problem({"scenario": table, "path": path or POLYLINE, "optimizer": {"name": "gwo"}})


def _options(**kw: Any) -> Any:
    """Options for RRTConnect, which stops at its first path: a generous time limit costs nothing and keeps a
    loaded machine from making the seed's path a timeout."""
    return OmplPlanner.Options(**{"planner": "RRTConnect", "time_limit": 10.0, **kw})


def _searched(problem: curveplan.RouteProblem, options: Any, seed: int = 0) -> curveplan.OptimizeResult:
    """The optimizer run on *problem* through a Search that carries the problem (what the runner is to pass)."""
    search = Search(problem.objective, problem.lower, problem.upper, curveplan.Budget(1, 0))
    search.problem = problem  # type: ignore[attr-defined]
    return OmplPlanner(options).optimize(search, np.random.default_rng(seed))


def _exact_length(points: np.ndarray) -> float:
    return float(np.sqrt((np.diff(points, axis=0) ** 2).sum(axis=1)).sum())


# --- the polyline's decision variables (no OMPL needed) -----------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.5, 9.5), st.floats(0.5, 9.5)), min_size=0, max_size=12),
       st.integers(12, 40))
def test_polyline_variables_insert_vertices_on_the_segments_only(inner: list[tuple[float, float]], m: int) -> None:
    problem = _problem("demo/five-obstacles", {**POLYLINE, "control_points": m, "samples": 1 + (m + 1) * 4})
    scenario = problem.scenario
    line = np.array([scenario.start, *inner, scenario.goal])
    x = polyline_variables(problem.family, line)
    control = problem.family.control_points(x)[0]
    assert control.shape == (m + 2, 2)
    path = shapely.LineString(line)
    # every new vertex lies on the path (shapely's distance), every old one is kept, in order: the curve is the path
    assert shapely.distance(shapely.points(control), path).max() < 1e-9
    at = 0
    for v in line[1:-1]:  # in order, each at a later control point than the one before
        later = [i for i in np.flatnonzero((np.abs(control - v) < 1e-12).all(axis=1)) if i > at]
        assert later, f"vertex {v} of the path is not a control point"
        at = later[0]
    assert _exact_length(control) == pytest.approx(path.length, rel=1e-12)
    # the family's curve at its knots (t = i / (m + 1)) is the control polygon
    knots = problem.family.points(x, np.linspace(0.0, 1.0, m + 2))[0]
    np.testing.assert_allclose(knots, control, atol=1e-12)


def test_vertices_go_on_the_segments_inside_the_control_box_only() -> None:
    problem = _problem("paper/triangle")  # its start (5.6, -0.5) lies below the control box (y >= 0)
    line = np.array([problem.scenario.start, [8.0, 0.5], [8.0, 3.0], problem.scenario.goal])
    x = polyline_variables(problem.family, line)
    assert (x >= problem.lower).all() and (x <= problem.upper).all()
    control = problem.family.control_points(x)[0]
    assert shapely.distance(shapely.points(control), shapely.LineString(line)).max() < 1e-9
    assert _exact_length(control) == pytest.approx(shapely.LineString(line).length, rel=1e-12)
    with pytest.raises(InapplicableError, match="outside the control-point box"):
        polyline_variables(problem.family, np.array([problem.scenario.start, [8.0, -0.5], problem.scenario.goal]))


def test_a_path_longer_than_the_family_holds_is_a_config_error() -> None:
    problem = _problem()
    line = np.linspace(problem.scenario.start, problem.scenario.goal, 33)  # 31 inner vertices > 29
    with pytest.raises(ConfigError, match=r"^path\.control_points: .*31 inner vertices.*holds 29"):
        polyline_variables(problem.family, line)


def test_only_the_polyline_family_takes_the_paths() -> None:
    problem = _problem(path={"family": "bspline", "control_points": 4})  # cubic
    with pytest.raises(InapplicableError, match="degree = 1"):
        polyline_variables(problem.family, np.array([problem.scenario.start, problem.scenario.goal]))


def test_without_ompl_the_optimizer_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ompl.base", None)  # `import ompl.base` raises ImportError
    ompl_planner.planner_names.cache_clear()
    try:
        with pytest.raises(ConfigError, match=r"pip install curveplan\[ompl\]"):
            OmplPlanner.Options()
    finally:
        ompl_planner.planner_names.cache_clear()


# --- planning -----------------------------------------------------------------------------------------------

@needs_ompl
def test_unknown_planner_is_a_one_line_error_listing_the_planners() -> None:
    config = {"scenario": {"name": "demo/five-obstacles"}, "path": POLYLINE,
              "optimizer": {"name": "ompl", "planner": "RRTconect"}}
    with pytest.raises(ConfigError) as err:
        curveplan.load_config(config, plugins=_plugins())
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("<dict>: optimizer.planner: unknown OMPL planner 'RRTconect'")
    assert all(name in message for name in ("RRTConnect", "RRTstar", "BITstar", "PRMstar"))


@needs_ompl
def test_range_is_refused_for_a_planner_without_one() -> None:
    with pytest.raises(ConfigError, match="^range: OMPL's BITstar has no range"):
        _options(planner="BITstar", range=1.0)


@needs_ompl
@pytest.mark.parametrize("planner", ["RRTConnect", "BITstar"])
def test_a_planner_finds_a_verified_route_with_the_segment_test(planner: str) -> None:
    problem = _problem()
    anytime = {"time_limit": 2.0} if planner == "BITstar" else {}  # BIT* plans for all of its time
    options = _options(planner=planner, motion_check="curveplan", **anytime)
    result = _searched(problem, options, seed=1)
    assert result.success and result.nfev == 1 and len(result.history) == 1
    ev = problem.assess(result.x)
    assert bool(ev.verified[0]) and ev.clearance[0] > problem.clearance
    assert ev.ratio()[0] >= 1.0
    if planner != "RRTConnect":
        return  # an anytime planner's path depends on how far it gets in the time: not planned again
    # the route is the planner's polyline (the same seed plans the same path again: see below)
    found = plan(problem, options, int(np.random.default_rng(1).integers(1, 2**32)))
    assert found.polyline is not None
    control = problem.family.control_points(result.x)[0]
    assert shapely.distance(shapely.points(control), shapely.LineString(found.polyline)).max() < 1e-9
    assert _exact_length(control) == pytest.approx(found.length, rel=1e-12)


@needs_ompl
def test_a_path_through_a_wall_between_checked_states_is_reported_unverified() -> None:
    problem = _problem(WALL)
    coarse = _options(simplify="max", resolution=0.5)
    clipped = problem.assess(_searched(problem, coarse, seed=1).x)
    assert not clipped.feasible[0] and not clipped.verified[0] and clipped.clearance[0] == 0.0
    assert shapely.LineString(problem.family.control_points(_searched(problem, coarse, seed=1).x)[0]).intersects(
        shapely.box(4.95, 0.0, 5.05, 9.0))  # shapely agrees: the route crosses the wall
    checked = problem.assess(_searched(problem, _options(simplify="max", resolution=0.5, motion_check="curveplan"),
                                       seed=1).x)
    assert checked.feasible[0] and checked.verified[0]


@needs_ompl
def test_simplified_paths_that_clip_a_corner_at_ompls_default_resolution_are_reported_unverified() -> None:
    problem = _problem("paper/rectangle")
    rectangle = shapely.box(3.5, 3.0, 6.5, 6.0)
    corners = shapely.points([[3.5, 3.0], [6.5, 3.0], [6.5, 6.0], [3.5, 6.0]])
    clipped = 0
    for seed in range(1, 7):
        found = plan(problem, _options(simplify="max"), seed)  # OMPL's discrete motion check, resolution 0.01
        ev = problem.assess(polyline_variables(problem.family, found.polyline))
        inside = shapely.intersection(shapely.LineString(found.polyline), rectangle)
        # shapely's verdict and curveplan's agree on every path; a clipped one cuts off a corner
        assert bool(ev.verified[0]) == bool(ev.feasible[0]) == (inside.length == 0.0)
        if inside.length > 0.0:
            clipped += 1
            assert shapely.hausdorff_distance(inside, corners).min() < 0.1  # every point of it near one corner
    assert clipped >= 1


@needs_ompl
def test_the_shapely_validity_tests_plan_verified_routes_around_the_wall() -> None:
    problem = _problem(WALL)
    options = _options(simplify="max", resolution=0.5, motion_check="curveplan", validity="shapely")
    for seed in (1, 2):
        ev = problem.assess(_searched(problem, options, seed=seed).x)
        assert ev.feasible[0] and ev.verified[0] and ev.clearance[0] > 0.0


@needs_ompl
def test_a_start_outside_the_control_box_is_planned_from() -> None:
    problem = _problem("paper/triangle")
    result = _searched(problem, _options(motion_check="curveplan", validity="shapely"), seed=2)
    assert result.success and bool(problem.assess(result.x).verified[0])


@needs_ompl
def test_no_solution_in_time_is_no_route() -> None:
    closed = {**WALL, "obstacles": [{"kind": "rectangle", "x": [4.9, 5.1], "y": [0.0, 10.0]}]}
    result = _searched(_problem(closed), _options(time_limit=0.05))
    assert result.x is None and not result.success and result.nfev == 0


@needs_ompl
def test_the_same_seed_repeats_the_path_in_the_process_and_in_a_fresh_one() -> None:
    problem = _problem()
    options = _options(simplify="max")
    here = [plan(problem, options, seed).polyline for seed in (5, 6, 5)]
    assert np.array_equal(here[0], here[2]) and not np.array_equal(here[0], here[1])
    script = textwrap.dedent("""
        import json, curveplan
        from curveplan_builtins.optimizers.ompl_planner import OmplPlanner, plan
        problem = curveplan.build_problem({"scenario": {"name": "demo/five-obstacles"}, "optimizer": {"name": "gwo"},
                                           "path": {"family": "bspline", "degree": 1, "control_points": 29,
                                                    "samples": 601}})
        print(json.dumps(plan(problem, OmplPlanner.Options(planner="RRTConnect", simplify="max"), 5).polyline.tolist()))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    np.testing.assert_array_equal(np.array(json.loads(out)), here[0])


@needs_ompl
def test_a_search_without_the_problem_is_refused() -> None:
    search = Search(lambda X: (np.zeros(len(X)), np.zeros(len(X), bool)), np.zeros(4), np.ones(4),
                    curveplan.Budget(1, 0))
    with pytest.raises(InapplicableError, match="needs the problem"):
        OmplPlanner(_options()).optimize(search, np.random.default_rng(0))


@needs_ompl
def test_a_config_runs_the_planner_and_verifies_its_route() -> None:
    config = curveplan.load_config({"scenario": {"name": "demo/five-obstacles"}, "path": POLYLINE,
                                    "optimizer": {"name": "ompl", "planner": "RRTConnect", "time_limit": 10.0,
                                                  "motion_check": "curveplan", "seed": 3}}, plugins=_plugins())
    run = curveplan.run(config).runs[0]
    assert run.evaluation is not None and bool(run.evaluation.verified[0])
    assert run.to_dict()["evaluations"] == 1
