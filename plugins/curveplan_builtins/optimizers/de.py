"""Plugin: differential evolution, scipy.optimize.differential_evolution run at curveplan's budget.

scipy minimizes and curveplan maximizes, so scipy sees the negated fitness. The wrapper pins the settings
that make the run comparable with the other optimizers:

- ``init`` is an explicit (P, k) array drawn uniformly in the bounds from the run's Generator, so the
  population is ``search.population`` (not scipy's ``popsize * k``), and ``rng`` is the same Generator;
- ``vectorized=True`` with ``updating="deferred"``: each generation is one call of P trial vectors, passed by
  scipy in the transposed layout (k, P) and turned back into rows here;
- ``maxiter = search.iterations``, ``tol=0, atol=-1`` (never "converged" on a plateau of equal fitness, where
  scipy's default stops after one generation), ``polish=False`` (no L-BFGS-B evaluations outside the budget);
- every evaluation goes through ``search.evaluate``, so the search counts it, records the best point and
  stops the run when the budget is spent; ``search.end_iteration()`` is called after the initial population
  and from scipy's callback once per generation.

scipy keeps trial vectors inside the bounds (a component outside is redrawn uniformly inside), so the search
never sees a point outside them; it also needs at least 5 members, hence ``min_population``.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

import curveplan
from curveplan import ConfigError, Optimizer, Search
from curveplan.plugin import require_range

Strategy = Literal["best1bin", "rand1bin", "currenttobest1bin", "randtobest1bin", "best2bin", "rand2bin",
                   "best1exp", "rand1exp"]


class DifferentialEvolution(Optimizer):
    """scipy's differential evolution with an explicit initial population and curveplan's budget."""

    name = "de"
    description = "differential evolution (scipy.optimize.differential_evolution, vectorized, deferred updating)"
    min_population = 5

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: the differential weight F in [0, 2): one number, or [min, max] to dither it per generation
        #: (scipy's default [0.5, 1]).
        mutation: float | tuple[float, ...] = (0.5, 1.0)
        #: the crossover probability CR in [0, 1].
        recombination: float = 0.7
        #: how trial vectors are built (scipy's names).
        strategy: Strategy = "best1bin"

        def __post_init__(self) -> None:
            mutation = (self.mutation,) if isinstance(self.mutation, float) else self.mutation
            object.__setattr__(self, "mutation", mutation)
            if len(mutation) not in (1, 2):
                raise ConfigError("mutation", f"expected one value F or two [min, max], got {list(mutation)}")
            for i, value in enumerate(mutation):
                require_range(value, f"mutation[{i}]", 0, 2, high_open=True)
            if len(mutation) == 2 and mutation[0] > mutation[1]:
                raise ConfigError("mutation", f"expected [min, max] with min <= max, got {list(mutation)}")
            require_range(self.recombination, "recombination", 0, 1)

    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        from scipy.optimize import differential_evolution  # here: scipy.optimize costs 0.1 s to import

        opt = self.options
        lower, upper = search.lower, search.upper
        init = search.initial_population(rng)
        generations = 0

        def negated_fitness(x: np.ndarray) -> np.ndarray:
            nonlocal generations
            fitness = search.evaluate(np.atleast_2d(x.T))  # scipy passes (k, S); the search takes (S, k)
            if generations == 0:  # the first call is the initial population
                generations = 1
                search.end_iteration()
            return -fitness

        def callback(intermediate_result: object) -> None:
            search.end_iteration()

        mutation = opt.mutation[0] if len(opt.mutation) == 1 else tuple(opt.mutation)
        # (scipy-stubs type the objective as scalar-valued and the bounds as a Bounds or one pair of arrays;
        # scipy also takes a vectorized objective's (S,) values, with vectorized=True, and a list of pairs)
        bounds = list(zip(lower, upper))
        differential_evolution(
            negated_fitness, bounds, strategy=opt.strategy, maxiter=search.iterations,  # type: ignore[arg-type]
            init=init, tol=0.0, atol=-1.0, mutation=mutation, recombination=opt.recombination, rng=rng,
            callback=callback, polish=False, updating="deferred", vectorized=True)


@curveplan.hookimpl
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    return [DifferentialEvolution]
