"""The broad phase and the exact shapes shared by the built-in checkers.

:class:`BoxGrid` answers "which pairs of (query box, stored box) overlap" for millions of query boxes at once
with numpy only: a uniform grid over the stored boxes, built once per compile, and per query the cells its
box covers. Written by hand because the libraries' trees take one geometry object per query (shapely's
STRtree, fcl's managers) or return Python lists (scipy's cKDTree ``query_ball_point``), which for the 1.4
million samples of a population of 2,000 costs more than the whole test (measured: docs/checkers.md).

:class:`Outlines` holds a scenario's obstacles as discs (centre, radius) and closed rings of edges with the
slack subtracted from distances to polygonized rings; the analytic and fcl checkers measure distances with
it, and the analytic checker answers the continuous test with it (:meth:`Outlines.violations`).

:class:`GridModel` is the collision model part that follows from a point test on candidate pairs:
``inside`` through the grid over obstacle boxes, and ``within`` through ``pieces_violate``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from curveplan import Circle, CollisionModel, Obstacle, Polygon, Rectangle
from curveplan.plugin import point_ring_distance, point_segment_distance2, segment_segment_distance2

#: At most this many grid cells along each axis.
_MAX_CELLS = 1024
#: Up to this many stored boxes, :meth:`BoxGrid.pairs` compares every query with every box.
BRUTE_MAX = 16
#: Consecutive samples per run box in :meth:`BoxGrid.run_pairs`, and consecutive chords: the continuous
#: test's chords span a few samples each (``RouteProblem.chord_stride``, 2-3 at the paper's scenes), so four
#: of them cover about what 16 samples do (measured at 100 and 1,000 obstacles: docs/performance.md).
RUN, CHORD_RUN = 16, 4


def ragged(first: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Runs of consecutive indices, run k being ``first[k]`` to ``first[k] + count[k] - 1``, laid end to end:
    ``(run, index)`` of every element (how the broad phases expand CSR lists and edge ranges in numpy)."""
    run = np.repeat(np.arange(len(count)), count)
    return run, np.arange(run.size) - (np.cumsum(count) - count)[run] + first[run]


class BoxGrid:
    """Stored closed boxes (E, 4) as ``(xmin, xmax, ymin, ymax)`` rows, in a uniform grid.

    The cell size is the median box extent (so a box covers a few cells and a cell holds a few boxes), or
    larger when that would make more than about 4 E cells, and at most :data:`_MAX_CELLS` per axis. Each box
    is listed in every cell it overlaps (CSR arrays); a query box looks at the cells it covers and keeps the
    pairs whose boxes overlap. A pair seen in several cells is reported once: in the cell that holds the
    lower-left corner of the two boxes' intersection. A query box covering more cells than there are stored
    boxes is compared with all of them instead.
    """

    def __init__(self, boxes: np.ndarray) -> None:
        boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        self.n = len(boxes)
        self.lo, self.hi = boxes[:, [0, 2]], boxes[:, [1, 3]]
        if self.n == 0:
            return
        self.origin = self.lo.min(axis=0)
        span = np.maximum(self.hi.max(axis=0) - self.origin, 1e-300)
        extent = float(np.median((self.hi - self.lo).max(axis=1)))
        h = max(extent, float(np.sqrt(span[0] * span[1] / (4.0 * self.n))), float(span.max()) / _MAX_CELLS)
        self.h = h if h > 0.0 else 1.0
        self.shape = np.maximum(np.ceil(span / self.h).astype(np.int64), 1)
        (x0, y0), (x1, y1) = self._cells(self.lo), self._cells(self.hi)
        box, cell = self._expand(x0, y0, x1, y1)
        order = np.argsort(cell, kind="stable")
        self.items = box[order]
        self.start = np.searchsorted(cell[order], np.arange(self.shape[0] * self.shape[1] + 1))

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = np.floor((xy - self.origin) / self.h)
        return (np.clip(c[:, 0], 0, self.shape[0] - 1).astype(np.int64),
                np.clip(c[:, 1], 0, self.shape[1] - 1).astype(np.int64))

    def _expand(self, x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """(row, cell) for every cell of every row's cell range [x0, x1] x [y0, y1]."""
        wy = y1 - y0 + 1
        row, k = ragged(np.zeros(len(x0), dtype=np.int64), (x1 - x0 + 1) * wy)
        return row, (x0[row] + k // wy[row]) * self.shape[1] + y0[row] + k % wy[row]

    def pairs(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Indices ``(query, box)`` of every pair of a query box ``lo``-``hi`` (K, 2 each) and a stored box that
        overlap (touching counts), each pair once. With at most :data:`BRUTE_MAX` stored boxes every query is
        compared with every box (one (K, E) comparison is cheaper than the grid's bookkeeping then)."""
        if self.n == 0 or len(lo) == 0:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        if self.n <= BRUTE_MAX:
            meet = ((lo[:, None, 0] <= self.hi[:, 0]) & (hi[:, None, 0] >= self.lo[:, 0])
                    & (lo[:, None, 1] <= self.hi[:, 1]) & (hi[:, None, 1] >= self.lo[:, 1]))
            query, box = np.nonzero(meet)
            return query, box
        top = self.origin + self.h * self.shape
        live = np.flatnonzero(np.all((hi >= self.origin) & (lo <= top), axis=1))
        (x0, y0), (x1, y1) = self._cells(lo[live]), self._cells(hi[live])
        count = (x1 - x0 + 1) * (y1 - y0 + 1)
        wide = count > self.n
        single = bool(np.all(count == 1))
        if single:
            query, cell = live, x0 * self.shape[1] + y0
        else:
            narrow = np.flatnonzero(~wide)
            query, cell = self._expand(x0[narrow], y0[narrow], x1[narrow], y1[narrow])
            query = live[narrow[query]]
        # the stored boxes listed in each (query, cell) row, empty cells dropped first
        first, stop = self.start[cell], self.start[cell + 1]
        full = np.flatnonzero(stop > first)
        query, cell, first, count = query[full], cell[full], first[full], stop[full] - first[full]
        row, item = ragged(first, count)
        box = self.items[item]
        query, cell = query[row], cell[row]
        if np.any(wide):
            many = live[np.flatnonzero(wide)]
            query = np.concatenate([query, np.repeat(many, self.n)])
            box = np.concatenate([box, np.tile(np.arange(self.n), len(many))])
            cell = np.concatenate([cell, np.full(len(many) * self.n, -1)])
        qlo, qhi, blo, bhi = lo[query], hi[query], self.lo[box], self.hi[box]
        keep = np.all((qlo <= bhi) & (qhi >= blo), axis=1)
        if not single:  # report a pair only in the cell of its intersection's lower-left corner
            cx, cy = self._cells(np.maximum(qlo, blo))
            keep &= (cell == -1) | (cell == cx * self.shape[1] + cy)
        return query[keep], box[keep]

    def run_pairs(self, lo: np.ndarray, hi: np.ndarray, size: int = RUN) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pairs` for boxes of curve pieces ``lo``-``hi`` shaped (P, n, 2): flat piece indices
        ``p * n + j`` and stored boxes. Runs of *size* consecutive pieces are tested first by their
        common box (:func:`run_boxes`); only the pieces of runs that meet a stored box are tested one by one
        (most runs meet none). Exact: a run's box contains its pieces' boxes."""
        if self.n == 0 or lo.size == 0:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        run, box = self.pairs(*run_boxes(lo, hi, size))
        piece, box = run_members(run, box, lo.shape[1], size)
        lo, hi = lo.reshape(-1, 2), hi.reshape(-1, 2)
        meet = np.all((lo[piece] <= self.hi[box]) & (hi[piece] >= self.lo[box]), axis=1)
        return piece[meet], box[meet]


def few_pairs(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The continuous test's broad phase for at most :data:`BRUTE_MAX` obstacles: every segment a -> b
    (P, N, 2 each; *b* may be *a*, points) whose box meets an obstacle's box ``lo``-``hi`` (m, 2 each, grown by
    the caller), as ``(obstacle, flat, route, piece, bounds)`` (flat = route * N + piece), grouped by
    obstacle: obstacle i's pairs are ``bounds[i]:bounds[i + 1]``. One (m, P, N) comparison for all
    obstacles, no pair lists to sort (the obstacle-major layout gives them in order). Exact: a segment within a
    distance of an obstacle has its box within it of the obstacle's box."""
    ax, ay = a[..., 0], a[..., 1]
    lo, hi = lo[:, None, None], hi[:, None, None]
    if a is b:
        meet = (ax >= lo[..., 0]) & (ax <= hi[..., 0]) & (ay >= lo[..., 1]) & (ay <= hi[..., 1])
    else:
        bx, by = b[..., 0], b[..., 1]
        meet = np.maximum(ax, bx) >= lo[..., 0]
        meet &= np.minimum(ax, bx) <= hi[..., 0]
        meet &= np.maximum(ay, by) >= lo[..., 1]
        meet &= np.minimum(ay, by) <= hi[..., 1]
    flat = meet.ravel().nonzero()[0]  # (a flat nonzero costs a quarter of a 3-D one)
    obstacle, flat = np.divmod(flat, a.shape[0] * a.shape[1])
    route, piece = np.divmod(flat, a.shape[1])
    return obstacle, flat, route, piece, np.searchsorted(obstacle, np.arange(len(lo) + 1))


def run_boxes(lo: np.ndarray, hi: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The common boxes ``(lo, hi)`` (P * runs, 2 each) of runs of *size* consecutive pieces, for piece boxes
    (P, n, 2 each); the last run of a route may be shorter. Reduced per coordinate plane (the families'
    points are plane-contiguous)."""
    first = np.arange(0, lo.shape[1], size)
    return (np.stack([np.minimum.reduceat(lo[..., d], first, axis=1).ravel() for d in (0, 1)], axis=1),
            np.stack([np.maximum.reduceat(hi[..., d], first, axis=1).ravel() for d in (0, 1)], axis=1))


def run_members(run: np.ndarray, other: np.ndarray, n: int, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (run, other) of :func:`run_boxes`' runs as pairs (flat piece index ``p * n + j``, other), one
    per piece of the run."""
    runs = -(-n // size)
    p, k = np.divmod(run, runs)
    j = (k * size)[:, None] + np.arange(size)
    keep = (j < n).ravel()
    return ((p * n)[:, None] + j).ravel()[keep], np.repeat(other, size)[keep]


def segment_boxes(a: np.ndarray, b: np.ndarray, grow: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``(lo, hi)`` (K, 2 each) of the segments a -> b (K, 2 each), grown by *grow* (K,) or a number."""
    grow = np.asarray(grow, dtype=float).reshape(-1, 1)
    return np.minimum(a, b) - grow, np.maximum(a, b) + grow


def scatter(shape: tuple[int, int, int], query: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
    """A bool array (P, m, n), True at (query // n, obstacle, query % n): pairs of flat sample (or segment)
    indices and obstacle indices back in the (P, m, n) layout."""
    P, m, n = shape
    out = np.zeros(P * m * n, dtype=bool)
    out[(query // n * m + obstacle) * n + query % n] = True
    return out.reshape(P, m, n)


#: The occupancy raster's cell is the median obstacle box extent over this, with at most _MAX_RASTER cells.
RASTER_DIVISIONS = 16
_MAX_RASTER = 1 << 20

#: Point tests of fewer points than this, before the raster exists, take the grid's pairs instead of building
#: it (a scenario's start and goal are tested when the problem is built: the raster would add its build time,
#: 25-40 ms at 100 obstacles and 0.4 s at 1,000, to every problem's fixed cost).
RASTER_MIN_POINTS = 4096

#: Which obstacles a raster cell may hold: none, or several (their boxes meet the cell); a cell that lies
#: inside one obstacle and meets no other box holds that obstacle's index (>= 0) instead.
_FREE, _MIXED = -1, -2


class Raster:
    """The point test's broad phase among many obstacles: a fine uniform grid over the obstacles' boxes whose
    cells are classified once, so that most points are decided by one lookup.

    Each (cell, obstacle) pair of a cell and an obstacle whose box meets it is classified by the backend's
    ``sides``: the cell lies wholly inside the obstacle (1), wholly outside it (-1), or either cannot be told
    (0: it holds a piece of the boundary). A cell is then *free* when every obstacle is outside it (its
    points are outside every obstacle), *inside* obstacle i when i holds it and every other obstacle is
    outside it, and *mixed* otherwise, with the obstacles not outside it listed (CSR arrays); only the points
    of mixed cells, along the obstacles' boundaries, get the exact test. Cells are grown by a rounding margin
    for the classification (a point that rounding puts in a neighbouring cell lies in the grown cell), and
    the grid has a ring of free cells around it into which points beyond it are clipped. Exact: the answers
    are the exact test's.

    The cell size is the median box extent / :data:`RASTER_DIVISIONS` (at most :data:`_MAX_RASTER` cells):
    at 100 obstacles some 5% of the points of random routes fall in mixed cells. Written by hand: shapely
    and fcl test points one geometry at a time, and a raster of the scene is what lets numpy decide a point
    by one gather.

    :param sides: ``sides(lo, hi, obstacle)``: for closed boxes lo-hi (K, 2 each), 1 where the box lies
        inside obstacle ``obstacle[k]`` (K,), -1 where it lies outside, 0 where it may meet the boundary or the
        backend cannot tell (the cell is then mixed, which is exact too).
    """

    def __init__(self, grid: BoxGrid, sides: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]) -> None:
        lo, hi = grid.lo, grid.hi
        eps = 1e-9 * (1.0 + float(max(np.abs(lo).max(), np.abs(hi).max())))
        self.origin = lo.min(axis=0) - eps
        span = hi.max(axis=0) + eps - self.origin
        extent = float(np.median((hi - lo).max(axis=1)))
        h = max(extent / RASTER_DIVISIONS, float(np.sqrt(span[0] * span[1] / _MAX_RASTER)), eps)
        self.h = h
        self.shape = np.maximum(np.ceil(span / h).astype(np.int64), 1)
        nx, ny = self.shape + 2  # with the ring of free cells
        first = np.floor((lo - eps - self.origin) / h).astype(np.int64) + 1
        last = np.floor((hi + eps - self.origin) / h).astype(np.int64) + 1
        first, last = np.clip(first, 1, self.shape), np.clip(last, 1, self.shape)
        wy = last[:, 1] - first[:, 1] + 1
        count = (last[:, 0] - first[:, 0] + 1) * wy
        box, k = ragged(np.zeros(len(lo), dtype=np.int64), count)
        cx, cy = first[box, 0] + k // wy[box], first[box, 1] + k % wy[box]
        cell = cx * ny + cy
        corner = self.origin + (np.column_stack([cx, cy]) - 1) * h
        side = sides(corner - eps, corner + h + eps, box)
        keep = side >= 0  # the pairs whose obstacle is not outside the cell
        cell, box, side = cell[keep], box[keep], side[keep]
        held = np.bincount(cell, minlength=nx * ny)
        self.status = np.where(held > 0, _MIXED, _FREE)
        alone = (side == 1) & (held[cell] == 1)
        self.status[cell[alone]] = box[alone]
        listed = self.status[cell] == _MIXED
        order = np.argsort(cell[listed], kind="stable")
        self.items = box[listed][order]
        self.start = np.searchsorted(cell[listed][order], np.arange(nx * ny + 1))
        self._ny = ny

    def classify(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For points (K, 2): ``(points inside one obstacle, that obstacle, point, obstacle)``, the last two the
        (point, obstacle) pairs of the mixed cells, for the exact test."""
        index = np.clip(np.floor((points - self.origin) / self.h), -1, self.shape).astype(np.int64)
        cell = index[:, 0] * self._ny + index[:, 1] + (self._ny + 1)  # one more cell each way: the free ring
        status = self.status[cell]
        full = (status >= 0).nonzero()[0]
        mixed = (status == _MIXED).nonzero()[0]
        first = self.start[cell[mixed]]
        row, item = ragged(first, self.start[cell[mixed] + 1] - first)
        return full, status[full], mixed[row], self.items[item]


def disc_sides(centre: np.ndarray, radius: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:class:`Raster`'s sides of closed boxes lo-hi (K, 2 each) and discs (centres (K, 2), radii (K,)):
    inside where the box's farthest corner from the centre is (a disc is convex), outside where its nearest
    point is farther than the radius."""
    far = np.maximum(np.abs(lo - centre), np.abs(hi - centre))
    near = np.maximum(np.maximum(lo - centre, centre - hi), 0.0)
    r2 = radius * radius
    return np.where((far * far).sum(axis=1) <= r2, 1, np.where((near * near).sum(axis=1) > r2, -1, 0))


def ring_sides(start: np.ndarray, vec: np.ndarray, first: np.ndarray, count: np.ndarray, lo: np.ndarray,
               hi: np.ndarray, corner_inside: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """:class:`Raster`'s sides of closed boxes lo-hi (K, 2 each) and closed regions bounded by rings of
    edges ``start[e] -> start[e] + vec[e]``, box k's ring being edges ``first[k]`` to ``first[k] + count[k]``:
    0 where an edge meets the box, else the side of its lower-left corner (``corner_inside``, the point test
    of the K corners): a box that meets no edge lies wholly on one side of the boundary. An edge meets the
    box where their boxes overlap and the box's corners are not all strictly on one side of the edge's line
    (the separating axes of a segment and a box)."""
    row, edge = ragged(first, count)
    p, v, blo, bhi = start[edge], vec[edge], lo[row], hi[row]
    q = p + v
    overlap = np.all((np.minimum(p, q) <= bhi) & (np.maximum(p, q) >= blo), axis=1)
    # the cross products of the edge with its start-to-corner vectors, at the four corners
    cx = np.stack([blo[:, 0], bhi[:, 0]], axis=1)[:, [0, 1, 0, 1]] - p[:, :1]
    cy = np.stack([blo[:, 1], bhi[:, 1]], axis=1)[:, [0, 0, 1, 1]] - p[:, 1:]
    cross = v[:, :1] * cy - v[:, 1:] * cx
    meets = overlap & ~((cross > 0.0).all(axis=1) | (cross < 0.0).all(axis=1))
    touched = np.zeros(len(lo), dtype=bool)
    touched[row[meets]] = True
    return np.where(touched, 0, np.where(corner_inside(lo), 1, -1))


def obstacle_boxes(obstacles: tuple[Obstacle, ...]) -> np.ndarray:
    """``(xmin, xmax, ymin, ymax)`` of each obstacle, shape (m, 4)."""
    return np.array([ob.bbox() for ob in obstacles], dtype=float).reshape(-1, 4)


class GridModel(CollisionModel):
    """A collision model whose point test runs on candidate (point, obstacle) pairs from a :class:`BoxGrid`
    over the obstacles' boxes. Subclasses set ``self._grid`` and implement :meth:`_contains`.

    ``within`` is ``pieces_violate`` with equal ends: for a point, "distance <= margin" is the continuous
    test's question, and the subclasses answer it behind the broad phase instead of measuring every distance.
    """

    _grid: BoxGrid

    def _contains(self, x: np.ndarray, y: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        """Whether point (x[k], y[k]) is inside obstacle ``obstacle[k]`` (boundary included), arrays (K,);
        only pairs whose point lies in the obstacle's box are asked."""
        raise NotImplementedError

    def _sides(self, lo: np.ndarray, hi: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        """:class:`Raster`'s classification of closed boxes lo-hi (K, 2 each) against obstacles ``obstacle``
        (K,): 1 inside, -1 outside, 0 where the box may meet the boundary; 0 throughout unless a subclass
        can tell."""
        return np.zeros(len(obstacle), dtype=np.int64)

    @functools.cached_property
    def _raster(self) -> Raster:
        """The point test's raster of the obstacles, built at the first point test among many of them."""
        return Raster(self._grid, self._sides)

    def inside_pairs(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(flat point index, obstacle)`` of every point (P, n, 2) inside an obstacle: the raster's inside
        cells, and the exact test on the pairs of its mixed cells whose point lies in the obstacle's box
        (for fewer than :data:`RASTER_MIN_POINTS` points before the raster is built: on the grid's pairs)."""
        flat = points.reshape(-1, 2)
        x, y = flat[:, 0], flat[:, 1]
        if "_raster" in self.__dict__ or len(flat) >= RASTER_MIN_POINTS:
            full, owner, query, obstacle = self._raster.classify(flat)
        else:
            full = owner = np.empty(0, dtype=np.int64)
            query, obstacle = self._grid.pairs(flat, flat)
        hit = self._inside_boxed(x[query], y[query], obstacle)
        return np.concatenate([full, query[hit]]), np.concatenate([owner, obstacle[hit]])

    def _inside_boxed(self, x: np.ndarray, y: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
        """:meth:`_contains` for any pairs (K,): False where the point is outside the obstacle's box, the
        obstacle's test where it is inside."""
        lo, hi = self._grid.lo[obstacle], self._grid.hi[obstacle]
        inside = (x >= lo[:, 0]) & (x <= hi[:, 0]) & (y >= lo[:, 1]) & (y <= hi[:, 1])
        boxed = inside.nonzero()[0]
        inside[boxed] = self._contains(x[boxed], y[boxed], obstacle[boxed])
        return inside

    def inside(self, points: np.ndarray) -> np.ndarray:
        """For at most :data:`BRUTE_MAX` obstacles, one obstacle at a time: its box over the coordinate planes,
        then its test on the points inside the box, written straight into the answer (the paper's "checking
        area"; pair lists cost more than they save there: 0.33 against 0.2 ms at the paper's setting). For
        more, the raster (:meth:`inside_pairs`)."""
        points = np.asarray(points, dtype=float)
        P, n = points.shape[:2]
        if self.n_obstacles > BRUTE_MAX:
            return scatter((P, self.n_obstacles, n), *self.inside_pairs(points))
        x, y = points[..., 0], points[..., 1]
        flat_x, flat_y = x.reshape(-1), y.reshape(-1)
        out = np.zeros((self.n_obstacles, P, n), dtype=bool)  # obstacle first: each one's rows contiguous
        for row, ((xmin, ymin), (xmax, ymax)) in enumerate(self._box_corners):
            box = x >= xmin
            box &= x <= xmax
            box &= y >= ymin
            box &= y <= ymax
            k = box.ravel().nonzero()[0]
            if k.size:
                out[row].reshape(-1)[k] = self._contains_one(row, flat_x[k], flat_y[k])
        return out.transpose(1, 0, 2)

    @functools.cached_property
    def _box_corners(self) -> list[tuple[list[float], list[float]]]:
        """The obstacles' boxes as Python numbers, ``((xmin, ymin), (xmax, ymax))`` each (the point test's
        loop compares arrays with them)."""
        return list(zip(self._grid.lo.tolist(), self._grid.hi.tolist()))

    def _contains_one(self, i: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """:meth:`_contains` for points that all meet obstacle *i*'s box; a subclass may answer faster."""
        return self._contains(x, y, np.full(x.shape, i))

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        P, N = np.shape(a)[:2]
        return scatter((P, self.n_obstacles, N), *self.pieces_violate_pairs(a, b, radius))

    def pieces_violate_pairs(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray]:
        """The subclasses find the pairs behind the broad phase; :meth:`pieces_violate` scatters them."""
        raise NotImplementedError

    def within(self, points: np.ndarray, margin: float) -> np.ndarray:
        if margin == 0.0:
            return self.inside(points)
        points = np.asarray(points, dtype=float)
        return self.pieces_violate(points, points, np.full(points.shape[0], float(margin)))


class Outlines:
    """Obstacles as exact planar shapes: circles as discs, everything else as a closed ring with a slack.

    Rectangles and polygons are their own ring (slack 0). Any other kind is its ``outline(tau)`` with
    tau = *relative_slack* times its bounding-box diagonal, or the absolute *slack* when given, and a distance
    to it is reported as ``max(0, d - tau)``: the ring's vertices lie on the boundary, so it strays from it
    by at most tau and the result stays a lower bound. An obstacle's holes (``interiors``) are rings too: its
    boundary is its outline's edges and its holes' (:meth:`edges`), and a distance to it is the smallest to
    any of them. The rings' edges and the discs are also kept as one
    flat array of *elements*, capsules ``start -> start + vec`` of radius ``radius`` (a disc: a capsule of
    length 0; an edge: radius 0), for :meth:`violations`.
    """

    def __init__(self, obstacles: tuple[Obstacle, ...], *, slack: float | None = None,
                 relative_slack: float = 0.0) -> None:
        self.n = m = len(obstacles)
        self.rings: list[np.ndarray | None] = []
        #: per obstacle, the rings of its holes (``Obstacle.interiors``), polygonized as its outline is
        self.holes: list[tuple[np.ndarray, ...]] = []
        self.slack = np.zeros(m)
        self.centre, self.radius = np.zeros((m, 2)), np.zeros(m)
        for i, ob in enumerate(obstacles):
            if isinstance(ob, Circle):
                self.rings.append(None)
                self.holes.append(())
                self.centre[i], self.radius[i] = ob.center, ob.radius
                continue
            if not isinstance(ob, (Rectangle, Polygon)):
                if slack is None:
                    xmin, xmax, ymin, ymax = ob.bbox()
                    self.slack[i] = relative_slack * float(np.hypot(xmax - xmin, ymax - ymin))
                else:
                    self.slack[i] = slack
            self.rings.append(np.asarray(ob.outline(self.slack[i]), dtype=float))
            self.holes.append(tuple(np.asarray(h, dtype=float) for h in ob.interiors(self.slack[i])))
        self.is_disc = np.array([r is None for r in self.rings], dtype=bool)
        discs = np.flatnonzero(self.is_disc)
        starts, vecs, owner = [self.centre[discs]], [np.zeros((len(discs), 2))], [discs]
        #: index of each obstacle's first element and its number of elements: a ring's edges follow in order,
        #: then the edges of each of its holes (a disc has one element)
        self.first = np.zeros(m, dtype=np.int64)
        self.count = np.ones(m, dtype=np.int64)
        self.first[discs] = np.arange(len(discs))
        count = len(discs)
        for i, ring in enumerate(self.rings):
            if ring is not None:
                self.first[i] = count
                for part in (ring, *self.holes[i]):
                    count += len(part)
                    starts.append(part)
                    vecs.append(np.roll(part, -1, axis=0) - part)
                    owner.append(np.full(len(part), i))
                self.count[i] = count - self.first[i]
        self.start, self.vec = np.concatenate(starts), np.concatenate(vecs)
        self.owner = np.concatenate(owner).astype(np.int64)
        self.reach = self.radius[self.owner] + self.slack[self.owner]  # radius is 0 but for discs
        lo, hi = segment_boxes(self.start, self.start + self.vec, self.reach)
        self.elements = BoxGrid(np.column_stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]]))

    def edges(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Obstacle *i*'s edges, its outline's and its holes', as their starts and ends (E, 2 each)."""
        k = slice(self.first[i], self.first[i] + self.count[i])
        return self.start[k], self.start[k] + self.vec[k]

    def distance(self, a: np.ndarray, b: np.ndarray, inside_a: np.ndarray,
                 ring_distance: Callable[..., np.ndarray] | None = None) -> np.ndarray:
        """Distances (P, m, N) from the segments a -> b (P, N, 2 each) to every obstacle: exact for discs and
        exact rings, a lower bound within 2 tau for the others. *inside_a* (P, m, N) says where a segment's
        start is inside an obstacle; *ring_distance* replaces :func:`~curveplan.geometry.segment_ring_distance`
        (same signature) when given. A loop over obstacles: every (segment, obstacle) pair is measured, so
        the loop's overhead is small beside the work."""
        from curveplan.plugin import segment_ring_distance

        ring_distance = ring_distance or segment_ring_distance
        same = a is b or (a.shape == b.shape and np.array_equal(a, b))
        ax, ay, bx, by = a[..., 0], a[..., 1], b[..., 0], b[..., 1]
        out = np.empty((a.shape[0], self.n, a.shape[1]))
        for i, ring in enumerate(self.rings):
            if ring is None:
                (cx, cy), r = self.centre[i], self.radius[i]
                d = np.sqrt(point_segment_distance2(cx, cy, ax, ay, bx - ax, by - ay)) - r
            else:  # the nearest of the outline and the holes' rings
                parts = [point_ring_distance(ax, ay, rg, inside_a[:, i]) if same
                         else ring_distance(ax, ay, bx, by, rg, inside_a[:, i]) for rg in (ring, *self.holes[i])]
                d = parts[0] if len(parts) == 1 else np.min(parts, axis=0)
            out[:, i] = np.maximum(np.where(inside_a[:, i], 0.0, d) - self.slack[i], 0.0)
        return out

    def violations(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(flat segment index, obstacle)`` pairs where a segment a -> b (K, 2 each) comes within
        ``radius`` (K,) of a disc or of a ring's edge, less the slack: candidates from the element grid,
        then the exact segment-to-segment distance. A segment wholly inside a ring touches no edge: the
        caller adds the segments whose start is inside (its point test)."""
        lo, hi = segment_boxes(a, b, radius)
        seg, el = self.elements.pairs(lo, hi)
        d, v, p = b[seg] - a[seg], self.vec[el], self.start[el]
        d2 = segment_segment_distance2(a[seg, 0], a[seg, 1], d[:, 0], d[:, 1], p[:, 0], p[:, 1], v[:, 0], v[:, 1])
        hit = d2 <= (radius[seg] + self.reach[el]) ** 2
        return seg[hit], self.owner[el[hit]]
