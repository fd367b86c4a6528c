"""The visibility graph of a planar obstacle region, built without all-pairs arrays.

Among polygonal obstacles the shortest path bends only at obstacle vertices where the obstacle's interior
angle is below 180 degrees, and each of its edges is a free segment tangent to the obstacles at its ends: it
is a shortest path in the *visibility graph* of start, goal and those vertices (Lozano-Perez and Wesley,
1979). :class:`Region` is the obstacles as that graph sees them (polygons inside them, grown by the clearance,
merged); :class:`Visibility` builds the graph's edges, of all pairs or of the pairs a route of at most a given
length can use (:meth:`Visibility.graph`), in chunks:

1. **pairs**: the nodes a route of length at most *reach* can visit lie in the ellipse ``|s - v| + |v - g| <=
   reach``, and an edge it can use in ``|s - u| + |u - w| + |w - g| <= reach`` (either way round); rows of
   the pairs are enumerated a block at a time (at most :data:`PAIRS` pairs), never the (N, N) square, and
   where the nodes' tangent arcs are narrow (circles' polygons) by direction buckets and bands across them
   (:mod:`curveplan.tangents`);
2. **tangents**: a segment is kept when it is tangent at its obstacle ends (both neighbours of such an end on
   one side of its line: a shortest path cannot turn into an obstacle); then, in an ellipse of more than
   :data:`OCCLUSION_NODES` nodes, **occlusion**: a segment longer than its direction's length at either end
   (:mod:`curveplan.occlusion`: the nearest discs and convex components round the node that cover its
   direction) is blocked for certain and dropped, with one angle and two look-ups (where the tangent pairs
   are many for the nodes whose lengths it computes: :data:`OCCLUSION_GAIN`);
3. **a sure block**: discs inside the obstacle components (one round each component's point on surface and
   one round each input polygon's, radius the distance to the component's boundary less a margin: a
   component that merges many polygons has a disc in each), the discs in a uniform grid; points along each
   segment, from both ends inwards in rounds of growing length, look up the discs of their cells, and a
   segment that passes through a disc is blocked for certain and dropped. This is the occlusion test that
   keeps the work near the edges' count in dense fields: most long segments are stopped by the first few
   obstacles from either end;
4. **the exact test** of the rest: shapely's ``intersects`` of the segments and the components shrunk by a
   hair (1e-9 of the extent), in bulk: each segment cut into pieces a few cells long (so that a long
   segment's box does not cover the whole map), the pieces in an STRtree queried with the components. A
   segment along an edge or through a vertex is free: numerical doubt widens the free space, never narrows
   it, and the bound stays valid.

The occlusion and the sure block only drop segments that the exact test would drop too, so the graph's edges
are those of the all-pairs construction (Lozano-Perez and Wesley's) restricted to the ellipse: the same shortest paths.

Written here rather than taken from a library: none of this project's dependencies builds visibility
graphs; extremitypathfinder and pyvisgraph do, and are measured against this in
``benchmarks/visibility_scale.py`` (docs/performance.md), but build the whole graph in pure Python.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from .occlusion import SECTORS, SHIELD_VERTICES, Occlusion, Shields, sector
from .tangents import PAIRS, band_pairs, block_pairs, chunks, direction_bucket, direction_groups, ragged, turn_share

if TYPE_CHECKING:
    import scipy.sparse
    from shapely import STRtree
    from shapely.geometry.base import BaseGeometry

__all__ = ["Region", "Visibility", "VisibilityGraph", "HAIR", "PAIRS"]

#: How much the obstacles are shrunk for the visibility test, relative to the extent (see the module doc).
HAIR = 1e-9

#: How many tangent pairs are gathered before the sure block and the exact test run on them.
_BATCH = 1 << 18

#: The occlusion filter (:mod:`curveplan.occlusion`) runs on the pairs of an ellipse of more nodes than this.
OCCLUSION_NODES = 1_000

#: ... and only where the ellipse's tangent pairs (estimated from the nodes' turn angles:
#: :meth:`Visibility._occludes`) are at least this many times the nodes whose lengths it would compute first:
#: a node's lengths cost about as much as the sure block of some tens of segments, and among 100 circles
#: (narrow tangent arcs: some 2 tangent pairs per node) the filter cost 0.7 s of the classes' 2.9 s and saved
#: nothing.
OCCLUSION_GAIN = 32.0

#: The pairs of an ellipse of more nodes than this are enumerated by direction buckets where that pays
#: (:mod:`curveplan.tangents`).
DIRECTION_NODES = 1_000

#: The most cells per axis of the discs' grid.
_MAX_CELLS = 2048


@dataclasses.dataclass(frozen=True)
class Region:
    """The obstacles for the visibility graph: the union of *polygons* (polygons inside the obstacles, holes
    allowed), grown by a clearance; its components and one point inside each, the *anchors* of the
    homotopy signatures.

    :ivar geometry: the union, a shapely (Multi)Polygon (empty without obstacles).
    :ivar parts: its components, in the anchors' order: by the first of the input polygons each holds.
    :ivar anchors: a point inside each component (C, 2).
    :ivar probes: a point inside each input polygon (P, 2), and ``probe_part`` (P,) the component holding it
        (-1 for none): the sure block's discs where components merge many polygons (module doc, step 3).
    """

    geometry: BaseGeometry
    parts: np.ndarray
    anchors: np.ndarray
    probes: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 2)))
    probe_part: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0, dtype=np.int64))

    @classmethod
    def of(cls, polygons: Sequence[BaseGeometry], clearance: float = 0.0, tolerance: float = 0.0) -> Region:
        """The region of *polygons* grown by *clearance*, each grown corner's arc a polygon whose chords stray
        at most *tolerance* inside it (shapely's ``buffer`` puts the vertices on the true arcs)."""
        import shapely  # here, not at the top: importing curveplan should not load it

        polygons = list(polygons)
        grown = polygons
        if clearance > 0.0:
            grown = [shapely.buffer(p, clearance, quad_segs=quad_segments(clearance, tolerance)) for p in polygons]
        parts = _merged(grown)
        if not len(parts):
            return cls(shapely.Polygon(), parts, np.empty((0, 2)))
        union = cast("BaseGeometry", parts[0] if len(parts) == 1 else shapely.multipolygons(parts))
        probes = shapely.point_on_surface(np.asarray(polygons, dtype=object))
        # the first polygon (in the input's order) whose probe lies in each part: a spatial join, not a square
        probe, part = shapely.STRtree(parts).query(probes, predicate="intersects")
        first = np.full(len(parts), len(polygons))
        np.minimum.at(first, part, probe)
        first[first == len(polygons)] = 0  # (a part holding no probe: as the first)
        order = np.argsort(first, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        probe_part = np.full(len(polygons), -1, dtype=np.int64)
        probe_part[probe] = rank[part]
        probe_points = np.full((len(polygons), 2), np.nan)
        held = ~shapely.is_empty(probes)
        probe_points[held] = shapely.get_coordinates(probes[held])
        return cls(union, parts[order], shapely.get_coordinates(shapely.point_on_surface(parts[order])),
                   probe_points, probe_part)


def _merged(polygons: list[BaseGeometry]) -> np.ndarray:
    """The components of the union of *polygons*: ``shapely.union_all`` of those that meet another one (found
    by an STRtree query of the polygons with themselves), the others as they are. Maps and generated fields
    are mostly apart: among 2,000 pentagons the union took 1.0 s, the query 0.01 s."""
    import shapely  # here, not at the top: importing curveplan should not load it

    pieces = shapely.get_parts(np.asarray(polygons, dtype=object))
    pieces = pieces[~shapely.is_empty(pieces)]
    if not pieces.size:
        return pieces
    if not shapely.is_valid(pieces).all():
        return shapely.get_parts(shapely.union_all(pieces))  # (GEOS's union mends what it can)
    a, b = shapely.STRtree(pieces).query(pieces, predicate="intersects")
    meets = np.zeros(len(pieces), dtype=bool)
    meets[a[a != b]] = True
    if not meets.any():
        return pieces
    return np.concatenate([pieces[~meets], shapely.get_parts(shapely.union_all(pieces[meets]))])


def quad_segments(radius: float, tolerance: float) -> int:
    """How many segments a quarter of a grown corner's arc of *radius* needs so that its chords stray at most
    *tolerance* inside the arc, as the circles' polygons do (a chord of angle a strays r (1 - cos(a / 2))).
    Every vertex of the arc's polygon is a graph node, so a finer arc than the circles' costs nodes for
    nothing: 16 segments a quarter made 14,002 nodes of 1,000 pentagon vertices at a clearance of 0.05, and a
    48 s graph (docs/warm-start.md)."""
    if tolerance >= radius:
        return 1
    return max(1, math.ceil((math.pi / 2) / (2.0 * math.acos(1.0 - tolerance / radius))))


@dataclasses.dataclass(frozen=True)
class VisibilityGraph:
    """Nodes (N, 2), start 0 and goal 1, the others the region's convex vertices; ``component`` (N,) the
    region component of each (-1 for start and goal); undirected edges ``i < j`` with their lengths; the
    region's anchors (C, 2)."""

    nodes: np.ndarray
    component: np.ndarray
    i: np.ndarray
    j: np.ndarray
    weight: np.ndarray
    anchors: np.ndarray

    def matrix(self) -> scipy.sparse.csr_matrix:
        """The symmetric CSR adjacency matrix (N, N) of edge lengths (sparse: memory linear in the edges)."""
        from scipy.sparse import coo_matrix

        n = len(self.nodes)
        both = (np.concatenate([self.i, self.j]), np.concatenate([self.j, self.i]))
        return coo_matrix((np.concatenate([self.weight, self.weight]), both), shape=(n, n)).tocsr()


class Visibility:
    """What the visibility graph of *region* between *start* and *goal* inside *bounds* is built from: the
    nodes, their neighbours along their rings, the discs of the sure block and the tree of the exact test.

    :param extent: the scale of the hair the obstacles are shrunk by for the exact test.
    """

    def __init__(self, region: Region, start: np.ndarray, goal: np.ndarray, bounds: Sequence[float],
                 extent: float) -> None:
        import shapely  # here, not at the top: importing curveplan should not load it

        self.region = region
        self.bounds = tuple(bounds)
        self._built: tuple[float, np.ndarray, np.ndarray] | None = None  # (reach, i, j) of the widest graph built
        self.start, self.goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
        corners, before, after, component = _convex_vertices(region.parts, bounds)
        self.nodes = np.vstack([self.start, self.goal, corners])
        self.component = np.concatenate([[-1, -1], component])
        self.before = np.vstack([np.zeros((2, 2)), before])
        self.after = np.vstack([np.zeros((2, 2)), after])
        self.to_start = np.hypot(*(self.nodes - self.start).T)
        self.to_goal = np.hypot(*(self.nodes - self.goal).T)
        self.blocked_ends = False
        self.hair = HAIR * extent
        self.tree: STRtree | None = None  # (the exact test's; None without obstacles)
        if region.geometry.is_empty:
            self.cell = extent
            return
        points = shapely.points(self.nodes[:2])
        self.blocked_ends = bool(shapely.contains(region.geometry, points).any())
        if not self.blocked_ends:  # (else when a graph is asked for: the warm start's margins often close an end)
            self._blocks()

    def _blocks(self) -> None:
        """The shrunk components' tree of the exact test and the sure block's discs (module doc, steps 3-4)."""
        import shapely  # here, not at the top: importing curveplan should not load it

        region, hair, bounds = self.region, self.hair, self.bounds
        blocked = shapely.get_parts(shapely.buffer(region.parts, -hair))  # (each apart: 10 times faster)
        self.blocked = blocked[~shapely.is_empty(blocked)]
        self.tree = shapely.STRtree(self.blocked)
        # a disc round each component's anchor and round each input polygon's probe: a component that merges
        # many polygons (obstacles grown into one another by a margin) would otherwise have one small disc
        # for all of its extent (among 2,000 pentagons grown by 0.5% of the extent, one component of 18,005
        # vertices: its first path took 174 s, nearly all of it the exact test)
        held = region.probe_part >= 0
        centres = np.vstack([region.anchors, region.probes[held]])
        radius = _boundary_distance(region.parts, centres) - 4.0 * hair
        # and discs on a grid inside the components that those discs cover less than half of (a city block; not
        # a circle, whose anchor's disc is most of it: among 100 circles the grid's 12,000 points, their
        # distances to the boundary a fifth of the classes' time, blocked nothing the anchors' did not)
        part = np.concatenate([np.arange(len(region.anchors)), region.probe_part[held]])
        covered = np.bincount(part, math.pi * np.square(np.maximum(radius, 0.0)), minlength=len(region.parts))
        inner = _inner_points(region.parts, len(self.nodes), shapely.area(region.parts) > 2.0 * covered)
        centres = np.vstack([centres, inner])
        radius = np.concatenate([radius, _boundary_distance(region.parts, inner) - 4.0 * hair])
        self._discs(centres[radius > 0.0], radius[radius > 0.0], bounds)

    @functools.cached_property
    def occlusion(self) -> Occlusion:
        """The occlusion filter's lengths (:mod:`curveplan.occlusion`), from the sure block's discs and the
        convex components; built when first asked (a small graph never asks)."""
        discs = getattr(self, "centres", np.empty((0, 2)))
        shields = [Shields(discs, discs[:, None, :], np.sqrt(self.radius2), self.hair)] if len(discs) else []
        parts = _convex_shields(self.region, self.hair) if len(self.region.parts) else []
        return Occlusion(self.nodes, self.bounds, shields + parts)

    def _discs(self, centres: np.ndarray, radius: np.ndarray, bounds: Sequence[float]) -> None:
        """The discs of the sure block in a uniform grid over *bounds* (CSR lists of each cell's discs); the
        cell is twice the median radius, or larger when that would make more cells than discs: a cell holds
        about one disc, and a segment's samples, a cell apart, are as few as that allows."""
        xmin, xmax, ymin, ymax = bounds
        span = np.array([xmax - xmin, ymax - ymin], dtype=float)
        h = 2.0 * float(np.median(radius)) if radius.size else float(span.max())
        h = max(h, float(np.sqrt(span[0] * span[1] / max(radius.size, 1))), float(span.max()) / _MAX_CELLS)
        self.cell, self.origin = h, np.array([xmin, ymin], dtype=float)
        self.shape = np.maximum(np.ceil(span / h).astype(np.int64), 1)
        self.centres, self.radius2 = centres, radius * radius
        lo = self._cells(centres - radius[:, None])
        hi = self._cells(centres + radius[:, None])
        width = hi - lo + 1
        disc, k = ragged(np.zeros(len(centres), dtype=np.int64), width[:, 0] * width[:, 1])
        cx = lo[disc, 0] + k % width[disc, 0]
        cy = lo[disc, 1] + k // width[disc, 0]
        cell = cx * self.shape[1] + cy
        order = np.argsort(cell, kind="stable")
        self.items = disc[order]
        self.heads = np.searchsorted(cell[order], np.arange(self.shape[0] * self.shape[1] + 1))

    def _cells(self, points: np.ndarray) -> np.ndarray:
        """The (column, row) of the grid cell of each point (K, 2), clipped to the grid."""
        cell = np.floor((points - self.origin) / self.cell).astype(np.int64)
        return np.clip(cell, 0, self.shape - 1)

    def graph(self, reach: float = math.inf) -> VisibilityGraph:
        """The visibility graph's edges that a route from start to goal of length at most *reach* can use
        (all of them for an infinite *reach*; see the module doc).

        The widest graph built is kept: a later call for a reach within it takes its edges from it (the same
        edges in the same order as a build for that reach: the same test of the ellipse). Building wider than
        asked, so that the next reaches of the rising sequences that the shortest path's and the classes'
        searches ask for fall within it, did not pay (1.5 to 3 times the slack among 100 circles: the same
        CPU time or more). A wider reach tests only the pairs outside the kept graph's ellipse."""
        if self.blocked_ends and not hasattr(self, "blocked"):
            self._blocks()
        if self._built is None or reach > self._built[0]:
            self._built = (reach, *self._edges(reach, self._built))
        built, i, j = self._built
        if reach < built:
            keep = self._within(i, j, reach)
            i, j = i[keep], j[keep]
        weight = np.hypot(*(self.nodes[j] - self.nodes[i]).T)
        return VisibilityGraph(self.nodes, self.component, i, j, weight, self.region.anchors)

    def _within(self, i: np.ndarray, j: np.ndarray, reach: float) -> np.ndarray:
        """Which edges i -> j lie within *reach*: :meth:`_pairs`' test, the same arithmetic."""
        ds, dg = self.to_start, self.to_goal
        reach *= 1.0 + 1e-9
        d = self.nodes[j] - self.nodes[i]
        return ((ds[i] + dg[i] <= reach) & (ds[j] + dg[j] <= reach)
                & (np.hypot(d[:, 0], d[:, 1]) + np.minimum(ds[i] + dg[j], ds[j] + dg[i]) <= reach))

    def _edges(self, reach: float, kept: tuple[float, np.ndarray, np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """The free pairs i < j within *reach* (:meth:`_pairs`, then the sure block and the exact test), in
        row-major order; the pairs within the *kept* graph's reach are its edges and not tested again."""
        i_parts, j_parts = [], []
        batch_i: list[np.ndarray] = []
        batch_j: list[np.ndarray] = []
        held = 0
        for i, j in self._pairs(reach, math.inf if kept is None else kept[0]):
            batch_i.append(i)
            batch_j.append(j)
            held += i.size
            if held >= _BATCH:
                i, j = self._free(np.concatenate(batch_i), np.concatenate(batch_j))
                i_parts.append(i)
                j_parts.append(j)
                batch_i, batch_j, held = [], [], 0
        if batch_i:
            i, j = self._free(np.concatenate(batch_i), np.concatenate(batch_j))
            i_parts.append(i)
            j_parts.append(j)
        i = np.concatenate(i_parts) if i_parts else np.empty(0, dtype=np.int64)
        j = np.concatenate(j_parts) if j_parts else np.empty(0, dtype=np.int64)
        if kept is not None and kept[1].size:
            i, j = np.concatenate([kept[1], i]), np.concatenate([kept[2], j])
        order = np.lexsort((j, i))  # (row-major, whatever order the pairs came in)
        return i[order], j[order]

    def _pairs(self, reach: float, kept: float = math.inf) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """The candidate pairs ``i < j`` within *reach* (the ellipse of the module doc) and not within *kept*
        (whose pairs a kept graph has tested: :meth:`_within`'s test) that are tangent at both ends, a block
        of rows at a time: each row against every later node of the ellipse, at most :data:`PAIRS` pairs a
        block (dense arrays, never the (N, N) square); where the nodes' tangent directions are narrow, the
        rows and columns of one direction bucket at a time (:meth:`_direction_groups`), the pairs then in no
        particular order.

        Tangent at an obstacle vertex: its two ring neighbours on one side of the segment's line (or on it);
        start and goal always are."""
        ds, dg = self.to_start, self.to_goal
        reach *= 1.0 + 1e-9  # (rounding must not drop an edge of a path exactly *reach* long)
        inside = np.flatnonzero(ds + dg <= reach) if math.isfinite(reach) else np.arange(len(self.nodes))
        occluded = self.occlusion.lengths(inside) if self._occludes(inside) else None
        for group, bucket, buckets in self._direction_groups(inside, reach):
            yield from self._group_pairs(inside, group, bucket, buckets, reach, kept * (1.0 + 1e-9), occluded)

    def _group_pairs(self, inside: np.ndarray, group: np.ndarray, bucket: int, buckets: int, reach: float,
                     kept: float, occluded: np.ndarray | None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """:meth:`_pairs` among the nodes ``inside[group]`` (*group* ascending), of the direction *bucket* of
        *buckets* (all directions for a *bucket* of -1)."""
        nodes = inside[group]
        bx, by = (self.before[nodes] - self.nodes[nodes]).T
        ax, ay = (self.after[nodes] - self.nodes[nodes]).T
        corner = nodes >= 2
        x, y = self.nodes[nodes, 0], self.nodes[nodes, 1]
        ds, dg = self.to_start[nodes], self.to_goal[nodes]
        near = block_pairs(x, y, ds, dg, reach, kept) if bucket < 0 else \
            band_pairs(x, y, ds, dg, reach, kept, bucket, buckets)
        for a, b, pdx, pdy in near:
            if bucket >= 0:  # each pair in the bucket of its direction only
                mine = direction_bucket(pdx, pdy, buckets) == bucket
                a, b, pdx, pdy = a[mine], b[mine], pdx[mine], pdy[mine]
            # tangent at the row's node (towards the column's) and at the column's (the reverse direction:
            # both of its cross products change sign, their product does not)
            keep = ((pdx * by[a] - pdy * bx[a]) * (pdx * ay[a] - pdy * ax[a]) >= 0.0) | ~corner[a]
            keep &= ((pdx * by[b] - pdy * bx[b]) * (pdx * ay[b] - pdy * ax[b]) >= 0.0) | ~corner[b]
            if occluded is not None:  # then the occlusion filter on the tangent pairs (module doc, step 2)
                a, b, pdx, pdy = a[keep], b[keep], pdx[keep], pdy[keep]
                length, at = np.hypot(pdx, pdy), sector(pdx, pdy)
                la, lb = group[a], group[b]
                keep = (length <= occluded[la, at]) & (length <= occluded[lb, (at + SECTORS // 2) % SECTORS])
            yield nodes[a[keep]], nodes[b[keep]]

    def _direction_groups(self, inside: np.ndarray, reach: float) -> list[tuple[np.ndarray, int, int]]:
        """How :meth:`_pairs` enumerates the pairs among the nodes *inside* for *reach*: ``(group, bucket,
        buckets)`` triples, *group* the positions in *inside* of the nodes to pair
        (:func:`curveplan.tangents.direction_groups`; all against all up to :data:`DIRECTION_NODES`)."""
        if inside.size <= DIRECTION_NODES or self._coincident:  # (a pair of one point has no direction)
            return [(np.arange(inside.size), -1, 1)]
        nodes = self.nodes[inside]
        length = reach if math.isfinite(reach) else float(np.hypot(*np.ptp(nodes, axis=0)))
        return direction_groups(nodes, self.before[inside], self.after[inside], self.tangent_share[inside], length)

    @functools.cached_property
    def _coincident(self) -> bool:
        """Whether two nodes are one point."""
        return len(np.unique(self.nodes, axis=0)) < len(self.nodes)

    def _occludes(self, inside: np.ndarray) -> bool:
        """Whether the occlusion filter pays on the pairs among the nodes *inside*: more than
        :data:`OCCLUSION_NODES` of them, and about :data:`OCCLUSION_GAIN` tangent pairs or more per node whose
        lengths are not computed yet. The tangent pairs are estimated from each node's share of the directions
        it is tangent in (its turn angle over pi; 1 for start and goal), as if the two ends' were independent."""
        if inside.size <= OCCLUSION_NODES:
            return False
        missing = self.occlusion.missing(inside)
        if not missing:
            return True
        share = self.tangent_share[inside]
        pairs = 0.5 * (float(share.sum()) ** 2 - float(np.dot(share, share)))
        return pairs >= OCCLUSION_GAIN * missing

    @functools.cached_property
    def tangent_share(self) -> np.ndarray:
        """The share (N,) of the directions (modulo pi) in which a segment from each node is tangent there: the
        node's turn angle over pi (:func:`curveplan.tangents.turn_share`); 1 for start and goal."""
        share = turn_share(self.nodes, self.before, self.after)
        share[:2] = 1.0
        return share

    def _free(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pairs whose segments meet no obstacle: the sure block first, then the exact test."""
        if self.tree is None or i.size == 0:
            return i, j
        open_ = ~self._surely_blocked(self.nodes[i], self.nodes[j])
        i, j = i[open_], j[open_]
        return self._exact(i, j)

    def _surely_blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each segment a -> b (K, 2) passes through one of the discs (step 3 of the module doc).

        Sample r of a segment is at ``(k + 0.5) / S`` of it, S = its length in cells (at least 1), k taken from
        both ends inwards (0, S - 1, 1, S - 2, ...); round q looks at samples 2 (2^q - 1) ... 2 (2^(q+1) - 1)
        of the segments not yet blocked, so a segment blocked near an end costs a few samples. A disc of a
        sample's cell blocks the segment when the segment's line passes closer to its centre than its radius
        at a point between the ends (the ends themselves are never inside a disc: they are outside the
        obstacles' interiors)."""
        out = np.zeros(len(a), dtype=bool)
        if not self.centres.size:
            return out
        d = b - a
        length = np.hypot(*d.T)
        samples = np.ceil(length / self.cell).astype(np.int64)
        with np.errstate(divide="ignore", invalid="ignore"):
            ux, uy = d[:, 0] / length, d[:, 1] / length
        cx, cy = self.centres[:, 0], self.centres[:, 1]
        active = np.flatnonzero(length > 0.0)
        lo, width = 0, 2
        while active.size:
            count = np.clip(samples[active] - lo, 0, width)
            for part in chunks(count, PAIRS):
                seg, rank = ragged(np.full(part.size, lo), count[part])
                seg = active[part][seg]
                n = samples[seg]
                half = rank >> 1
                k = np.where(rank & 1, n - 1 - half, half)
                points = a[seg] + d[seg] * ((k + 0.5) / n)[:, None]
                cell = self._cells(points)
                cell = cell[:, 0] * self.shape[1] + cell[:, 1]
                first = self.heads[cell]
                pair, item = ragged(first, self.heads[cell + 1] - first)
                disc = self.items[item]
                seg = seg[pair]
                vx, vy = cx[disc] - a[seg, 0], cy[disc] - a[seg, 1]
                along = vx * ux[seg] + vy * uy[seg]
                across = vx * uy[seg] - vy * ux[seg]
                hit = (across * across < self.radius2[disc]) & (along >= 0.0) & (along <= length[seg])
                out[seg[hit]] = True
            lo += width
            width *= 2
            active = active[~out[active] & (samples[active] > lo)]
        return out

    def _exact(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pairs whose segments miss every shrunk component (shapely's predicate, in bulk), each segment
        tested as pieces at most 8 cells long."""
        import shapely  # here, not at the top: importing curveplan should not load it

        assert self.tree is not None
        a, b = self.nodes[i], self.nodes[j]
        d = b - a
        pieces = np.maximum(np.ceil(np.hypot(*d.T) / (8.0 * self.cell)), 1).astype(np.int64)
        hit = np.zeros(len(i), dtype=bool)
        for part in chunks(pieces, PAIRS):
            seg, k = ragged(np.zeros(part.size, dtype=np.int64), pieces[part])
            seg = part[seg]
            n = pieces[seg][:, None]
            ends = np.stack([a[seg] + d[seg] * (k[:, None] / n), a[seg] + d[seg] * ((k[:, None] + 1) / n)], axis=1)
            last = k + 1 == pieces[seg]
            ends[last, 1] = b[seg[last]]  # the last piece ends exactly at b (a + (b - a) may round)
            # the pieces in a tree, queried with the components: each component is prepared once for all
            # the pieces near it (the other way round, each piece would be prepared for its few components)
            lines = np.asarray(shapely.linestrings(ends), dtype=object)
            _, piece = shapely.STRtree(lines).query(self.blocked, predicate="intersects")
            hit[seg[piece]] = True
        return i[~hit], j[~hit]


def _convex_vertices(parts: np.ndarray, bounds: Sequence[float]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The vertices of the polygons *parts* whose interior angle is below 180 degrees and that lie strictly
    inside *bounds*, with each one's neighbours along its ring and the index of its part: ``(vertices,
    previous, next, part)``, the first three (V, 2). Holes' vertices count, seen from the free side."""
    import shapely  # here, not at the top: importing curveplan should not load it

    if not len(parts):
        empty = np.empty((0, 2))
        return empty, empty, empty, np.empty(0, dtype=np.int64)
    rings, ring_part = shapely.get_rings(shapely.orient_polygons(parts), return_index=True)
    coords, ring = shapely.get_coordinates(rings, return_index=True)
    count = np.bincount(ring, minlength=len(rings))
    last = np.cumsum(count) - 1
    keep = np.ones(len(coords), dtype=bool)
    keep[last] = False  # the closing vertex repeats the first
    vertex, ring = coords[keep], ring[keep]
    count -= 1
    first = np.cumsum(count) - count
    position = np.arange(len(vertex)) - first[ring]
    before = vertex[first[ring] + (position - 1) % count[ring]]
    after = vertex[first[ring] + (position + 1) % count[ring]]
    # exteriors counterclockwise and holes clockwise: the obstacle is on the left, so a left turn is convex
    turn = _cross(vertex - before, after - vertex)
    xmin, xmax, ymin, ymax = bounds
    inside = (vertex[:, 0] > xmin) & (vertex[:, 0] < xmax) & (vertex[:, 1] > ymin) & (vertex[:, 1] < ymax)
    keep = (turn > 0.0) & inside
    return vertex[keep], before[keep], after[keep], ring_part[ring[keep]]


def _inner_points(parts: np.ndarray, nodes: int, wanted: np.ndarray) -> np.ndarray:
    """Points of a square grid inside the large *wanted* components of *parts* (those of at least 16 cells,
    the cell such that all the components hold about 2 *nodes* cells), more centres for the sure block's discs:
    a city block of a street map is one component with one or two discs otherwise, and the segments across
    it went to the exact test (Berlin: 7.3 s of its lower bound's 8.4 s in shapely's queries)."""
    import shapely  # here, not at the top: importing curveplan should not load it

    area = shapely.area(parts) if len(parts) else np.empty(0)
    cell = math.sqrt(float(area.sum()) / max(2 * nodes, 1)) if area.size else 0.0
    big = parts[(area >= 16.0 * cell * cell) & wanted] if cell > 0.0 else parts[:0]
    if not len(big):
        return np.empty((0, 2))
    xmin, ymin, xmax, ymax = shapely.total_bounds(big)
    xs, ys = np.arange(xmin + cell / 2, xmax, cell), np.arange(ymin + cell / 2, ymax, cell)
    if xs.size * ys.size > 8 * nodes + 1024:  # (a few large parts far apart: their boxes' grid only)
        return np.empty((0, 2))
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    union = shapely.multipolygons(big)
    shapely.prepare(union)
    return grid[shapely.contains_xy(union, grid[:, 0], grid[:, 1])]


def _convex_shields(region: Region, hair: float) -> list[Shields]:
    """The convex components of *region* of at most :data:`~curveplan.occlusion.SHIELD_VERTICES` vertices,
    as shields of the occlusion filter (none or one)."""
    import shapely  # here, not at the top: importing curveplan should not load it

    parts = region.parts
    coords, which = shapely.get_coordinates(shapely.get_exterior_ring(parts), return_index=True)
    count = np.bincount(which, minlength=len(parts)) - 1  # (the ring's closing vertex repeats the first)
    convex = (shapely.get_num_interior_rings(parts) == 0) & (count >= 3) & (count <= SHIELD_VERTICES)
    convex &= shapely.area(shapely.convex_hull(parts)) <= shapely.area(parts) * (1.0 + 1e-9)
    if not convex.any():
        return []
    first = np.cumsum(count + 1) - (count + 1)
    index = first[convex, None] + np.minimum(np.arange(int(count[convex].max()))[None, :], count[convex, None] - 1)
    return [Shields(region.anchors[convex], coords[index], None, hair)]


def _boundary_distance(parts: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The distance (K,) of each point (K, 2) to the nearest boundary edge of the disjoint polygons *parts*:
    for a point inside a part, the distance to that part's own boundary (any other part's boundary lies
    beyond it). The edges in an STRtree, queried for the nearest (``shapely.distance`` to a part's boundary
    walks all of its edges for each point: 3.9 s for 2,001 points in one part of 18,005 vertices)."""
    import shapely  # here, not at the top: importing curveplan should not load it

    if not len(points):
        return np.empty(0)
    coords, ring = shapely.get_coordinates(shapely.get_rings(parts), return_index=True)
    same = ring[1:] == ring[:-1]
    edges = np.asarray(shapely.linestrings(np.stack([coords[:-1][same], coords[1:][same]], axis=1)), dtype=object)
    (which, _), distance = shapely.STRtree(edges).query_nearest(shapely.points(points), return_distance=True,
                                                                all_matches=False)
    out = np.full(len(points), np.inf)
    np.minimum.at(out, which, distance)
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The z-component of the cross product of 2-D vectors (N, 2) (numpy's cross deprecates 2-D vectors)."""
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
