"""Homotopy classes of routes among planar obstacles: h-signatures, and the shortest paths of several classes.

Two routes with the same ends are in one class when their *h-signatures* agree (Bhattacharya, Kumar and
Likhachev 2012): each obstacle component casts a ray straight up from a point inside it (its *anchor*), and a
route's signature counts its crossings of each ray, +1 left to right, -1 right to left. Strictly the
signature tells homology classes apart, which in the plane with holes is what "passing on different sides"
means for routes without loops.

:func:`class_paths` finds the shortest paths of several classes without a search over (node, signature)
states of every component (whose count multiplies with each obstacle): it starts from the shortest path and
*detours* around the components along it. For a few components C at a time (at most
:data:`MAX_CONSTRAINED`), one scipy.sparse.csgraph Dijkstra over the graph with 3^|C| layers, a layer per
value of the signature so far on C (each value -1, 0 or 1), gives the shortest path of every combination of
signatures on C at once (the other components free); the shortest such path with a signature not seen
before is the next class, and its own components are detoured around in turn (best first). The graph is
first cut to the nodes and edges a route at most *reach* long can use (``d(s, u) + |uw| + d(w, g) <=
reach``, with the graph's exact distances from start and goal), so each layer is small.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math

import numpy as np

from .geometry import point_segment_distance2
from .visibility import VisibilityGraph

__all__ = ["ClassPath", "class_paths", "signature", "crossings", "MAX_CONSTRAINED"]

#: The most components whose signature one detour search fixes (3^2 = 9 layers).
MAX_CONSTRAINED = 2

#: The most (edge, anchor) entries of one :func:`crossings` call of the detours' paths' signatures.
_CHUNK = 1 << 16


@dataclasses.dataclass(frozen=True)
class ClassPath:
    """The shortest path found of one homotopy class: its length, its node indices from start to goal, its
    h-signature (one count per anchor)."""

    length: float
    nodes: np.ndarray
    signature: tuple[int, ...]


def signature(polyline: np.ndarray, anchors: np.ndarray) -> tuple[int, ...]:
    """The h-signature of *polyline* (V, 2): for each anchor (C, 2), the signed count of the polyline's
    crossings of the ray straight up from it (+1 left to right, -1 right to left)."""
    polyline = np.asarray(polyline, dtype=float)
    return tuple(crossings(polyline[:-1], polyline[1:], anchors).sum(axis=0).tolist())


def crossings(a: np.ndarray, b: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Signed crossings (E, C) of the segments a -> b (E, 2) with the upward rays from *anchors* (C, 2).

    The half-open rule a.x < x0 <= b.x (left to right) and b.x < x0 <= a.x (right to left) counts a polyline
    through a vertex on a ray's line once, or not at all when it only touches the line.
    """
    ax, ay, bx, by = a[:, :1], a[:, 1:], b[:, :1], b[:, 1:]
    x0, y0 = anchors[:, 0], anchors[:, 1]
    right = (ax < x0) & (x0 <= bx)
    left = (bx < x0) & (x0 <= ax)
    across = right | left
    with np.errstate(divide="ignore", invalid="ignore"):
        y = ay + (x0 - ax) * (by - ay) / np.where(across, bx - ax, 1.0)
    return (right.astype(np.int64) - left) * (y > y0)


def class_paths(graph: VisibilityGraph, first: np.ndarray, k: int, reach: float,
                max_states: int) -> list[ClassPath]:
    """Up to *k* classes' shortest paths no longer than *reach*, shortest first, the first being *first*
    (the node indices of the graph's shortest path); see the module doc.

    A path that visits a node twice, or whose signature counts beyond +-1 for some ray, is a loop and is not
    a class here. The work is capped at *max_states* layered states (nodes times layers, summed over the
    Dijkstra runs); fewer than *k* classes come back when the cap is reached or no more classes are found.
    """
    search = _Detours(graph, reach)
    polyline = graph.nodes[first]
    start = ClassPath(float(np.hypot(*np.diff(polyline, axis=0).T).sum()), first, signature(polyline, graph.anchors))
    found = [start]
    seen = {start.signature}
    heap: list[tuple[float, int, tuple[int, ...], ClassPath]] = []
    tie = itertools.count()
    solved: set[tuple[int, ...]] = set()
    states = 0

    def detour(path: ClassPath, fixed: tuple[int, ...]) -> bool:
        """Push the paths of every combination on *fixed* plus one more component along *path*; False when
        the state cap stops it."""
        nonlocal states
        going, asked = True, []
        for c in search.components_along(path, k):
            comps = tuple(sorted({*fixed, c}))
            if len(comps) > MAX_CONSTRAINED or comps in solved:
                continue
            cost = 3 ** len(comps) * search.size
            if states + cost > max_states:
                going = False
                break
            states += cost
            solved.add(comps)
            asked.append(comps)
        # the searches of one detour together (what each alone gives, in the same order)
        for comps, candidates in zip(asked, search.solve_all(asked)):
            for candidate in candidates:
                heapq.heappush(heap, (candidate.length, next(tie), comps, candidate))
        return going

    # best first, as in Lawler's k shortest paths: a path popped (of a new class or not) is detoured round
    # (one more component fixed: 3 times the layers) before any longer path is taken, since the paths of
    # its fixed signature values may hold other, longer classes that one more fixed component tells apart;
    # cut at MAX_CONSTRAINED fixed components and at the state cap
    pending: list[tuple[float, int, ClassPath, tuple[int, ...]]] = [(start.length, next(tie), start, ())]
    going = True
    while len(found) < k:
        if going and pending and (not heap or pending[0][0] <= heap[0][0]):
            _, _, path, comps = heapq.heappop(pending)
            going = detour(path, comps)
            continue
        if not heap:
            break
        _, _, comps, path = heapq.heappop(heap)
        if len(set(path.nodes.tolist())) < len(path.nodes) or max(map(abs, path.signature), default=0) > 1:
            continue
        if len(comps) < MAX_CONSTRAINED:
            heapq.heappush(pending, (path.length, next(tie), path, comps))
        if path.signature in seen:
            continue
        seen.add(path.signature)
        found.append(path)
    return sorted(found, key=lambda p: p.length)


class _Detours:
    """The graph cut to what a route at most *reach* long can use (directed edges u -> w, never out of the
    goal or into the start), with the layered Dijkstra of :func:`class_paths` over it."""

    def __init__(self, graph: VisibilityGraph, reach: float) -> None:
        from scipy.sparse.csgraph import dijkstra

        self.graph = graph
        matrix = graph.matrix()
        ds, dg = dijkstra(matrix, directed=True, indices=[0, 1], limit=reach * (1 + 1e-9))
        u = np.repeat(np.arange(matrix.shape[0]), np.diff(matrix.indptr))
        w, weight = matrix.indices, matrix.data
        useful = (ds[u] + weight + dg[w] <= reach * (1 + 1e-9)) & np.isfinite(ds[u] + dg[w]) & (u != 1) & (w != 0)
        keep = np.flatnonzero(np.isfinite(ds) & np.isfinite(dg) & (ds + dg <= reach * (1 + 1e-9)))
        self.keep = keep
        index = np.full(len(graph.nodes), -1)
        index[keep] = np.arange(keep.size)
        self.u, self.w, self.weight = index[u[useful]], index[w[useful]], weight[useful]
        self.size = max(int(keep.size), 1)
        self.reach = reach
        self.start, self.goal = int(index[0]), int(index[1])
        self._cross: dict[int, np.ndarray] = {}

    def _crossings(self, comp: int) -> np.ndarray:
        """The crossings (E,) of the cut graph's edges with the ray of component *comp* (kept for the next
        search that fixes it)."""
        if comp not in self._cross:
            nodes = self.graph.nodes
            self._cross[comp] = crossings(nodes[self.keep[self.u]], nodes[self.keep[self.w]],
                                          self.graph.anchors[[comp]])[:, 0]
        return self._cross[comp]

    def components_along(self, path: ClassPath, k: int) -> list[int]:
        """The components *path* bends at, in its order; then, up to 2 *k* in all, the others nearest to it
        (a path that bends at none, a straight one, still has classes round its neighbours; among
        demo/circles the fourth class passes a circle the shortest path does not touch)."""
        comp = self.graph.component[path.nodes]
        along = list(dict.fromkeys(int(c) for c in comp if c >= 0))
        anchors = self.graph.anchors
        if len(along) >= 2 * k or len(along) >= len(anchors):
            return along
        polyline = self.graph.nodes[path.nodes]
        a, d = polyline[:-1], np.diff(polyline, axis=0)
        near = point_segment_distance2(anchors[:, :1], anchors[:, 1:], a[:, 0], a[:, 1], d[:, 0], d[:, 1]).min(axis=1)
        near[along] = np.inf
        more = [int(c) for c in np.argsort(near, kind="stable")[: 2 * k - len(along)] if math.isfinite(near[c])]
        return along + more

    def solve(self, comps: tuple[int, ...]) -> list[ClassPath]:
        """The shortest path (at most *reach* long) of every combination of signature values on the
        components *comps* that has one: a Dijkstra over 3^|comps| layers of the cut graph."""
        return self.solve_all([comps])[0]

    def solve_all(self, asked: list[tuple[int, ...]]) -> list[list[ClassPath]]:
        """:meth:`solve` of each tuple of components in *asked*, in one Dijkstra: each tuple's layered graph
        is a block of one matrix that no other block's source reaches, so scipy's search from all the sources
        at once (``min_only``) gives every block the distances and predecessors of its own search; the graphs
        are tiny (tens to hundreds of nodes), and one search per tuple cost mostly scipy's fixed cost per call
        (among 100 circles 669 searches of 0.5 ms)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra

        if self.start < 0 or self.goal < 0 or not asked:
            return [[] for _ in asked]
        n = self.size
        rows, cols, weights, sources, blocks = [], [], [], [], []
        base = 0
        for comps in asked:
            m = len(comps)
            layers = 3 ** m
            powers = 3 ** np.arange(m)
            value = (np.arange(layers)[:, None] // powers) % 3 - 1  # (L, m) the signature so far of each layer
            # each edge's crossings of the m rays (each -1, 0 or 1) as one code, sum (c + 1) 3^i, kept per
            # combination of components: the layers it may leave from (no count beyond -1 ... 1 after it)
            code = np.zeros(self.u.size, dtype=np.int64)
            for c, power in zip(comps, powers):
                code += (self._crossings(c) + 1) * power
            step = code - int(powers.sum())  # (an edge from layer l goes to layer l + step)
            allowed = (np.abs(value[:, None, :] + value[None, :, :]) <= 1).all(axis=2)  # (layer, code)
            on, edge = np.nonzero(allowed[:, code])
            rows.append(base + on * n + self.u[edge])  # ascending: the layers in turn, each's edges by u
            cols.append(base + (on + step[edge]) * n + self.w[edge])
            weights.append(self.weight[edge])
            zero = int(powers.sum())  # the layer of the signature 0 on every component
            sources.append(base + zero * n + self.start)
            blocks.append((base, layers))
            base += layers * n
        src = np.concatenate(rows)
        # the layered matrix in CSR: its rows come ascending; scipy's sort of each row's columns gives the
        # canonical form that coo_matrix.tocsr gives (no repeated entries)
        indptr = np.zeros(base + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=base), out=indptr[1:])
        matrix = csr_matrix((np.concatenate(weights), np.concatenate(cols), indptr), shape=(base, base))
        matrix.has_sorted_indices = False
        matrix.sort_indices()
        dist, pred, _ = dijkstra(matrix, directed=True, indices=sources, min_only=True,
                                 return_predecessors=True, limit=self.reach * (1 + 1e-9))
        found: list[tuple[int, float, np.ndarray]] = []  # (block, length, nodes)
        for b, ((first, layers), source) in enumerate(zip(blocks, sources)):
            for layer in range(layers):
                end = first + layer * n + self.goal
                if not np.isfinite(dist[end]):
                    continue
                order = [end]
                while order[-1] != source:
                    order.append(int(pred[order[-1]]))
                found.append((b, float(dist[end]), self.keep[(np.array(order[::-1]) - first) % n]))
        out: list[list[ClassPath]] = [[] for _ in asked]
        for (b, length, path), sig in zip(found, self._signatures([path for _, _, path in found])):
            out[b].append(ClassPath(length, path, sig))
        return out

    def _signatures(self, paths: list[np.ndarray]) -> list[tuple[int, ...]]:
        """:func:`signature` of each path of node indices (from start to goal: at least one edge each), from
        :func:`crossings` of several paths' edges at once, in chunks of at most :data:`_CHUNK` (edge, anchor)
        entries: among 100 circles one call per path was mostly numpy's fixed cost, and among 2,000 pentagons
        (2,000 anchors) one call for all took 1.4 times as long as one per path (arrays of millions of
        entries, out of the cache)."""
        nodes, anchors = self.graph.nodes, self.graph.anchors
        most = max(1, _CHUNK // max(len(anchors), 1))  # edges per chunk
        out: list[tuple[int, ...]] = []
        begin = 0
        while begin < len(paths):
            end, edges = begin, 0
            while end < len(paths) and (end == begin or edges + len(paths[end]) - 1 <= most):
                edges += len(paths[end]) - 1
                end += 1
            chunk = paths[begin:end]
            a = nodes[np.concatenate([p[:-1] for p in chunk])]
            b = nodes[np.concatenate([p[1:] for p in chunk])]
            firsts = np.concatenate([[0], np.cumsum([len(p) - 1 for p in chunk])[:-1]])
            out.extend(tuple(row) for row in np.add.reduceat(crossings(a, b, anchors), firsts, axis=0).tolist())
            begin = end
        return out
