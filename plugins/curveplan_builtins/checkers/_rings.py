"""The point test and the raster's sides of polygons with many edges or with holes (a map's blocked
components: hundreds of edges each, courtyards inside), for the analytic checker.

:class:`BandedCrossing` is the even-odd crossing-number test with the obstacle's edges (its outline's and its
holes') binned into horizontal bands: a horizontal ray from a point can only cross an edge whose y-range holds
the point's y, so each point meets the edges of its own band only, a handful, instead of all of them (one
numpy pass per edge cost 60 ms a route against 800 edges). :func:`edge_sides` classifies the raster's cells
against such obstacles with the edges near each cell only (the element grid of :class:`._broad.Outlines`),
where :func:`._broad.ring_sides` would pair every cell with every edge of the obstacle (cells x edges rows:
gigabytes for a map's components).

Written by hand for the reasons the analytic checker gives (no shapely in its compile; whole arrays at once).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from curveplan.plugin import crossing_step

from ._broad import Outlines, ragged, ring_sides

#: At most this many (point, edge) rows per numpy pass of :class:`BandedCrossing`.
_ROWS = 1 << 20


class BandedCrossing:
    """The crossing-number test of the closed region bounded by the edges ``p[e] -> q[e]`` (E, 2 each: an
    outline's and its holes' together; the even-odd rule makes a hole's inside free), by horizontal bands.

    The edges' y-span is cut into about E / 4 bands of equal height; each edge is listed in every band its
    y-range meets (CSR arrays). A point is tested against its band's edges only: every edge its horizontal ray
    can cross (the edge's y-range holds the point's y) or that can hold it (on-edge points are inside) meets
    the point's band, since the band of a y coordinate, ``floor((y - y0) / h)``, is monotone in y. Exact: the
    same crossings as the test over all edges.
    """

    def __init__(self, p: np.ndarray, q: np.ndarray) -> None:
        self.p, self.q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
        ylo, yhi = np.minimum(self.p[:, 1], self.q[:, 1]), np.maximum(self.p[:, 1], self.q[:, 1])
        self.y0 = float(ylo.min())
        span = float(yhi.max()) - self.y0
        self.n = int(np.clip(len(self.p) // 4, 1, 1 << 16))
        self.h = span / self.n if span > 0.0 else 1.0
        b0, b1 = self._band(ylo), self._band(yhi)
        edge, band = ragged(b0, b1 - b0 + 1)
        order = np.argsort(band, kind="stable")
        self.items = edge[order]
        self.start = np.searchsorted(band[order], np.arange(self.n + 1))

    def _band(self, y: np.ndarray) -> np.ndarray:
        return np.clip(np.floor((y - self.y0) / self.h), 0, self.n - 1).astype(np.int64)

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether the points (x, y) (arrays of one shape) are in the region, boundary included."""
        shape = np.broadcast(x, y).shape
        x, y = (np.ravel(v) for v in np.broadcast_arrays(x, y))
        band = self._band(y)
        first = self.start[band]
        count = self.start[band + 1] - first
        out = np.zeros(x.size, dtype=bool)
        ends = np.cumsum(count)
        lo = 0
        while lo < x.size:  # chunks of points of at most _ROWS rows (one point's band at least)
            hi = max(int(np.searchsorted(ends, (ends[lo - 1] if lo else 0) + _ROWS, side="right")), lo + 1)
            row, item = ragged(first[lo:hi], count[lo:hi])
            e = self.items[item]
            p, q = self.p[e], self.q[e]
            crosses, on = crossing_step(x[lo:hi][row], y[lo:hi][row], p[:, 0], p[:, 1], q[:, 0], q[:, 1])
            n = hi - lo
            odd = np.bincount(row, weights=crosses, minlength=n).astype(np.int64) % 2 == 1
            out[lo:hi] = odd | (np.bincount(row, weights=on, minlength=n) > 0)
            lo = hi
        return out.reshape(shape)


def edge_sides(outlines: Outlines, lo: np.ndarray, hi: np.ndarray, obstacle: np.ndarray,
               corner_inside: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """:class:`._broad.Raster`'s sides of closed boxes lo-hi (K, 2 each) against obstacles ``obstacle`` (K,)
    whose rings are exact: :func:`._broad.ring_sides` on the edges of each box's obstacle that the element grid
    finds near the box (their grown boxes meet), not on all of them. A box that meets none of its obstacle's
    edges lies on one side of its boundary, which the point test of its lower-left corner tells
    (*corner_inside*, for the K corners)."""
    box, element = outlines.elements.pairs(lo, hi)
    own = outlines.owner[element] == obstacle[box]
    box, element = box[own], element[own]
    order = np.argsort(box, kind="stable")
    box, element = box[order], element[order]
    count = np.bincount(box, minlength=len(lo))
    return ring_sides(outlines.start[element], outlines.vec[element], np.cumsum(count) - count, count, lo, hi,
                      corner_inside)
