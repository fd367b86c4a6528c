"""The run's search again after a rejected verification (CollisionModel.refine_rejected): a fake model whose
verification rejects every route until it has been refined, on a cheap 2-D scene."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import curveplan
from curveplan.run import REFINE_ROUNDS, problem_for, run_one

CONFIG = {"scenario": {"name": "demo/five-obstacles"}, "path": {"family": "bezier", "samples": 200},
          "checker": {"backend": "analytic"},
          "optimizer": {"name": "ga", "population": 20, "iterations": 10, "seed": 1}}


class _Fake:
    """Replaces a model's verification and refinement: rejects every route while ``refined`` < *needed*;
    each refinement raises ``refined`` by one and returns an undo that lowers it (None once *limit* are
    active)."""

    def __init__(self, model: curveplan.CollisionModel, needed: int, limit: int = 99) -> None:
        self.verify = model.verify_polylines
        self.needed, self.limit = needed, limit
        self.refined = 0
        self.calls: list[np.ndarray] = []

    def verify_polylines(self, polylines: np.ndarray, tolerance: float, clearance: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        verified, gaps = self.verify(polylines, tolerance, clearance)
        return verified & (self.refined >= self.needed), gaps

    def refine_rejected(self, polyline: np.ndarray):
        self.calls.append(polyline)
        if self.refined >= self.limit:
            return None
        self.refined += 1

        def undo() -> None:
            self.refined -= 1
        return undo


@pytest.fixture
def config() -> curveplan.Config:
    return curveplan.load_config(CONFIG)


def _fake(monkeypatch, config: curveplan.Config, needed: int, limit: int = 99) -> _Fake:
    model = problem_for(config).model
    fake = _Fake(model, needed, limit)
    monkeypatch.setattr(model, "verify_polylines", fake.verify_polylines)
    monkeypatch.setattr(model, "refine_rejected", fake.refine_rejected)
    return fake


def test_a_rejected_route_is_searched_again_after_a_refinement_and_the_refinement_undone(monkeypatch, config):
    plain = run_one(config)
    assert plain.evaluation is not None and plain.evaluation.verified[0]  # the scene's route, verified as is
    fake = _fake(monkeypatch, config, needed=1)
    again = run_one(config)
    assert len(fake.calls) == 1 and fake.refined == 0  # refined once, undone after the run
    # the polyline given is the rejected route's: it starts and ends where the scene does
    np.testing.assert_allclose(fake.calls[0][[0, -1]], [config.scenario.start, config.scenario.goal])
    assert again.evaluation is not None and again.evaluation.verified[0] and again.verified_x is None
    res, iterations = again.result, config.optimizers[0].budget.iterations
    assert res.nit == 2 * iterations + 1 and res.nfev > plain.result.nfev  # two searches, counted as one
    assert res.nfev == again.evaluation_history[-1][0]
    assert len(res.history) == res.nit + 1 == len(again.length_history)
    # the search again starts from the rejected route: it is never worse than the first search's best
    assert res.fun >= plain.result.fun
    parts = again.setup_seconds + again.search_seconds + again.polish_seconds + again.verify_seconds
    assert parts == pytest.approx(again.seconds)
    # the next seed's run starts from the problem as built: it is rejected and refined again
    run_one(config, dataclasses.replace(config.optimizers[0], seed=2))
    assert len(fake.calls) == 2 and fake.refined == 0


def test_refinements_are_bounded_and_a_model_that_refines_nothing_is_not_searched_again(monkeypatch, config):
    fake = _fake(monkeypatch, config, needed=REFINE_ROUNDS + 1)  # never verified within the rounds
    out = run_one(config)
    iterations = config.optimizers[0].budget.iterations
    assert len(fake.calls) == REFINE_ROUNDS and fake.refined == 0
    assert out.result.nit == (REFINE_ROUNDS + 1) * iterations + REFINE_ROUNDS
    assert out.evaluation is not None and not out.evaluation.verified[0] and out.evaluation.feasible[0]

    fake.calls.clear()
    fake.limit = 0  # the model finds nothing to refine: one search only
    out = run_one(config)
    assert len(fake.calls) == 1 and out.result.nit == iterations


def test_the_default_model_refines_nothing(config) -> None:
    model = problem_for(config).model
    assert type(model).refine_rejected is curveplan.CollisionModel.refine_rejected
    assert model.refine_rejected(np.zeros((2, 2))) is None
