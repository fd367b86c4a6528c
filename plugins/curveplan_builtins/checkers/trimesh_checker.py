"""Plugin: the ``trimesh`` checker, every solid by its triangle mesh, queried with trimesh; 3-D only.

The independent reference of the 3-D tests: it uses no obstacle's exact formulas, only each solid's
``mesh(tolerance)``, a closed mesh that contains the solid (circumscribed for the curved primitives, exact for
polyhedra and mesh files):

- inside: trimesh's ray test (``Trimesh.contains``; it uses embree by itself when embreex is installed, which
  curveplan does not require), for the points inside the obstacle's bounding box only, and of those once per
  run of consecutive samples whose chords keep clear of the surface (:func:`._fields.chain_inside`; the
  chords by bisection on the surface distance): a ray test costs 0.2 ms or more a point.
- distance to the surface: exact, from trimesh's r-tree of the faces and its vectorized closest point on a
  triangle (:class:`._fields.MeshSurface`, faster than ``trimesh.proximity.signed_distance``, which loops over
  points in Python and answered 20,000 points on 1,280 faces in 2 to 8 s here). The sign is not asked of
  trimesh per point: :class:`._fields.FieldModel` bisects segments on the unsigned distance, and a segment that
  keeps clear of the surface gets one ray test of its first end (inside or outside as a whole).

Tolerances, with tau the checker's ``tolerance`` (default 1e-4 of the extent; it is also the continuous test's
tolerance): each solid is meshed at tau / 4 and the bisection runs to tau / 100, so :meth:`pieces_violate` says
True at most tau / 4 + tau / 100 beyond the radius (within the tau / 2 the test leaves to its backend), never
False within it; distances are never above the true ones (the mesh contains the solid) and at most that much
below. The stray of each primitive's mesh is measured at compile (the largest signed distance of its vertices,
which for the convex primitives bounds the whole mesh) and must stay within tau / 4.

It is slow (tens of microseconds per point query near a mesh): a reference, not a production backend.
"""

from __future__ import annotations

from typing import ClassVar, cast

import numpy as np

import curveplan
from curveplan import Checker, InapplicableError, Scenario, Solid
from curveplan.plugin import ToleranceOptions

from ._fields import FieldModel, MeshSurface

#: The mesh tolerance as a share of the checker's tolerance.
MESH_SHARE = 0.25
#: The bisection tolerance as a share of the checker's tolerance.
FIELD_SHARE = 0.01


class TrimeshModel(FieldModel):
    """A 3-D scenario's solids as closed meshes (:class:`._fields.MeshSurface`) in a :class:`FieldModel`.

    :ivar slack: how far beyond the radius :meth:`pieces_violate` may say True (mesh stray + bisection).
    :ivar surfaces: the meshes, in the scenario's order.
    """

    def __init__(self, obstacles: tuple[Solid, ...], tolerance: float) -> None:
        mesh_tolerance = MESH_SHARE * tolerance
        self.surfaces = []
        stray = 0.0
        for i, ob in enumerate(obstacles):
            vertices, faces = ob.mesh(mesh_tolerance)
            surface = MeshSurface(vertices, faces)
            if not surface.mesh.is_watertight:
                raise InapplicableError(f"checker 'trimesh': the mesh of scenario.obstacles[{i}] ({ob.name}) is not "
                                        "watertight, so inside cannot be decided")
            if ob.has_exact():
                v = np.asarray(vertices, dtype=float)
                stray = max(stray, float(np.max(ob.signed_distance(v[:, 0], v[:, 1], v[:, 2]))))
            self.surfaces.append(surface)
        if stray > mesh_tolerance * (1.0 + 1e-6):
            raise InapplicableError(f"checker 'trimesh': a solid's mesh strays {stray:.3g} from it, more than "
                                    f"{mesh_tolerance:.3g}; raise checker.tolerance")
        boxes = np.array([np.concatenate([s.mesh.bounds[0], s.mesh.bounds[1]])[[0, 3, 1, 4, 2, 5]]
                          for s in self.surfaces]).reshape(-1, 6)
        field_tolerance = FIELD_SHARE * tolerance
        super().__init__(boxes, [s.contains_rays for s in self.surfaces], [s.distance for s in self.surfaces],
                         field_tolerance, signed=[False] * len(self.surfaces))
        self.slack = max(stray, 0.0) + field_tolerance


class TrimeshChecker(Checker):
    """Every solid by its closed mesh: trimesh's ray test for inside, exact distances to the surface."""

    name = "trimesh"
    description = "3-D: every solid as its closed mesh; trimesh ray tests and exact surface distances (the reference)"
    dependencies: ClassVar[tuple[str, ...]] = ("trimesh", "rtree")
    dims = (3,)
    accepts_meshes = True
    Options = ToleranceOptions

    def _compile(self, scenario: Scenario) -> TrimeshModel:
        try:
            import rtree  # noqa: F401 - trimesh's face tree
            import trimesh  # noqa: F401
        except Exception as err:  # a broken binary wheel raises more than ImportError
            raise InapplicableError(f"checker 'trimesh' needs trimesh>=4 and rtree>=1.0, which failed to import "
                                    f"({type(err).__name__}: {err}); install them or choose another "
                                    "checker.backend") from err
        solids = cast(tuple[Solid, ...], scenario.obstacles)  # the kinds of 3-D scenarios derive from Solid
        return TrimeshModel(solids, self.options.resolve(scenario.extent))


@curveplan.hookimpl
def curveplan_register_checkers() -> list[type[Checker]]:
    return [TrimeshChecker]


__all__ = ["TrimeshChecker", "TrimeshModel"]
