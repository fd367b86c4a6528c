"""Plugin: the ``fcl`` checker, obstacles as python-fcl collision objects in a broad-phase AABB tree.

Obstacles, built once per compile (python-fcl and trimesh are imported there, lazily, so a broken install
fails only this backend, with an :class:`~curveplan.InapplicableError` that says what to install):

- rectangle: an ``fcl.Box``; circle: an ``fcl.Cylinder`` (the exact disc, no polygon);
- polygon, and any other kind through its ``outline(tolerance)``: convex pieces extruded to prisms (numpy,
  :func:`_prism`) and held as solid ``fcl.Convex`` objects. A convex ring is one
  piece; a non-convex one is split by ``shapely.constrained_delaunay_triangles`` into triangles. **Why:** a
  closed non-convex *mesh* (BVHModel) collides by its surface only, so a point or a short segment wholly
  inside it is never reported; convex primitives are solid for fcl's GJK, so containment is handled. A
  polygon with holes (``interiors``) is cut into the constrained Delaunay triangles of the polygon with its
  holes, which cover the polygon and leave the holes out.

All pieces live in one ``DynamicAABBTreeCollisionManager``. Prisms span z in [-H, H] around a z-offset
that encodes their obstacle's index (python-fcl hands callbacks fresh wrapper objects, so identity cannot
be used); every query object sits at z close to 0, inside every prism.

Query form of :meth:`FclModel.inside` (measured, docs/checkers.md): python-fcl costs about 1.8 us to build
an object and 0.7 us per narrow-phase call from Python, so one fcl object per curve point (1.4 million for
a population of 2,000 x 700) costs seconds per generation. Instead each route's samples are cut into
chunks of :data:`CHUNK` consecutive points; each chunk becomes one flat ``fcl.Box`` (its bounding box), and
a single manager-vs-manager ``collide`` finds the (chunk, obstacle) pairs that meet. Only the points of
those chunks (the ones near an obstacle) are tested one by one, with one reused ``fcl.Sphere(0)`` moved by
``setTranslation`` against that obstacle's pieces. A chunk box contains its points, so a chunk that meets
no obstacle has no point inside one: the cull is exact, not a heuristic. Points exactly on a boundary
(within fcl's GJK tolerance) may come out either way.

:meth:`FclModel.pieces_violate` (the continuous test) is what fcl is made for: each segment a capsule of the
route's radius against the solid pieces, behind the same run-box broad phase.

:meth:`FclModel.distance` uses fcl for containment only and measures in closed form (shared with the
analytic checker, :class:`._broad.Outlines`). python-fcl 0.7.0.11's
GJK distance overshoots for ``Box``/``Convex`` pairs (by up to 1.1 units for thin segment boxes on a 10-unit
scene, measured here), which would break the contract that a distance is never larger than the true one; so
the distance is 0 where fcl finds the segment's start inside (the inside query above) or where the segment
crosses the obstacle's outline, and otherwise the exact segment-to-outline distance (numpy, vectorized over
all segments; for a polygonized curved kind less the tolerance). Circles use ``max(0, |c - seg| - R)``.

fcl objects do not pickle: a worker process compiles its own model from the scenario's plain data.

In 3-D the checker compiles :class:`._fcl3d.Fcl3dModel` (boxes, spheres, cylinders as fcl shapes, prisms as
convex pieces, meshes as BVH models; capsules for the continuous test; see that module).
"""

from __future__ import annotations

from typing import Any, ClassVar, cast

import numpy as np

import curveplan
from curveplan import Checker, Circle, CollisionModel, Obstacle, Polygon, Rectangle, Scenario, Solid
from curveplan.plugin import ToleranceOptions

from ._broad import Outlines, obstacle_boxes, run_boxes, run_members
from ._fcl_common import convex_pieces, import_fcl

#: Consecutive curve samples per broad-phase chunk box in :meth:`FclModel.inside`.
CHUNK = 24

_CHUNK_Z = 2.0**-30  # z-offset step that numbers the chunk boxes (exactly decodable, far below any prism)
_PIECE_Z = 2.0**-20  # z-offset step that numbers an obstacle's pieces after its index + 1 (exactly decodable)


def _holed_pieces(ring: np.ndarray, holes: tuple[np.ndarray, ...]) -> list[np.ndarray]:
    """The polygon *ring* (V, 2) less its *holes* as convex rings: shapely's constrained Delaunay triangles of
    the polygon with holes (their union is the polygon; none lies in a hole)."""
    import shapely  # imported when a model is built, as fcl and trimesh are, not when the plugin registers

    triangles = shapely.get_parts(shapely.constrained_delaunay_triangles(shapely.Polygon(ring, holes)))
    return [np.asarray(shapely.get_coordinates(t.exterior)[:-1]) for t in triangles]


def _prism(piece: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """The convex polygon *piece* (k, 2) extruded to z in [-half, half]: vertices (2k, 3), the bottom ring then
    the top one, and outward triangles (4k - 4, 3). Built with numpy rather than trimesh's
    ``extrude_triangulation``, which cost 5 ms a piece: 26 s for the 4,844 triangles of a 256 x 256 street map's
    components."""
    x, y = piece[:, 0], piece[:, 1]
    if float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) < 0.0:  # clockwise: turn it round
        piece = piece[::-1]
    k = len(piece)
    verts = np.vstack([np.column_stack([piece, np.full(k, -half)]), np.column_stack([piece, np.full(k, half)])])
    j = np.arange(1, k - 1)
    i, n = np.arange(k), np.roll(np.arange(k), -1)
    faces = np.vstack([np.column_stack([np.zeros(k - 2, dtype=int), j + 1, j]),  # bottom, facing down
                       np.column_stack([np.full(k - 2, k), k + j, k + j + 1]),  # top, facing up
                       np.column_stack([i, n, k + n]), np.column_stack([i, k + n, k + i])])  # the sides
    return verts, faces


class FclModel(CollisionModel):
    """A scenario's obstacles as fcl primitives and convex prisms in one broad-phase manager."""

    def __init__(self, obstacles: tuple[Obstacle, ...], tolerance: float) -> None:
        fcl, _ = import_fcl()
        self._fcl = fcl
        self.n_obstacles = m = len(obstacles)
        self.tolerance = tolerance
        half = float(m + 2)  # prism half-height: covers z = 0 from every obstacle's z-offset i + 1
        self._pieces: list[list[Any]] = []
        objects = []
        boxes: list[np.ndarray] = []  # each piece's (xmin, xmax, ymin, ymax)
        for i, ob in enumerate(obstacles):
            z = float(i + 1)
            geoms: list[tuple[Any, tuple[float, ...]]]  # (fcl geometry, its centre (x, y))
            if isinstance(ob, Rectangle):
                (a, b), (c, d) = ob.x, ob.y
                geoms = [(fcl.Box(b - a, d - c, 2.0 * half), ((a + b) / 2.0, (c + d) / 2.0))]
                boxes.append(np.array([ob.bbox()]))
            elif isinstance(ob, Circle):
                geoms = [(fcl.Cylinder(ob.radius, 2.0 * half), tuple(ob.center))]
                boxes.append(np.array([ob.bbox()]))
            else:
                ring = np.asarray(ob.vertices if isinstance(ob, Polygon) else ob.outline(tolerance), dtype=float)
                holes = ob.interiors(0.0 if isinstance(ob, Polygon) else tolerance)
                geoms = []
                for piece in _holed_pieces(ring, holes) if holes else convex_pieces(ring):
                    verts, faces = _prism(piece, half)
                    listed = np.column_stack([np.full(len(faces), 3), faces]).ravel()
                    geoms.append((fcl.Convex(verts, len(faces), listed), (0.0, 0.0)))
                    boxes.append(np.array([[piece[:, 0].min(), piece[:, 0].max(), piece[:, 1].min(),
                                            piece[:, 1].max()]]))
            assert len(geoms) * _PIECE_Z < 1.0  # the pieces' numbers stay below the next obstacle's z
            pieces = [fcl.CollisionObject(g, fcl.Transform(np.array([cx, cy, z + j * _PIECE_Z])))
                      for j, (g, (cx, cy)) in enumerate(geoms)]
            self._pieces.append(pieces)
            objects.extend(pieces)
        #: every piece in one list, with its obstacle, its box, and each obstacle's first piece
        self._objects = objects
        self._owner = np.repeat(np.arange(m), [len(p) for p in self._pieces]).astype(np.int64)
        self._piece_boxes = np.concatenate(boxes) if boxes else np.empty((0, 4))
        self._first_piece = np.concatenate([[0], np.cumsum([len(p) for p in self._pieces])]).astype(np.int64)
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if objects:
            self._manager.registerObjects(objects)
        self._manager.setup()
        self._point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform())
        self._capsule = fcl.Capsule(0.0, 0.0)
        self._piece = fcl.CollisionObject(self._capsule, fcl.Transform())
        self._request = fcl.CollisionRequest()
        self._outlines = Outlines(obstacles, slack=tolerance)
        self._boxes = obstacle_boxes(obstacles)
        # capsules are grown by the outline tolerance (inscribed prisms) and 1e-9 of the scene's size (GJK)
        self._grow = float(self._outlines.slack.max(initial=0.0)) + 1e-9 * (1.0 + np.abs(self._boxes).max(initial=0.0))

    def _box_pairs(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(box, piece)`` index arrays of the flat boxes ``lo``-``hi`` (K, 2 each) and the obstacles' pieces
        (indices into :attr:`_objects`) that meet: all boxes in one query manager, one manager-vs-manager
        ``collide``, and a narrow-phase ``collide`` per pair whose AABBs overlap. Box k sits at
        z = k * _CHUNK_Z, piece j of obstacle i at z = i + 1 + j * _PIECE_Z, which number them. Pairs name
        pieces, not obstacles, so that the narrow phase after asks only the pieces near a box (a map's
        component is hundreds of triangles)."""
        fcl = self._fcl
        centre, size = (lo + hi) / 2.0, hi - lo
        query = fcl.DynamicAABBTreeCollisionManager()
        query.registerObjects([
            fcl.CollisionObject(fcl.Box(w, h, 0.0), fcl.Transform(np.array([cx, cy, k * _CHUNK_Z])))
            for k, ((cx, cy), (w, h)) in enumerate(zip(centre.tolist(), size.tolist()))])
        query.setup()
        pairs: set[tuple[int, int]] = set()
        request, first = self._request, self._first_piece

        def meet(o1: Any, o2: Any, _: Any) -> bool:
            z1, z2 = o1.getTranslation()[2], o2.getTranslation()[2]
            piece, box = (z1, z2) if z1 > 0.5 else (z2, z1)
            i = int(piece)  # obstacle i - 1; the fraction numbers its piece
            key = (int(round(box / _CHUNK_Z)), int(first[i - 1]) + int(round((piece - i) / _PIECE_Z)))
            if key not in pairs and fcl.collide(o1, o2, request, fcl.CollisionResult()):
                pairs.add(key)
            return False

        self._manager.collide(query, None, meet)
        found = np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)
        return found[:, 0], found[:, 1]

    # -- inside -------------------------------------------------------------------------------------------

    def inside(self, points: np.ndarray) -> np.ndarray:
        fcl = self._fcl
        points = np.asarray(points, dtype=float)
        P, n = points.shape[:2]
        out = np.zeros((P, self.n_obstacles, n), dtype=bool)
        if self.n_obstacles == 0 or n == 0:
            return out
        # Broad phase: one flat box per chunk of CHUNK consecutive samples; then the chunks' points, each with
        # the pieces whose box holds it.
        chunk, piece = self._box_pairs(*run_boxes(points, points, CHUNK))
        flat, piece = run_members(chunk, piece, n, CHUNK)
        xy = points.reshape(-1, 2)
        box, p = self._piece_boxes[piece], xy[flat]
        held = (p[:, 0] >= box[:, 0]) & (p[:, 0] <= box[:, 1]) & (p[:, 1] >= box[:, 2]) & (p[:, 1] <= box[:, 3])
        flat, piece = flat[held], piece[held]
        # Narrow phase: one reused point object, moved to each candidate point, against each candidate piece.
        point, translation, request, objects = self._point, np.zeros(3), self._request, self._objects
        hit = out.reshape(-1)  # (P, m, n) flat: p * m * n + i * n + j
        where = (flat // n * self.n_obstacles + self._owner[piece]) * n + flat % n
        for q, k, at in zip(flat.tolist(), piece.tolist(), where.tolist()):
            if hit[at]:
                continue
            translation[0], translation[1] = xy[q]
            point.setTranslation(translation)
            hit[at] = fcl.collide(point, objects[k], request, fcl.CollisionResult())
        return out

    # -- distance -----------------------------------------------------------------------------------------

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return self._outlines.distance(a, b, self.inside(a))

    # -- the continuous test ------------------------------------------------------------------------------

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """Each segment as an ``fcl.Capsule`` of the route's radius against the obstacles' solid pieces.

        Broad phase as for :meth:`inside`: one flat box per run of CHUNK segments, grown by the radius, in
        one manager-vs-manager query; then numpy drops the segments of a meeting run whose own grown box
        misses the piece's box. Narrow phase: one reused capsule (radius, length, rotation and translation
        set per segment) collided with the pieces left. The pieces are solid (Box, Cylinder, Convex),
        so a segment wholly inside an obstacle collides. The capsule is grown by the outline tolerance where
        the scene has polygonized kinds (their prisms are inscribed), and by 1e-9 of the scene's size for
        GJK's own tolerance: True up to that beyond the radius, never False within it.
        """
        fcl = self._fcl
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        P, N = a.shape[:2]
        out = np.zeros((P, self.n_obstacles, N), dtype=bool)
        if self.n_obstacles == 0 or N == 0:
            return out
        grow = np.broadcast_to(np.asarray(radius, dtype=float).reshape(P, 1) + self._grow, (P, N))
        lo, hi = np.minimum(a, b) - grow[..., None], np.maximum(a, b) + grow[..., None]
        run, piece = self._box_pairs(*run_boxes(lo, hi, CHUNK))
        seg, piece = run_members(run, piece, N, CHUNK)
        box = self._piece_boxes[piece]
        lo, hi = lo.reshape(-1, 2)[seg], hi.reshape(-1, 2)[seg]
        meet = (lo[:, 0] <= box[:, 1]) & (hi[:, 0] >= box[:, 0]) & (lo[:, 1] <= box[:, 3]) & (hi[:, 1] >= box[:, 2])
        seg, piece = seg[meet], piece[meet]
        # per candidate: capsule length, rotation taking its z axis to the segment, centre (numpy, at once)
        start, end = a.reshape(-1, 2)[seg], b.reshape(-1, 2)[seg]
        d = end - start
        length = np.hypot(d[:, 0], d[:, 1])
        ux = np.where(length > 0.0, d[:, 0] / np.where(length > 0.0, length, 1.0), 1.0)
        uy = np.where(length > 0.0, d[:, 1] / np.where(length > 0.0, length, 1.0), 0.0)
        zero = np.zeros_like(ux)
        rotation = np.stack([zero, -uy, ux, zero, ux, uy, -np.ones_like(ux), zero, zero], axis=1).reshape(-1, 3, 3)
        centre = np.column_stack([(start + end) / 2.0, zero])
        capsule, piece_object, request, objects = self._capsule, self._piece, self._request, self._objects
        hit = out.reshape(-1)  # (P, m, N) flat
        where = (seg // N * self.n_obstacles + self._owner[piece]) * N + seg % N
        for k, (q, j, at) in enumerate(zip(seg.tolist(), piece.tolist(), where.tolist())):
            if hit[at]:
                continue
            capsule.radius, capsule.lz = grow.flat[q], length[k]
            piece_object.setRotation(rotation[k])
            piece_object.setTranslation(centre[k])
            hit[at] = fcl.collide(piece_object, objects[j], request, fcl.CollisionResult())
        return out


class FclChecker(Checker):
    """Obstacles as python-fcl primitives and convex prisms in a DynamicAABBTreeCollisionManager.

    :cvar kinds: the kinds with a special case (Box, Cylinder, convex pieces of the polygon). Every other kind
        whose record implements ``outline(tolerance)`` is accepted too, as convex pieces of its polygonized
        outline; a kind without an outline is refused by name at compile.
    """

    name = "fcl"
    description = ("python-fcl broad-phase AABB tree: boxes, cylinders, convex prisms (2-D, any kind with an outline); "
                   "in 3-D fcl shapes, convex prisms and BVH meshes")
    #: distributions this checker imports, whose versions a result records when it is used.
    dependencies: ClassVar[tuple[str, ...]] = ("python-fcl", "trimesh")
    kinds: ClassVar[tuple[str, ...]] = ("rectangle", "circle", "polygon")

    accepts_outlines = True
    dims = (2, 3)
    accepts_meshes = True
    Options = ToleranceOptions

    def _compile(self, scenario: Scenario) -> CollisionModel:
        if scenario.dim == 3:
            from ._fcl3d import Fcl3dModel

            solids = cast(tuple[Solid, ...], scenario.obstacles)  # the kinds of 3-D scenarios derive from Solid
            return Fcl3dModel(solids, self.options.resolve(scenario.extent))
        return FclModel(scenario.obstacles, self.options.outline_tolerance(scenario.extent))


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [FclChecker]


__all__ = ["FclChecker", "FclModel"]
