"""A batched bidirectional RRT (RRT-Connect) in joint space, and shortcutting: the warm start of manipulator runs.

Kuffner and LaValle's RRT-Connect grows a tree from the start and one from the goal, alternately extending one
towards a random sample and then trying to connect the other to the new node. Here each round draws a batch of
samples and treats them together: one nearest-neighbour query (a matrix product) and one call of the collision
model's continuous segment test for all the batch's edges, so the numpy work is done in large arrays rather
than one edge at a time. Every edge is checked by :meth:`.SphereCollisionModel.segment_free`, which is
conservative (no resolution gaps, unlike a discrete motion check), so the path found is free for the sphere
model everywhere along its segments.

All randomness comes from the Generator passed in.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .sphere_model import SphereCollisionModel

__all__ = ["RrtResult", "rrt_connect", "shortcut", "joint_path_length"]


@dataclass(frozen=True)
class RrtResult:
    """The outcome of :func:`rrt_connect`: ``path`` (K, n) from start to goal (None on failure), the rounds
    run and the nodes in both trees."""

    path: np.ndarray | None
    rounds: int
    nodes: int

    @property
    def success(self) -> bool:
        return self.path is not None


class _Tree:
    """Nodes (N, n) with parent indices, grown in place (capacity doubling)."""

    def __init__(self, root: np.ndarray) -> None:
        self.nodes = np.empty((64, len(root)))
        self.parent = np.empty(64, dtype=int)
        self.nodes[0], self.parent[0], self.size = root, -1, 1

    def add(self, nodes: np.ndarray, parents: np.ndarray) -> np.ndarray:
        while self.size + len(nodes) > len(self.nodes):
            self.nodes = np.concatenate([self.nodes, np.empty_like(self.nodes)])
            self.parent = np.concatenate([self.parent, np.empty_like(self.parent)])
        ids = np.arange(self.size, self.size + len(nodes))
        self.nodes[ids], self.parent[ids] = nodes, parents
        self.size += len(nodes)
        return ids

    def nearest(self, x: np.ndarray) -> np.ndarray:
        """The index of each row of *x*'s nearest node (Euclidean in joint space), by one matrix product."""
        nodes = self.nodes[:self.size]
        d2 = (nodes * nodes).sum(axis=1) - 2.0 * (x @ nodes.T)
        return np.argmin(d2, axis=1)

    def branch(self, index: int) -> np.ndarray:
        """The nodes from the root to node *index*."""
        chain = []
        while index >= 0:
            chain.append(index)
            index = int(self.parent[index])
        return self.nodes[chain[::-1]]


def _steer(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    d = b - a
    length = np.sqrt((d * d).sum(axis=1, keepdims=True))
    return a + d * np.minimum(1.0, step / np.maximum(length, 1e-300))


def rrt_connect(model: SphereCollisionModel, start: np.ndarray, goal: np.ndarray, rng: np.random.Generator, *,
                step: float = 1.0, batch: int = 16, connect_steps: int = 4, max_rounds: int = 2000,
                tau: float = 2e-3, max_depth: int | None = 8, deadline: float | None = None) -> RrtResult:
    """Plan from *start* to *goal* (joint vectors) with a batched RRT-Connect over *model*.

    :param step: the largest joint-space (Euclidean, radians) length of a new edge.
    :param batch: samples drawn per round; :param connect_steps: how many steps the other tree takes
        towards each new node before giving up on it this round.
    :param max_rounds: the budget; the result has ``path=None`` when it runs out.
    :param tau: the segment test's tolerance (metres); :param max_depth: its halvings before an edge not yet
        proven free counts as blocked (:meth:`.SphereCollisionModel.segment_free`).
    :param deadline: a ``time.perf_counter()`` value after which no new round starts (a run that stops on it
        depends on the machine's speed; one that ends within *max_rounds* depends only on the seed).
    """
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    robot = model.robot
    if model.in_collision(np.stack([start, goal])).any():
        return RrtResult(None, 0, 2)
    if model.segment_free(start[None], goal[None], tau, max_depth)[0]:
        return RrtResult(np.stack([start, goal]), 0, 2)
    trees = (_Tree(start), _Tree(goal))
    for round_ in range(1, max_rounds + 1):
        if deadline is not None and time.perf_counter() > deadline:
            return RrtResult(None, round_ - 1, trees[0].size + trees[1].size)
        grow, other = trees[round_ % 2], trees[1 - round_ % 2]
        samples = rng.uniform(robot.lower, robot.upper, (batch, robot.n))
        near = grow.nearest(samples)
        new = _steer(grow.nodes[near], samples, step)
        free = model.segment_free(grow.nodes[near], new, tau, max_depth)
        if not free.any():
            continue
        targets = new[free]
        ids = grow.add(targets, near[free])
        # the other tree walks towards every new node, up to connect_steps steps each
        pending = np.arange(len(targets))
        for _ in range(connect_steps):
            nb = other.nearest(targets[pending])
            reach = _steer(other.nodes[nb], targets[pending], step)
            ok = model.segment_free(other.nodes[nb], reach, tau, max_depth)
            arrived = ok & np.all(reach == targets[pending], axis=1)
            if arrived.any():
                k = int(np.flatnonzero(arrived)[0])
                left = grow.branch(int(ids[pending[k]]))
                right = other.branch(int(nb[k]))[::-1]
                path = np.concatenate([left, right])
                if grow is trees[1]:
                    path = path[::-1]
                return RrtResult(path, round_, trees[0].size + trees[1].size)
            if not ok.any():
                break
            other.add(reach[ok], nb[ok])
            pending = pending[ok]
    return RrtResult(None, max_rounds, trees[0].size + trees[1].size)


def joint_path_length(path: np.ndarray) -> float:
    """The joint-space (Euclidean) length of a polyline (K, n): the metric MotionBenchMaker and VAMP report."""
    d = np.diff(np.asarray(path, dtype=float), axis=0)
    return float(np.sqrt((d * d).sum(axis=1)).sum())


def _points_at(path: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points at arc-length fractions *s* of *path*, and the segment index each lies on."""
    d = np.sqrt((np.diff(path, axis=0) ** 2).sum(axis=1))
    cum = np.r_[0.0, np.cumsum(d)]
    at = s * cum[-1]
    seg = np.clip(np.searchsorted(cum, at, side="right") - 1, 0, len(d) - 1)
    frac = (at - cum[seg]) / np.where(d[seg] > 0, d[seg], 1.0)
    return path[seg] + frac[:, None] * (path[seg + 1] - path[seg]), seg


def shortcut(path: np.ndarray, model: SphereCollisionModel, rng: np.random.Generator, *, rounds: int = 30,
             candidates: int = 32, tested: int = 16, tau: float = 2e-3, max_depth: int | None = 8,
             deadline: float | None = None) -> np.ndarray:
    """Shorten a free polyline (K, n) by straight joint-space shortcuts that *model* passes.

    First greedily from each kept vertex to the furthest vertex it sees (one batched segment test per kept
    vertex), then *rounds* rounds of *candidates* random shortcuts between points anywhere on the path, each
    round testing the *tested* that would save most (one batch) and applying the best free one, then the
    greedy pass again (the vertices the shortcuts made redundant). No random round starts after *deadline* (a
    ``time.perf_counter()`` value). Testing 16 candidates a round rather than 8 shortened the paths of the
    cage problems by 0.8-1.4 rad of 8-21 and of box/0001 and bookshelf_small/0001 with seed 2 by 1.1-1.2 of
    6.1-6.2 for about 0.1 s more (docs/manipulator.md): in narrow scenes the shortcuts that would save most
    are the ones that collide.
    """
    path = _reduce(np.asarray(path, dtype=float), model, tau, max_depth)
    for _ in range(rounds):
        if len(path) < 3 or deadline is not None and time.perf_counter() > deadline:
            break
        s = np.sort(rng.uniform(0.0, 1.0, (candidates, 2)), axis=1)
        a, sa = _points_at(path, s[:, 0])
        b, sb = _points_at(path, s[:, 1])
        useful = sb > sa
        if not useful.any():
            continue
        a, b, sa, sb = a[useful], b[useful], sa[useful], sb[useful]
        # the length of the path between a and b, against the straight segment
        inner = [joint_path_length(np.concatenate([x[None], path[p + 1:q + 1], y[None]]))
                 for x, y, p, q in zip(a, b, sa, sb)]
        gain = np.array(inner) - np.sqrt(((b - a) ** 2).sum(axis=1))
        order = np.argsort(-gain)
        order = order[gain[order] > 1e-9][:tested]
        if not len(order):
            continue
        free = model.segment_free(a[order], b[order], tau, max_depth)
        if not free.any():
            continue
        k = order[int(np.flatnonzero(free)[0])]
        path = np.concatenate([path[:sa[k] + 1], a[k][None], b[k][None], path[sb[k] + 1:]])
    return _reduce(path, model, tau, max_depth)


def _reduce(path: np.ndarray, model: SphereCollisionModel, tau: float, max_depth: int | None) -> np.ndarray:
    """*path* with the vertices a straight segment can skip left out: greedily from each kept vertex to the
    furthest later vertex it sees (one batched segment test per kept vertex)."""
    kept, i = [0], 0
    while i < len(path) - 1:
        later = np.arange(i + 1, len(path))
        free = model.segment_free(np.repeat(path[i][None], len(later), axis=0), path[later], tau, max_depth)
        i = int(later[np.flatnonzero(free).max()]) if free.any() else i + 1
        kept.append(i)
    return path[kept]
