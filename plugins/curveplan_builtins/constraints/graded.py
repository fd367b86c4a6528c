"""Plugin: graded constraint handling, Deb's feasibility rules as one fitness value.

Deb (2000) compares two routes so: a feasible one beats an infeasible one; of two feasible ones the shorter
wins; of two infeasible ones the one that violates less wins. This handler maps that order onto numbers:

- a feasible route (no violated sample) has fitness 1 / L, exactly the paper's F_total, so reported fitnesses
  stay comparable with the paper and with ``death``; it is > 0 for every finite length L > 0;
- an infeasible route has fitness -(s + w o), where s in (0, 1] is the share of its samples that violate at
  least one constraint, o in (0, 1] the share of the constraints (obstacles, then e.g. the curvature limit)
  that it violates anywhere, and w = ``constraint_weight`` >= 0. Since at least one sample violates, s >= 1/n,
  so the fitness lies in [-(1 + w), -1/n]: negative, below every feasible route whatever the lengths.

Where ``death`` gives every colliding route 0, this fitness rises as a route leaves obstacles behind (fewer
samples inside, then fewer obstacles touched), so a population in a narrow passage has a slope to climb
instead of a plateau. The route's length does not enter the infeasible branch (as in Deb's rules).
"""

from __future__ import annotations

import dataclasses

import numpy as np

import curveplan
from curveplan import ConstraintHandler
from curveplan.plugin import require_range


class Graded(ConstraintHandler):
    """1/L for feasible routes; minus the violation (share of samples, share of constraints) for the others."""

    name = "graded"
    description = ("Deb's feasibility rules: 1/length if free, else -(share of violating samples + w x share of "
                   "violated constraints)")

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: weight w of the share of violated constraints against the share of violating samples.
        constraint_weight: float = 1.0

        def __post_init__(self) -> None:
            require_range(self.constraint_weight, "constraint_weight", 0)

    def _fitness(self, length: np.ndarray, violated: np.ndarray) -> np.ndarray:
        sample_share = violated.any(axis=1).mean(axis=1)
        constraint_share = violated.any(axis=2).mean(axis=1) if violated.shape[1] else np.zeros(len(length))
        feasible = sample_share == 0.0
        with np.errstate(divide="ignore"):
            free = 1.0 / np.asarray(length, dtype=float)
        return np.where(feasible, free, -(sample_share + self.options.constraint_weight * constraint_share))


@curveplan.hookimpl
def curveplan_register_constraints() -> list[type[ConstraintHandler]]:
    return [Graded]
