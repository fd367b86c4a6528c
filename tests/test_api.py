"""The Python API refuses what a caller gets wrong with a CurveplanError naming it, as the CLI does, and
accepts what the natural reading allows (a registered scenario's name where a scenario is asked for)."""

from __future__ import annotations

import numpy as np
import pytest

import curveplan

FIVE = {"scenario": {"name": "demo/five-obstacles"}, "optimizer": {"name": "ga", "iterations": 2}}


@pytest.mark.parametrize("params, message", [
    ([], "expected 4 numbers"),
    ([1.0, None, 2.0, 3.0], "expected finite numbers"),
    ([[1.0, 2.0], [3.0]], "expected 4 numbers"),
    ([1.0, 2.0, 3.0], "expected 4 numbers"),
    ([1.0, 2.0, 3.0, np.inf], "expected finite numbers"),
    ("1,2,3,4", "expected 4 numbers"),
])
def test_evaluate_refuses_what_is_not_a_route(params, message) -> None:
    with pytest.raises(curveplan.ConfigError, match=f"params: {message}"):
        curveplan.evaluate(FIVE, params)


def test_evaluate_takes_one_route_or_rows_of_them() -> None:
    one = curveplan.evaluate(FIVE, [3.0, 4.0, 6.0, 6.0])
    rows = curveplan.evaluate(FIVE, np.array([[3.0, 4.0, 6.0, 6.0], [2.0, 8.0, 8.0, 2.0]]))
    assert one.length.shape == (1,) and rows.length.shape == (2,)
    assert rows.length[0] == pytest.approx(one.length[0], rel=1e-12)


def test_shortest_path_takes_a_registered_scenarios_name() -> None:
    plugins = curveplan.get_plugin_manager(autoload=False)
    scenario = curveplan.load_config({"scenario": {"name": "demo/slalom"}, "optimizer": {"name": "ga"}},
                                     plugins=plugins).scenario
    assert curveplan.shortest_path("demo/slalom").length == curveplan.shortest_path(scenario).length
    with pytest.raises(curveplan.ConfigError, match="unknown scenario 'demo/slalon'; did you mean 'demo/slalom'"):
        curveplan.shortest_path("demo/slalon")
    with pytest.raises(curveplan.CurveplanError, match="expected a Scenario or a registered scenario's name"):
        curveplan.shortest_path(3)  # type: ignore[arg-type]
    with pytest.raises(curveplan.ConfigError, match="clearance: expected a number >= 0"):
        curveplan.shortest_path(scenario, -1.0)


def test_a_start_within_the_clearance_of_an_obstacle_is_refused_naming_the_key() -> None:
    config = {"scenario": {"bounds": [0, 10, 0, 10], "start": [1, 1], "goal": [9, 9],
                           "obstacles": [{"kind": "circle", "center": [2, 1], "radius": 0.9}]},
              "objective": {"clearance": 0.2}, "optimizer": {"name": "ga", "iterations": 2}}
    with pytest.raises(curveplan.ConfigError, match=r"scenario.start: the start \[1.0, 1.0\] lies within the "
                                                    r"clearance 0.2 \(objective.clearance\) of obstacle "
                                                    r"scenario.obstacles\[0\] \(circle\)"):
        curveplan.run(config)
    config["objective"]["clearance"] = 0.05  # 0.1 away: fine
    assert curveplan.run(config).runs[0].result.nfev > 0


@pytest.mark.parametrize("width", [1e-300, 1e-12])
def test_bounds_too_narrow_to_compute_in_are_refused(width) -> None:
    config = {"scenario": {"bounds": [0, width, 0, 1], "start": [0, 0.1], "goal": [width, 0.9]},
              "optimizer": {"name": "ga", "iterations": 2}}
    with pytest.raises(curveplan.ConfigError, match="scenario.bounds: the box is .* wide in x, too narrow"):
        curveplan.load_config(config)


def test_evaluate_says_when_the_bounds_are_why_a_route_is_infeasible() -> None:
    config = {"scenario": {"bounds": [0, 10, 0, 10], "control_bounds": [-10, 20, -10, 20], "start": [1, 5],
                           "goal": [9, 5], "obstacles": [{"kind": "circle", "center": [5, 9], "radius": 0.5}]},
              "optimizer": {"name": "ga", "iterations": 2}}
    row = curveplan.evaluate(config, [[4.0, -8.0, 6.0, -8.0], [4.0, 3.0, 6.0, 3.0]])
    dips, stays = row.row(0), row.row(1)
    assert dips["feasible"] is False and dips["per_obstacle"] == [1] and dips["in_bounds"] is False
    assert stays["feasible"] is True and stays["in_bounds"] is True
    assert "within_curvature" not in dips  # no curvature limit configured
    config["objective"] = {"max_curvature": 1e-6}
    assert curveplan.evaluate(config, [4.0, 3.0, 6.0, 3.0]).row(0)["within_curvature"] is False
