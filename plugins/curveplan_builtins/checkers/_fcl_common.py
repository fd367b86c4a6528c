"""What the ``fcl`` checker's 2-D model (:mod:`.fcl_checker`) and 3-D model (:mod:`._fcl3d`) share: the lazy
import of python-fcl and trimesh, and footprints cut into convex pieces extruded to solid prisms.

Two convex decompositions live in this folder, for two needs. :func:`convex_pieces` (here) gives pieces that
are solid for fcl's GJK: any cut will do, so it takes shapely's constrained Delaunay triangles, for a ring of
any size (an invalid one too, through ``make_valid``), and the ring itself when it is convex.
:func:`._convex.convex_parts` gives the analytic checker few parts for its half-plane tests (ear clipping,
then Hertel-Mehlhorn's merge), without shapely (the analytic compile is part of curveplan's fixed cost) and for
small polygons only (``_convex.MAX_DECOMPOSED`` vertices). Reuse this one where a library takes convex pieces
of any ring; reuse ``convex_parts`` where the number of parts is the cost and the polygons are small.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from curveplan import InapplicableError

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["import_fcl", "convex_pieces", "extruded"]


def import_fcl() -> tuple[Any, Any]:
    """``(fcl, trimesh.creation)``, imported when a model is built, so a broken install fails this backend only.

    :raises InapplicableError: either fails to import, saying what to install.
    """
    try:
        import fcl
        import trimesh.creation
    except Exception as err:  # a broken binary wheel raises more than ImportError
        raise InapplicableError(f"checker 'fcl' needs python-fcl>=0.7.0.11 and trimesh>=4, which failed to import "
                                f"({type(err).__name__}: {err}); install them or choose another checker.backend"
                                ) from err
    return fcl, trimesh.creation


def convex_pieces(ring: np.ndarray) -> list[np.ndarray]:
    """*ring* (V, 2) as convex rings: itself when convex, else its constrained Delaunay triangles (an invalid
    ring: those of its polygonal parts)."""
    import shapely  # imported when a model is built, as fcl and trimesh are, not when the plugin registers

    poly: BaseGeometry = shapely.Polygon(ring)
    if not poly.is_valid:  # its polygonal parts: make_valid may add collapsed lines or points, which hold nothing
        parts = [g for g in shapely.get_parts(shapely.get_parts(shapely.make_valid(poly)))
                 if isinstance(g, shapely.Polygon)]
        poly = parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)
    if isinstance(poly, shapely.Polygon) and abs(poly.convex_hull.area - poly.area) <= 1e-12 * max(poly.area, 1e-300):
        return [np.asarray(shapely.get_coordinates(poly.exterior)[:-1])]
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
    return [np.asarray(shapely.get_coordinates(t.exterior)[:-1]) for t in tris]


def extruded(creation: Any, piece: np.ndarray, height: float) -> tuple[np.ndarray, int, np.ndarray]:
    """A convex ring *piece* (k, 2) extruded from z = 0 to *height* by ``trimesh.creation.extrude_triangulation``
    (its fan of triangles): the prism's vertices (V, 3), its face count and its faces in ``fcl.Convex``'s flat
    form (3, i, j, l, 3, ...)."""
    k = len(piece)
    fan = np.column_stack([np.zeros(k - 2, dtype=int), np.arange(1, k - 1), np.arange(2, k)])
    mesh = creation.extrude_triangulation(piece, fan, height=height)
    faces = np.column_stack([np.full(len(mesh.faces), 3), mesh.faces]).ravel()
    return np.asarray(mesh.vertices, dtype=float), len(mesh.faces), faces
