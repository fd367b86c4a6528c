"""The ``fcl`` checker's 3-D model: solids as python-fcl objects in one broad-phase AABB tree.

Obstacles, built once per compile:

- box: an ``fcl.Box`` of its sizes, turned by its rotation about its centre; sphere: an ``fcl.Sphere``;
  cylinder: an ``fcl.Cylinder`` (fcl's axis is z) placed at the cylinder's mid-height;
- prism: its footprint cut into convex pieces (itself when convex, else constrained Delaunay triangles), each
  extruded between the heights to a solid ``fcl.Convex``;
- mesh, and any other solid through its ``mesh(tolerance / 4)``: an ``fcl.BVHModel`` of the triangles.

**Containment.** Box, Sphere, Cylinder and Convex are solid for fcl's GJK: a query object wholly inside one
collides. A BVHModel is a surface: a capsule that meets no triangle lies wholly outside or wholly inside
the closed mesh (LIBRARY-NOTES.md), so for the segments near a mesh whose capsules meet no triangle, one
end's containment decides, by trimesh's ray test (fcl has no point-in-mesh query); consecutive chords of a
route that all keep clear share that answer (:meth:`._fields.FieldModel.clear_inside`), so it costs one ray test
per run of clear chords, not per chord.

**The continuous test** (:meth:`Fcl3dModel.pieces_violate`): each chord an ``fcl.Capsule`` of the route's
radius (grown by the distance tolerance below and by 1e-9 of the scene's size for GJK), oriented along the
chord. Broad phase in numpy first (each chord's box grown by its radius against each obstacle's box, runs of
24 chords first, :func:`._fields.near_pairs`: exact, vectorized, and it leaves only the chords near an
obstacle); then the narrow phase, by default a loop over the (chord, obstacle) pairs that remain with one
reused capsule set to each chord (radius, length, rotation, translation) against that obstacle's pieces.
``batch=True`` does it the way fcl batches: the candidate chords' capsules in one query manager and a single
manager-vs-manager ``collide`` against the obstacles' tree, whose callback runs the narrow phase and records
the pairs that meet (python-fcl hands the callback fresh wrapper objects, so a chord is known by its
capsule's translation, its midpoint, and an obstacle piece by its transform; pairs whose key is shared are
redone one by one). Measured (benchmarks/checkers_3d.py, docs/checkers.md): the batch costs 9 to 12 us a
pair against 4.5 to 5 us for the loop, because python-fcl calls the callback from Python for every pair
anyway and each capsule must first be built as an object; the tree adds nothing once the numpy broad phase
has left only pairs whose boxes meet. So the loop is the default.

**Distances** (:meth:`Fcl3dModel.distance`, for clearance and verification) are not fcl's: python-fcl's
distances overshoot for Box/Convex pairs and are unreliable for meshes (LIBRARY-NOTES.md), and a distance
must never exceed the true one. They come from :class:`._fields.FieldModel`: the solids' own exact signed
distances where the kind has them (box, sphere, cylinder, prism), and for meshes the exact distance to the
surface (trimesh's face tree and closest points, :class:`._fields.MeshSurface`) with the ray test for
containment; within tolerance / 100 below the true distance. The capsules are grown by that much, so a chord
the continuous test passes also measures clear (what verification needs).

fcl objects do not pickle: a worker process compiles its own model from the scenario's plain data.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from curveplan import CollisionModel, Solid

from ..solids import Box, Cylinder, Prism, Sphere
from ._fcl_common import convex_pieces, extruded, import_fcl
from ._fields import FieldModel, MeshSurface, chain_inside, chord_links, near_pairs

#: The distance tolerance as a share of the checker's tolerance.
FIELD_SHARE = 0.01
#: The mesh tolerance of solids fcl takes by their mesh, as a share of the checker's tolerance.
MESH_SHARE = 0.25


def _frames(d: np.ndarray) -> np.ndarray:
    """Rotations (K, 3, 3) whose third column is the unit vector along each d (K, 3) (z where d is 0)."""
    length = np.sqrt((d * d).sum(axis=1))
    u = np.where(length[:, None] > 0.0, d / np.where(length > 0.0, length, 1.0)[:, None], [0.0, 0.0, 1.0])
    helper = np.where((np.abs(u[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    e1 = np.cross(helper, u)
    e1 /= np.sqrt((e1 * e1).sum(axis=1))[:, None]
    e2 = np.cross(u, e1)
    return np.stack([e1, e2, u], axis=2)


class Fcl3dModel(CollisionModel):
    """A 3-D scenario's solids as fcl primitives, convex prisms and BVH meshes in one manager.

    :param obstacles: the solids.
    :param tolerance: the checker's tolerance (the continuous test's tau).
    :param batch: the narrow phase as one manager-vs-manager collide (True) or a loop over pairs (False,
        the default: measured faster, see the module).
    """

    def __init__(self, obstacles: tuple[Solid, ...], tolerance: float, *, batch: bool = False) -> None:
        fcl, creation = import_fcl()
        self._fcl = fcl
        self.n_obstacles = len(obstacles)
        self.batch = batch
        self._pieces: list[list[Any]] = []
        self._keys: dict[bytes, list[tuple[int, Any]]] = {}
        surfaces: dict[int, MeshSurface] = {}
        contains, distances, signed = [], [], []
        for i, ob in enumerate(obstacles):
            # the built-in primitives by their classes (a plugin's kind of the same name is not one of them)
            if isinstance(ob, Box):
                from scipy.spatial.transform import Rotation

                lo, hi = np.asarray(ob.min, dtype=float), np.asarray(ob.max, dtype=float)
                R = Rotation.from_euler("xyz", ob.rotation, degrees=True).as_matrix()  # as solids.Box turns it
                geoms = [(fcl.Box(*(hi - lo)), R, (lo + hi) / 2.0)]
            elif isinstance(ob, Sphere):
                geoms = [(fcl.Sphere(float(ob.radius)), np.eye(3), np.asarray(ob.center, dtype=float))]
            elif isinstance(ob, Cylinder):
                middle = [ob.center[0], ob.center[1], (ob.zmin + ob.zmax) / 2.0]
                geoms = [(fcl.Cylinder(float(ob.radius), float(ob.zmax - ob.zmin)), np.eye(3), np.array(middle))]
            elif isinstance(ob, Prism):
                geoms = []
                for piece in convex_pieces(np.asarray(ob.vertices, dtype=float)):
                    verts, count, faces = extruded(creation, piece, float(ob.zmax - ob.zmin))
                    verts = verts + [0.0, 0.0, ob.zmin]
                    centre = (verts.min(axis=0) + verts.max(axis=0)) / 2.0
                    geoms.append((fcl.Convex(verts - centre, count, faces), np.eye(3), centre))
            else:
                vertices, faces = ob.mesh(MESH_SHARE * tolerance)
                vertices = np.asarray(vertices, dtype=float)
                centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0
                bvh = fcl.BVHModel()
                bvh.beginModel(len(vertices), len(faces))
                bvh.addSubModel(vertices - centre, np.asarray(faces, dtype=np.int64))
                bvh.endModel()
                geoms = [(bvh, np.eye(3), centre)]
                surfaces[i] = MeshSurface(vertices, faces)
            pieces = []
            for geom, R, t in geoms:
                obj = fcl.CollisionObject(geom, fcl.Transform(np.asarray(R, dtype=float), np.asarray(t, dtype=float)))
                self._keys.setdefault(self._key(obj), []).append((i, obj))
                pieces.append(obj)
            self._pieces.append(pieces)
            if i in surfaces:
                contains.append(surfaces[i].contains_rays)
                distances.append(surfaces[i].distance)
                signed.append(False)
            else:
                contains.append(ob.contains)
                distances.append(ob.signed_distance)
                signed.append(True)
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        objects = [p for pieces in self._pieces for p in pieces]
        if objects:
            self._manager.registerObjects(objects)
        self._manager.setup()
        self._surface = sorted(surfaces)  # the obstacles held as surfaces (BVH), whose containment is separate
        boxes = np.array([ob.bbox() for ob in obstacles], dtype=float).reshape(-1, 6)
        for i, s in surfaces.items():  # a mesh at the tolerance may stray beyond the kind's own box
            boxes[i] = np.concatenate([s.mesh.bounds[0], s.mesh.bounds[1]])[[0, 3, 1, 4, 2, 5]]
        self._field = FieldModel(boxes, contains, distances, FIELD_SHARE * tolerance, signed=signed)
        self.lo, self.hi = self._field.lo, self._field.hi
        self._grow = self._field.tolerance + 1e-9 * (1.0 + np.abs(boxes).max(initial=0.0))
        self._request = fcl.CollisionRequest()
        self._point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform())
        self._capsule = fcl.Capsule(0.0, 0.0)
        self._piece = fcl.CollisionObject(self._capsule, fcl.Transform())

    @staticmethod
    def _key(obj: Any) -> bytes:
        return obj.getTranslation().tobytes() + obj.getRotation().tobytes()

    # -- broad phase --------------------------------------------------------------------------------------

    def _near(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(item, obstacle)`` pairs of the boxes lo, hi (P, N, 3 each) that meet an obstacle's box, item the
        flat index p * N + j (:func:`._fields.near_pairs`: runs of boxes first, in numpy)."""
        return near_pairs(lo, hi, self.lo, self.hi)

    # -- inside -------------------------------------------------------------------------------------------

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Points in an obstacle's box: a reused ``fcl.Sphere(0)`` moved to each against the solid pieces.
        Against a mesh (a surface, which a point does not meet): :meth:`_inside_surface`."""
        fcl = self._fcl
        points = np.asarray(points, dtype=float)
        P, n = points.shape[:2]
        out = np.zeros((self.n_obstacles, P * n), dtype=bool)
        flat = points.reshape(-1, 3)
        q, i = self._near(points, points)
        for s in self._surface:
            pick = q[i == s]
            if pick.size:
                out[s] = self._inside_surface(s, points, pick)
        solid = ~np.isin(i, self._surface)
        point, request = self._point, self._request
        for k, j in zip(q[solid].tolist(), i[solid].tolist()):
            point.setTranslation(flat[k])
            for piece in self._pieces[j]:
                if fcl.collide(point, piece, request, fcl.CollisionResult()):
                    out[j, k] = True
                    break
        return out.reshape(self.n_obstacles, P, n).transpose(1, 0, 2)

    def _inside_surface(self, s: int, points: np.ndarray, near: np.ndarray) -> np.ndarray:
        """(P * n,) which points (P, n, 3) lie inside mesh obstacle s, given those in its box (*near*, flat).

        fcl decides which chords between consecutive samples cross the surface (a capsule of radius 0, grown
        by GJK's tolerance, against the BVH model: a few microseconds each, for the chords with an end in the
        box); the samples joined by chords that do not cross lie on one side, so a run of them that reaches a
        sample outside the box is outside, and any other run takes one ray test of its first sample
        (trimesh's, 0.2 ms or more a point: so the ray test is paid per crossing, not per sample)."""
        flat = points.reshape(-1, 3)
        grow = np.full(flat.shape[0], self._grow)
        return chain_inside(points, near, lambda q: self._collide_loop(flat, np.roll(flat, -1, axis=0), grow, q,
                                                                      np.full(q.size, s)),
                            lambda p: self._field.holds(s, p))

    # -- distance -----------------------------------------------------------------------------------------

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return self._field.distance(np.asarray(a, dtype=float), np.asarray(b, dtype=float))

    # -- the continuous test ------------------------------------------------------------------------------

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        P, N = a.shape[:2]
        out = np.zeros((self.n_obstacles, P * N), dtype=bool)
        if self.n_obstacles == 0 or N == 0:
            return out.reshape(self.n_obstacles, P, N).transpose(1, 0, 2)
        fa, fb = a.reshape(-1, 3), b.reshape(-1, 3)
        grow = np.repeat(np.asarray(radius, dtype=float).reshape(-1) + self._grow, N)
        g = grow.reshape(P, N, 1)
        seg, obstacle = self._near(np.minimum(a, b) - g, np.maximum(a, b) + g)
        if seg.size:
            hit = self._collide_batch(fa, fb, grow, seg, obstacle) if self.batch else \
                self._collide_loop(fa, fb, grow, seg, obstacle)
            out[obstacle[hit], seg[hit]] = True
        link = None
        for s in self._surface:  # capsules wholly inside a closed mesh meet no triangle
            near = np.unique(seg[obstacle == s])
            if not near.size:
                continue
            if link is None:
                link = chord_links(a, b)
            out[s, self._field.clear_inside(s, a, link, near, out[s, near])] = True
        return out.reshape(self.n_obstacles, P, N).transpose(1, 0, 2)

    @staticmethod
    def _capsules(fa: np.ndarray, fb: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = fb[seg] - fa[seg]
        return np.sqrt((d * d).sum(axis=1)), _frames(d), (fa[seg] + fb[seg]) / 2.0

    def _collide_loop(self, fa: np.ndarray, fb: np.ndarray, grow: np.ndarray, seg: np.ndarray,
                      obstacle: np.ndarray) -> np.ndarray:
        """Per (chord, obstacle) pair: one reused capsule set to the chord, against the obstacle's pieces."""
        fcl = self._fcl
        length, rotation, centre = self._capsules(fa, fb, seg)
        capsule, piece_object, request = self._capsule, self._piece, self._request
        hit = np.zeros(seg.size, dtype=bool)
        for k, (q, i) in enumerate(zip(seg.tolist(), obstacle.tolist())):
            capsule.radius, capsule.lz = grow[q], length[k]
            piece_object.setRotation(rotation[k])
            piece_object.setTranslation(centre[k])
            for piece in self._pieces[i]:
                if fcl.collide(piece_object, piece, request, fcl.CollisionResult()):
                    hit[k] = True
                    break
        return hit

    def _collide_batch(self, fa: np.ndarray, fb: np.ndarray, grow: np.ndarray, seg: np.ndarray,
                       obstacle: np.ndarray) -> np.ndarray:
        """The candidate chords' capsules in one query manager, collided with the obstacles' tree at once."""
        fcl = self._fcl
        chords = np.unique(seg)
        length, rotation, centre = self._capsules(fa, fb, chords)
        objects: list[Any] = []
        index: dict[bytes, list[int]] = {}  # a capsule's centre -> the chords whose capsule is centred there
        for k, q in enumerate(chords.tolist()):
            obj = fcl.CollisionObject(fcl.Capsule(float(grow[q]), float(length[k])),
                                      fcl.Transform(rotation[k], centre[k]))
            index.setdefault(obj.getTranslation().tobytes(), []).append(q)
            objects.append(obj)
        query = fcl.DynamicAABBTreeCollisionManager()
        query.registerObjects(objects)
        query.setup()
        found: set[tuple[int, int]] = set()
        redo: set[int] = set()
        keys, request = self._keys, self._request

        def meet(o1: Any, o2: Any, _: Any) -> bool:
            pieces = keys.get(self._key(o1))
            chord_key = o2.getTranslation().tobytes()
            if pieces is None:  # the managers handed the pair the other way round
                pieces, chord_key = keys.get(self._key(o2)), o1.getTranslation().tobytes()
            assert pieces is not None  # one of the pair is an obstacle's piece, keyed in self._keys
            chords_there = index[chord_key]
            if len(chords_there) > 1 or len(pieces) > 1:  # which chord or piece met is unknown: redo them
                redo.update(chords_there)
                return False
            q, i = chords_there[0], pieces[0][0]
            if (q, i) not in found and fcl.collide(o1, o2, request, fcl.CollisionResult()):
                found.add((q, i))
            return False

        self._manager.collide(query, None, meet)
        pairs = seg * self.n_obstacles + obstacle
        hit = np.isin(pairs, np.array([q * self.n_obstacles + i for q, i in found], dtype=np.int64))
        if redo:
            again = np.flatnonzero(np.isin(seg, np.array(sorted(redo), dtype=np.int64)))
            hit[again] = self._collide_loop(fa, fb, grow, seg[again], obstacle[again])
        return hit
