"""Plugin: the paper's binary genetic algorithm (Section IV.A), vectorized over the population.

Each decision variable is a gene of ``bits`` bits; a chromosome is the genes side by side. A gene decodes by
Eqs. 10 and 11: its bits b_0 ... b_(N-1), in the order they stand in the chromosome, weigh 2^i (Eq. 10), and
X = X_min + X_decimal (X_max - X_min) / (2^N - 1) (Eq. 11), so every decoded value lies in the bounds.

One generation, in the manner of Haupt & Haupt's binary GA, which the paper's "selection rate" and "mutation
rate" come from:

1. rank the population by fitness; keep the best ``selection_rate`` share (at least two) as parents;
2. fill the rest of the population with children of pairs of parents drawn with rank weights
   (parent r of K has weight K - r), by single- or two-point crossover, each pair giving two children;
3. flip each bit with probability ``mutation_rate``, except in the ``elitism`` best chromosomes;
4. evaluate only the chromosomes that changed (the others keep their fitness), so every evaluation counted
   is of a new chromosome.

The initial chromosomes are the nearest codes of the search's initial population, so the GA starts where
every other optimizer does.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

import curveplan
from curveplan import ConfigError, Optimizer, Search
from curveplan.plugin import require_range


def decode(bits: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_bits: int) -> np.ndarray:
    """Eqs. 10-11: chromosomes (P, k * n_bits) of 0/1 to decision variables (P, k)."""
    genes = bits.reshape(bits.shape[0], lower.size, n_bits).astype(float)
    decimal = genes @ (2.0 ** np.arange(n_bits))
    return lower + decimal * (upper - lower) / (2.0**n_bits - 1.0)


def encode(X: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_bits: int) -> np.ndarray:
    """The inverse of :func:`decode`: decision variables (P, k) to the chromosomes (P, k * n_bits) of their
    nearest codes."""
    top = 2**n_bits - 1
    span = np.where(upper > lower, upper - lower, 1.0)
    decimal = np.clip(np.rint((X - lower) / span * top), 0, top).astype(np.int64)
    bits = (decimal[..., None] >> np.arange(n_bits)) & 1
    return bits.reshape(X.shape[0], -1).astype(np.uint8)


class GeneticAlgorithm(Optimizer):
    """Binary GA with truncation selection, rank-weighted mating, crossover, bit-flip mutation and elitism."""

    name = "ga"
    description = "the paper's binary genetic algorithm (10-bit genes, Eq. 11 decoding)"
    min_population = 2

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: bits per decision variable (the paper: 10).
        bits: int = 10
        #: share of the population kept as parents each generation (the paper: 0.5).
        selection_rate: float = 0.5
        #: probability that a bit flips (the paper: 0.1).
        mutation_rate: float = 0.1
        #: ``"single"`` or ``"two"``-point crossover.
        crossover: Literal["single", "two"] = "single"
        #: how many of the best chromosomes are never mutated.
        elitism: int = 1

        def __post_init__(self) -> None:
            require_range(self.bits, "bits", 1, 52)
            require_range(self.selection_rate, "selection_rate", 0, 1, low_open=True)
            require_range(self.mutation_rate, "mutation_rate", 0, 1)
            require_range(self.elitism, "elitism", 0)

    @staticmethod
    def check_budget(options: Options, budget: curveplan.Budget) -> None:
        """Called by load_config once the population is known: the elite cannot outnumber it."""
        if options.elitism > budget.population:
            raise ConfigError("elitism", f"expected at most the population ({budget.population}), "
                              f"got {options.elitism}")

    def _optimize(self, search: Search, rng: np.random.Generator) -> None:
        opt = self.options
        P, width = search.population, search.n_var * opt.bits
        keep = min(P, max(2, round(opt.selection_rate * P)))
        # Rank weights K - r as a cumulative distribution, sampled by inverse CDF: Generator.choice(p=...)
        # does exactly this (same draws), but its per-call checks cost more than the rest of a generation.
        cdf = np.cumsum(np.arange(keep, 0, -1, dtype=float))
        cdf /= cdf[-1]
        n_children = P - keep
        n_pairs = -(-n_children // 2)
        column = np.arange(width)
        children_changed = np.zeros(P, dtype=bool)  # the children's rows; the parents' change by mutation only
        children_changed[keep:] = True
        elite = min(opt.elitism, P)

        pop = encode(search.initial_population(rng), search.lower, search.upper, opt.bits)
        fit = search.evaluate(decode(pop, search.lower, search.upper, opt.bits))
        search.end_iteration()
        for _ in range(search.iterations):
            order = np.argsort(-fit, kind="stable")
            pop, fit = pop[order], fit[order]
            mothers, fathers = pop[cdf.searchsorted(rng.random((2, n_pairs)), side="right")]
            if opt.crossover == "single":
                cut = rng.integers(1, width, size=(n_pairs, 1)) if width > 1 else np.ones((n_pairs, 1), int)
                swap = column >= cut
            else:
                cuts = np.sort(rng.integers(0, width + 1, size=(n_pairs, 2)), axis=1)
                swap = (column >= cuts[:, :1]) & (column < cuts[:, 1:])
            children = np.concatenate([np.where(swap, fathers, mothers), np.where(swap, mothers, fathers)])
            pop = np.concatenate([pop[:keep], children[:n_children]])
            flips = rng.random((P, width)) < opt.mutation_rate
            flips[:elite] = False
            pop ^= flips.view(np.uint8)  # bool is one byte, 0 or 1
            changed = children_changed | flips.any(axis=1)
            if changed.any():
                fit[changed] = search.evaluate(decode(pop[changed], search.lower, search.upper, opt.bits))
            search.end_iteration()


@curveplan.hookimpl
def curveplan_register_optimizers() -> list[type[Optimizer]]:
    return [GeneticAlgorithm]
