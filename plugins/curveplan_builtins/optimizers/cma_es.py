"""Plugin: CMA-ES, the reference implementation of the ``cma`` package, run at curveplan's budget.

An ask/tell loop around ``cma.CMAEvolutionStrategy``; curveplan keeps the loop, so the run is comparable with
the other optimizers:

- the initial population is ``search.initial_population(rng)``, evaluated and closed like every optimizer's;
  CMA-ES starts from its best member (``start = "best"``) or its mean (``start = "mean"``);
- the variables are scaled to the unit box ``[0, 1]^k`` inside the wrapper, so one step size ``sigma`` (a
  fraction of each variable's range) fits all of them;
- the box is handled by cma's ``BoundTransform``: cma samples in an unbounded genotype space and maps each
  point into the box by a smooth, bijective-inside, periodic transform, so every asked point lies in the box
  and is evaluated exactly as asked, and ``tell`` learns from the points CMA-ES really sampled. (Clipping would
  evaluate other points than the ones sampled, piling mass on the faces and biasing the covariance update;
  ``BoundPenalty`` would change the fitness the search reports.);
- each iteration asks for the whole population (``popsize = search.population``) and evaluates it in one
  ``search.evaluate`` call; cma minimizes, so it is told the negated fitness;
- every evaluation goes through ``search.evaluate``, which counts it: ``population * (iterations + 1)``
  evaluations, unless the budget says otherwise. cma's own budget criteria (``maxiter``, ``maxfevals``) are
  off; its convergence criteria (``tolx``, ``tolfun``, flat fitness, ...) restart it, up to ``restarts``
  times, from a uniform point of the box with the initial step size; once the restarts are spent they are
  ignored and CMA-ES samples on until the budget ends;
- it draws only from the run's Generator: cma's ``randn`` option is ``rng.standard_normal`` (cma's
  documented hook for the normal deviates) and its ``seed`` is ``nan`` ("do nothing"), so numpy's global state
  is never seeded nor drawn from; its output and files are off (``verbose=-9``, ``verb_log=0``,
  ``verb_disp=0``: no ``outcmaes/`` folder).
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any, Literal

import numpy as np

import curveplan
from curveplan import Optimizer, Search
from curveplan.plugin import require_range


class CMAES(Optimizer):
    """CMA-ES (Hansen's ``cma`` package) in an ask/tell loop at curveplan's budget."""

    name = "cma"
    description = "CMA-ES (the cma package, ask/tell over the whole population, BoundTransform on the box)"
    dependencies = ("cma",)
    #: cma's default population in one dimension; with fewer, mu = P // 2 leaves one parent or none.
    min_population = 4

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: the initial step size, as a fraction of each variable's range, in (0, 1].
        sigma: float = 0.3
        #: where CMA-ES starts: the best member of the initial population or its mean.
        start: Literal["best", "mean"] = "best"
        #: how many times CMA-ES restarts (same population, from a uniform point, initial sigma) when one of
        #: cma's convergence criteria fires; 0: it never restarts and samples on until the budget ends.
        restarts: int = 0

        def __post_init__(self) -> None:
            require_range(self.sigma, "sigma", 0, 1, low_open=True, what="a fraction of the range")
            require_range(self.restarts, "restarts", 0)

    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        import cma  # here: the cma package costs about 0.1 s to import

        opt = self.options
        lower, width = search.lower, search.upper - search.lower
        first = search.initial_population(rng)
        fitness = search.evaluate(first)
        search.end_iteration()
        unit = (first - lower) / width
        x0 = unit[int(np.argmax(fitness))] if opt.start == "best" else unit.mean(axis=0)

        def randn(*shape: int) -> np.ndarray:  # cma calls randn(lam, N)
            return rng.standard_normal(shape)

        options: dict[str, Any] = {
            "bounds": [0.0, 1.0], "BoundaryHandler": cma.BoundTransform, "popsize": search.population,
            "randn": randn, "seed": np.nan, "maxiter": np.inf, "maxfevals": np.inf,
            "verbose": -9, "verb_log": 0, "verb_disp": 0, "verb_time": False,
        }

        def strategy(mean: np.ndarray) -> Any:
            with warnings.catch_warnings():  # e.g. "x0 on the boundary"; nothing a user can act on
                warnings.simplefilter("ignore")
                return cma.CMAEvolutionStrategy(np.clip(mean, 0.0, 1.0), opt.sigma, options)

        es = strategy(x0)
        restarts = opt.restarts
        for _ in range(search.iterations):
            if restarts and es.stop():
                restarts -= 1
                es = strategy(rng.random(search.n_var))
            asked = es.ask()  # a list of P points in the unit box
            fitness = search.evaluate(lower + np.asarray(asked) * width)
            with warnings.catch_warnings():  # flat-fitness notices on a death-penalty plateau
                warnings.simplefilter("ignore")
                es.tell(asked, (-fitness).tolist())
            search.end_iteration()


@curveplan.hookimpl
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    return [CMAES]
