"""Optimizer ``es``: a (mu + lambda) evolution strategy with a self-adjusting step and random immigrants."""

from __future__ import annotations

import dataclasses

import numpy as np

from curveplan import ConfigError, Optimizer, Search
from curveplan.plugin import require_range


class EvolutionStrategy(Optimizer):
    """Each iteration, ``search.population`` children: Gaussian steps from the best quarter (the parents),
    a share ``immigrants`` of them drawn afresh; the best of parents and children survive. The step grows
    by 1.5 when a child beats the best so far and shrinks by 0.8 when none does."""

    name = "es"
    description = "(mu + lambda) evolution strategy: Gaussian steps, self-adjusting step size, immigrants"
    min_population = 4  # a quarter of the population are parents: at least one

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: the initial step, as a fraction of each variable's range.
        step: float = 0.2
        #: the share of children drawn uniformly in the box instead.
        immigrants: float = 0.1

        def __post_init__(self) -> None:
            require_range(self.step, "step", 0.0, 1.0, low_open=True)
            if not 0.0 <= self.immigrants < 1.0:
                raise ConfigError("immigrants", f"expected a number in [0, 1), got {self.immigrants!r}")

    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        X = search.initial_population(rng)  # (population, n_var), drawn from rng
        fitness = search.evaluate(X)
        search.end_iteration()
        span, step = search.upper - search.lower, self.options.step
        mu, fresh = search.population // 4, int(self.options.immigrants * search.population)
        for _ in range(search.iterations):
            parents = X[np.argsort(-fitness)[:mu]]
            children = parents[rng.integers(mu, size=search.population)]
            children = np.clip(children + step * span * rng.standard_normal(children.shape), search.lower,
                               search.upper)
            children[:fresh] = search.uniform(rng, fresh)
            found = search.evaluate(children)  # the search stops the run when the budget is spent
            step = min(step * 1.5, 1.0) if found.max() > fitness.max() else step * 0.8
            X, fitness = np.concatenate([X, children]), np.concatenate([fitness, found])
            keep = np.argsort(-fitness, kind="stable")[: search.population]
            X, fitness = X[keep], fitness[keep]
            search.end_iteration()
