"""Plugin: a GA-GWO hybrid: a grey-wolf pack that breeds its omega wolves when it stalls.

The paper finds GWO better on most scenes and the GA better in the narrow passage, where nearly every route
collides and the death penalty gives a plateau of zero fitness: GWO's leaders are then arbitrary (three wolves
of fitness 0) and the pack contracts onto them as ``a`` falls to 0, while the GA keeps recombining and mutating
across the whole box. The hybrid uses GWO's moves while they pay and the GA's operators when they do not.

One iteration k = 0 ... K-1 of a pack of P (P >= 4), evaluating exactly P new points (so the budget is the same
``P * (K + 1)`` as every optimizer's):

1. every wolf takes the GWO move of Mirjalili et al. (2014): a = 2 - 2k/K, and for each leader l of alpha,
   beta and delta (the three fittest points seen so far), with fresh uniform r1, r2 per wolf, leader and
   variable, A = a (2 r1 - 1), C = 2 r2 and the target X_l - A |C X_l - X|; the wolf goes to the mean of the
   three targets, clipped to the bounds;
2. if the pack is on a *plateau*, meaning every wolf of the last evaluation and every leader have the same
   fitness (the death penalty's zeros before any collision-free route is found), the leaders are arbitrary and
   GWO's moves would only contract the pack onto them; the omega wolves (all but the three fittest of the
   current pack) are then replaced by *random immigrants*, drawn uniformly in the box: the extreme of a
   binary GA's high-bit mutations, which is what lets the paper's GA escape the zero plateau;
3. else, if the pack has *stalled*, its best fitness not having risen for ``patience`` iterations, the omega
   wolves are replaced by GA children instead:

   - parents: the leaders and the pack ranked together, the best ``selection_rate`` share of them (at least
     two) kept, pairs drawn with rank weights (parent r of K has weight K - r), as the paper's GA mates;
   - crossover: per variable, a blend u m + (1 - u) f with u uniform in [-blend, 1 + blend] (BLX-alpha, real
     coded, so a child can also land beyond its parents);
   - mutation: each variable, with probability ``mutation_rate``, takes a Gaussian step whose scale is
     log-uniform between 1/1000 of its range and its whole range: small steps as a binary GA's low-bit flips
     make, and the large jumps of its high-bit flips;

   then clipped to the bounds. After a GA step the stall count restarts, so GWO gets ``patience`` iterations
   to exploit what the children found.
4. the new pack is evaluated as one population and ranked with the current leaders (ties keep the older
   leader) to give the next alpha, beta and delta.

With ``patience = 0`` the omega wolves are bred every iteration (a GA whose elite follows GWO); a large
``patience`` leaves only the plateau rule. Measured over 30 seeds at the paper's budget on the narrow
passage (paper/combination-2, docs/extensions-study.md): 100% success and a median fitness of 0.0596, level
with scipy's differential evolution, where GWO alone succeeds in 73% of the seeds.

The GWO move and the leader ranking are the built-in ``gwo``'s own (:func:`leader_moves`, :func:`rank_leaders`);
the GA operators are real-coded, unlike the paper's binary GA (plugins/optimizers/ga.py), because the hybrid
moves wolves in continuous space.
"""

from __future__ import annotations

import dataclasses

import numpy as np

import curveplan
from curveplan import Optimizer, Search
from curveplan.plugin import require_range
from curveplan_builtins.optimizers.gwo import leader_moves, rank_leaders


def breed(parents: np.ndarray, count: int, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator, *,
          mutation_rate: float, blend: float) -> np.ndarray:
    """*count* real-coded GA children of *parents* (K, k), best first: rank-weighted pairs, BLX blend and
    log-scale Gaussian mutation, clipped to the bounds."""
    K = parents.shape[0]
    weights = np.arange(K, 0, -1, dtype=float)
    pairs = rng.choice(K, size=(2, count), p=weights / weights.sum())
    u = rng.uniform(-blend, 1.0 + blend, size=(count, parents.shape[1]))
    children = u * parents[pairs[0]] + (1.0 - u) * parents[pairs[1]]
    mutate = rng.random(children.shape) < mutation_rate
    step = rng.normal(size=children.shape) * (upper - lower) * 10.0 ** (-3.0 * rng.random(children.shape))
    return np.clip(np.where(mutate, children + step, children), lower, upper)


class Hybrid(Optimizer):
    """GWO pack whose omega wolves are replaced by GA children while the pack is stuck."""

    name = "hybrid"
    description = "GA-GWO hybrid: GWO moves; random immigrants on a zero plateau, GA breeding on a stall"
    min_population = 4

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: iterations without a rise of the best fitness before the omegas are bred (0: every iteration).
        patience: int = 2
        #: share of leaders + pack kept as GA parents.
        selection_rate: float = 0.5
        #: probability that a child's variable takes a mutation step (scale log-uniform in [1e-3, 1] x range).
        mutation_rate: float = 0.1
        #: BLX-alpha extension of the blend crossover: u is uniform in [-blend, 1 + blend].
        blend: float = 0.25

        def __post_init__(self) -> None:
            require_range(self.patience, "patience", 0)
            require_range(self.selection_rate, "selection_rate", 0, 1, low_open=True)
            require_range(self.mutation_rate, "mutation_rate", 0, 1)
            require_range(self.blend, "blend", 0)

    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        opt = self.options
        lower, upper = search.lower, search.upper
        K = search.iterations
        X = search.initial_population(rng)
        fit = search.evaluate(X)
        leaders, scores = rank_leaders(np.empty((0, search.n_var)), np.empty(0), X, fit)
        search.end_iteration()
        stalled = 0
        for k in range(K):
            moved = np.clip(leader_moves(X, leaders, 2.0 - k * (2.0 / K), rng), lower, upper)
            omegas = np.argsort(-fit, kind="stable")[3:]
            if np.all(fit == fit[0]) and np.all(scores == fit[0]):
                # a plateau: the leaders are arbitrary, so GWO would only contract; immigrants explore
                moved[omegas] = search.uniform(rng, omegas.size)
            elif stalled >= opt.patience:
                pool, pool_fit = np.concatenate([leaders, X]), np.concatenate([scores, fit])
                keep = min(len(pool), max(2, round(opt.selection_rate * len(pool))))
                parents = pool[np.argsort(-pool_fit, kind="stable")[:keep]]
                moved[omegas] = breed(parents, omegas.size, lower, upper, rng, mutation_rate=opt.mutation_rate,
                                      blend=opt.blend)
                stalled = 0
            X = moved
            fit = search.evaluate(X)
            best_before = scores[0]
            leaders, scores = rank_leaders(leaders, scores, X, fit)
            stalled = 0 if scores[0] > best_before else stalled + 1
            search.end_iteration()


@curveplan.hookimpl
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    return [Hybrid]
