"""Which segments from a node are blocked for certain, by direction: a cheap filter of a visibility graph's
candidate pairs before the segment tests (:mod:`curveplan.visibility`).

Round each node the directions are cut in :data:`SECTORS` equal sectors (sector s from angle 2 pi s / S);
:meth:`Occlusion.lengths` gives, for each node and sector, a length beyond which every segment from the node
in that sector is blocked for certain or leaves the bounds. A *shield* seen from the node within an angle
(lo, hi) at distance at most D blocks every segment in that angle longer than D: the segment enters the
shield before D, and its far end (a node) is outside it. The shields are the discs of the sure block (the
cone of half-angle asin(r / d), D = d) and the convex components of few vertices (the span of their
vertices, narrowed for the hair the exact test shrinks them by; D the farthest vertex). A sub-sector (a
sector cut in :data:`SUBSECTORS`) that one shield's angle covers whole is blocked beyond the nearest such
D, and a sector beyond the largest of its sub-sectors'. Only each node's :data:`NEAREST` nearest shields of
each sort (scipy.spatial.cKDTree) are looked at, and the lengths are computed for a node when first asked.

Among thousands of obstacles most candidate pairs are long segments through the field, which the sure
block then samples one by one (among 10,000 pentagons, 4.4 million segments of one graph: 9.6 s of its
11 s); a pair is dropped here with one angle and two look-ups.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["Occlusion", "Shields", "sector", "SECTORS", "SUBSECTORS", "NEAREST"]

#: The sectors round each node.
SECTORS = 32

#: The sub-sectors of a sector: a shield blocks a sub-sector that its angle covers whole.
SUBSECTORS = 8

#: How many of a node's nearest shields of each sort are looked at.
NEAREST = 48

#: The most vertices of a convex component taken as a shield.
SHIELD_VERTICES = 32


def sector(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The sector of each direction (dx, dy), 0 ... :data:`SECTORS` - 1."""
    return np.floor(np.arctan2(dy, dx) * (SECTORS / (2.0 * math.pi))).astype(np.int64) % SECTORS


class Shields:
    """Discs (*centres*, *radius*) or convex polygons (*centres* a point inside each, *vertices* (P, V, 2),
    repeats allowed, *radius* None) that block segments; *hair* the exact test's shrink."""

    def __init__(self, centres: np.ndarray, vertices: np.ndarray, radius: np.ndarray | None, hair: float) -> None:
        from scipy.spatial import cKDTree

        self.centres, self.vertices, self.radius, self.hair = centres, vertices, radius, hair
        self.k = min(NEAREST, len(centres))
        self.tree = cKDTree(centres)
        self.cost = self.k * (1 if radius is not None else vertices.shape[1])

    def spans(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The angles lo, hi and distances D (each (R, k)) of the k nearest shields seen from each point (R,
        2); D inf for one that blocks nothing seen from it (the point on it or in it)."""
        k = self.k
        found = self.tree.query(points, k=k)
        near = np.reshape(found[1], (len(points), k))
        toward = np.arctan2(self.centres[near, 1] - points[:, None, 1], self.centres[near, 0] - points[:, None, 0])
        if self.radius is not None:
            dist = np.reshape(found[0], (len(points), k))
            radius = self.radius[near]
            blocks = dist > radius
            cone = np.where(blocks, np.arcsin(np.clip(radius / np.where(blocks, dist, 1.0), 0.0, 1.0)) - 1e-9, 0.0)
            return toward - cone, toward + cone, np.where(blocks & (cone > 0.0), dist, np.inf)
        rel = self.vertices[near] - points[:, None, None, :]  # (R, k, V, 2)
        spread = (np.arctan2(rel[..., 1], rel[..., 0]) - toward[..., None] + math.pi) % (2.0 * math.pi) - math.pi
        far = np.hypot(rel[..., 0], rel[..., 1])
        nearest = far.min(axis=2)
        apart = nearest > 64.0 * self.hair
        margin = 1e-9 + 8.0 * self.hair / np.where(apart, nearest, 1.0)  # (the hair's shrink, seen from here)
        lo, hi = spread.min(axis=2) + margin, spread.max(axis=2) - margin
        blocks = apart & (hi - lo < math.pi) & (hi > lo)
        return (toward + np.where(blocks, lo, 0.0), toward + np.where(blocks, hi, 0.0),
                np.where(blocks, far.max(axis=2), np.inf))


class Occlusion:
    """The lengths of the module doc for *nodes* (N, 2) inside *bounds*, from *shields*."""

    def __init__(self, nodes: np.ndarray, bounds: Sequence[float], shields: list[Shields]) -> None:
        self.nodes, self.bounds, self.shields = nodes, tuple(bounds), shields
        self._lengths = np.empty((len(nodes), SECTORS), dtype=np.float32)
        self._done = np.zeros(len(nodes), dtype=bool)

    def lengths(self, index: np.ndarray) -> np.ndarray:
        """The lengths (len(index), S) of the nodes *index*: float32, rounded up (128 bytes a node kept)."""
        self._fill(index)
        return self._lengths[index]

    def missing(self, index: np.ndarray) -> int:
        """How many distinct nodes of *index* have no lengths yet (what asking for them would compute)."""
        return int(np.unique(index[~self._done[index]]).size)

    def _fill(self, index: np.ndarray) -> None:
        todo = index[~self._done[index]]
        todo = todo[np.unique(todo, return_index=True)[1]]
        for start in range(0, todo.size, 2048):
            rows = todo[start:start + 2048]
            self._lengths[rows] = (self._compute(self.nodes[rows]) * (1.0 + 1e-6)).astype(np.float32)
            self._done[rows] = True

    def _compute(self, points: np.ndarray) -> np.ndarray:
        out = _wall_reach(points, self.bounds)
        if not self.shields:
            return out
        fine = SECTORS * SUBSECTORS
        width = 2.0 * math.pi / fine
        spans = [s.spans(points) for s in self.shields]
        lo_angle = np.hstack([s[0] for s in spans])
        hi_angle = np.hstack([s[1] for s in spans])
        dist = np.hstack([s[2] for s in spans])  # (R, K)
        lo = np.ceil(lo_angle / width).astype(np.int64)
        count = np.where(np.isfinite(dist), np.maximum(np.floor(hi_angle / width).astype(np.int64) - lo, 0), 0)
        near = np.full((len(points), fine), np.inf)
        flat = near.reshape(-1)
        rows = np.arange(len(points))
        for j in np.argsort(-dist, axis=1, kind="stable").T:  # farthest first: the nearest is written last
            row = np.repeat(rows, count[rows, j])
            step = np.arange(row.size) - np.repeat(np.cumsum(count[rows, j]) - count[rows, j], count[rows, j])
            flat[row * fine + (lo[row, j[row]] + step) % fine] = dist[row, j[row]]
        return np.minimum(out, near.reshape(len(points), SECTORS, SUBSECTORS).max(axis=2))


def _wall_reach(nodes: np.ndarray, bounds: Sequence[float]) -> np.ndarray:
    """For each node and sector (N, S), the longest segment from the node in that sector that stays inside
    *bounds* (inf for a node outside them): the largest of the exit distances along the sector's two edges
    and to a corner of the bounds in it."""
    xmin, xmax, ymin, ymax = bounds
    angle = np.arange(SECTORS + 1) * (2.0 * math.pi / SECTORS)
    c, s = np.cos(angle), np.sin(angle)
    x, y = nodes[:, :1], nodes[:, 1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 1e-12, (xmax - x) / c, np.where(c < -1e-12, (xmin - x) / c, np.inf))
        ty = np.where(s > 1e-12, (ymax - y) / s, np.where(s < -1e-12, (ymin - y) / s, np.inf))
    exit_ = np.minimum(tx, ty)
    out = np.maximum(exit_[:, :-1], exit_[:, 1:])
    rows = np.arange(len(nodes))
    for cx, cy in ((xmin, ymin), (xmin, ymax), (xmax, ymin), (xmax, ymax)):
        dx, dy = cx - nodes[:, 0], cy - nodes[:, 1]
        at = sector(dx, dy)
        out[rows, at] = np.maximum(out[rows, at], np.hypot(dx, dy))
    outside = (nodes[:, 0] < xmin) | (nodes[:, 0] > xmax) | (nodes[:, 1] < ymin) | (nodes[:, 1] > ymax)
    out[outside] = np.inf
    return out
