"""The acme plugin keeps curveplan's contracts, and its contributions work together in a run."""

from __future__ import annotations

import pathlib

import acme_curveplan.plugin
import pytest
from acme_curveplan.capsule import Capsule
from acme_curveplan.ellipse import Ellipse

import curveplan
from curveplan.testing import check_checker, check_obstacle_kind

CONFIG = pathlib.Path(__file__).resolve().parent.parent / "acme.toml"


@pytest.mark.curveplan_plugin(acme_curveplan.plugin)
def test_contract(curveplan_contract):
    """One test per contribution, through curveplan's pytest plugin (contract_cases)."""
    curveplan_contract.check()


@pytest.mark.parametrize("angle", [0.0, 30.0, 90.0, 135.0])
def test_ellipse_at_any_angle(angle):
    check_obstacle_kind(Ellipse, center=[1.0, -2.0], axes=[3.0, 0.5], angle=angle)


def test_conic_on_the_acme_scenario():
    plugins = curveplan.get_plugin_manager(autoload=False, extra=[acme_curveplan.plugin])
    scenario = curveplan.Scenario.from_table(acme_curveplan.plugin.ELLIPSES.table, plugins.obstacle_kinds)
    check_checker(acme_curveplan.plugin.Conic, scenario)


def test_the_example_config_finds_a_verified_route():
    plugins = curveplan.get_plugin_manager(autoload=False, extra=[acme_curveplan.plugin])
    report = curveplan.run(curveplan.load_config(CONFIG, plugins=plugins))
    es = report.runs[0]
    assert es.optimizer == "es" and es.result.success
    assert es.evaluation.verified[0] and es.evaluation.clearance[0] > 0
    straight = 9.0
    assert straight < 1 / es.result.fun < 1.5 * straight


@pytest.mark.parametrize("ends", [([5.0, 0.0, 0.0], [5.0, 10.0, 6.0]), ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])])
def test_capsule_slanted_or_a_ball(ends):
    check_obstacle_kind(Capsule, a=ends[0], b=ends[1], radius=0.7)


def test_the_analytic_checker_plans_past_the_capsule():
    plugins = curveplan.get_plugin_manager(autoload=False, extra=[acme_curveplan.plugin])
    config = {"scenario": {"name": "acme/pipes"}, "path": {"family": "bezier", "samples": 200},
              "checker": {"backend": "analytic"},
              "optimizer": {"name": "gwo", "population": 20, "iterations": 25, "seed": 1}}
    gwo = curveplan.run(curveplan.load_config(config, plugins=plugins)).runs[0]
    assert gwo.result.success and gwo.evaluation.verified[0]
    assert 9.0 < 1 / gwo.result.fun < 1.5 * 9.0
