"""A robot model for joint-space planning: kinematics, joint limits, collision spheres and collision geometry.

The search checks the robot as spheres (a spherized URDF: conservative spheres per link, the representation
vectorized planners use); the verification checks the URDF's own collision geometry (meshes or primitives, see
:mod:`.mesh_verifier`). Both are posed by one :class:`~.kinematics.Kinematics`, and self-collision is checked
between the link pairs the SRDF does not disable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from curveplan import ConfigError

from .kinematics import Kinematics, load_urdf, resolve_mesh_path
from .srdf import Srdf, group_joints, read_srdf

__all__ = ["CollisionGeometry", "RobotModel"]


@dataclass(frozen=True)
class CollisionGeometry:
    """One collision element of a link: ``kind`` is mesh, box, cylinder or sphere; ``size`` the box's full
    extents, (radius, length) of a cylinder or (radius,) of a sphere; ``mesh`` the mesh file and ``scale``."""

    link: int
    origin: np.ndarray
    kind: str
    size: tuple[float, ...] = ()
    mesh: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


def _collision_geometry(urdf: object, kinematics: Kinematics, source: str | Path) -> list[CollisionGeometry]:
    found = []
    for link in urdf.robot.links:  # type: ignore[attr-defined]
        for c in link.collisions:
            g, origin = c.geometry, np.asarray(c.origin if c.origin is not None else np.eye(4), dtype=float)
            i = kinematics.link_index(link.name)
            if g.mesh is not None:
                scale = g.mesh.scale if g.mesh.scale is not None else 1.0
                scale = tuple(np.broadcast_to(np.asarray(scale, dtype=float), (3,)).tolist())
                path = resolve_mesh_path(g.mesh.filename, source)
                found.append(CollisionGeometry(i, origin, "mesh", mesh=path, scale=scale))
            elif g.box is not None:
                found.append(CollisionGeometry(i, origin, "box", tuple(float(s) for s in g.box.size)))
            elif g.cylinder is not None:
                found.append(CollisionGeometry(i, origin, "cylinder", (float(g.cylinder.radius),
                                                                       float(g.cylinder.length))))
            elif g.sphere is not None:
                found.append(CollisionGeometry(i, origin, "sphere", (float(g.sphere.radius),)))
            else:
                raise ConfigError(f"link[{link.name}].collision", "geometry has no mesh, box, cylinder or sphere",
                                  source=str(source))
    return found


class RobotModel:
    """A robot arm planned in the joint space of one SRDF planning group.

    Attributes: ``kinematics`` (all links, the group's joints as variables), ``lower``/``upper`` (the joint
    limits, the decision bounds), ``sphere_link`` (S,), ``sphere_center`` (S, 3) in the link's frame,
    ``sphere_radius`` (S,), ``geometry`` (the URDF's collision elements), ``self_pairs`` (the (i, j) link index
    pairs checked for self-collision), ``tip`` (the index of the group's tip link, the end effector).
    """

    def __init__(self, name: str, kinematics: Kinematics, srdf: Srdf, tip: str,
                 spheres: list[CollisionGeometry], geometry: list[CollisionGeometry]) -> None:
        self.name = name
        self.kinematics = kinematics
        self.srdf = srdf
        self.tip = kinematics.link_index(tip)
        self.geometry = geometry
        self.sphere_link = np.array([s.link for s in spheres], dtype=int)
        self.sphere_center = np.array([s.origin[:3, 3] for s in spheres]).reshape(-1, 3)
        self.sphere_radius = np.array([s.size[0] for s in spheres])
        homogeneous = np.c_[self.sphere_center, np.ones(len(spheres))]
        #: per link with spheres: (link, the spheres' indices (a slice where they are consecutive), their
        #: homogeneous centres (4, s) in the link's frame)
        self._sphere_groups: list[tuple[int, slice | np.ndarray, np.ndarray]] = []
        for link in np.unique(self.sphere_link):
            which = np.flatnonzero(self.sphere_link == link)
            run = slice(int(which[0]), int(which[-1]) + 1)  # a link's spheres are usually listed together
            self._sphere_groups.append((int(link), run if len(which) == run.stop - run.start else which,
                                        homogeneous[which].T.copy()))
        self.sphere_reach = self.point_reach(self.sphere_link, np.linalg.norm(self.sphere_center, axis=1))
        names = kinematics.link_names
        with_geometry = sorted({g.link for g in geometry} | set(self.sphere_link.tolist()))
        self.self_pairs: tuple[tuple[int, int], ...] = tuple(
            (a, b) for i, a in enumerate(with_geometry) for b in with_geometry[i + 1:]
            if not srdf.is_disabled(names[a], names[b]))

    @classmethod
    def load(cls, urdf: str | Path, srdf: str | Path, group: str, spherized_urdf: str | Path | None = None,
             fixed_values: Mapping[str, float] | None = None) -> RobotModel:
        """Read a robot: *urdf* (kinematics and collision geometry), *srdf* and its planning *group*, and the
        collision spheres from *spherized_urdf* (default: the URDF's own sphere elements).

        :raises ConfigError: a file is missing or malformed, the group is unknown, or there are no spheres.
        """
        model = load_urdf(urdf)
        description = read_srdf(srdf)
        joints = group_joints(description, group, model)
        kinematics = Kinematics(model, joints, fixed_values)
        geometry = _collision_geometry(model, kinematics, urdf)
        if spherized_urdf is not None:
            spheres = [g for g in _collision_geometry(load_urdf(spherized_urdf), kinematics, spherized_urdf)
                       if g.kind == "sphere"]
        else:
            spheres = [g for g in geometry if g.kind == "sphere"]
        if not spheres:
            raise ConfigError("robot", "no collision spheres (give a spherized URDF)",
                              source=str(spherized_urdf or urdf))
        chain = description.group(group).chains
        last = next(j for j in kinematics.joints if j.name == joints[-1])
        tip = chain[-1][1] if chain else kinematics.link_names[last.child]
        return cls(model.robot.name, kinematics, description, tip, spheres, geometry)

    @classmethod
    def builtin(cls, name: str = "panda") -> RobotModel:
        """The built-in robot *name* (the Franka Panda and its ``panda_arm`` group)."""
        from curveplan_builtins.robots import builtin_robot

        files = builtin_robot(name)
        return cls.load(files.urdf, files.srdf, files.group, files.spherized_urdf)

    @property
    def n(self) -> int:
        """The joint-space dimension."""
        return self.kinematics.n

    @property
    def lower(self) -> np.ndarray:
        return self.kinematics.lower

    @property
    def upper(self) -> np.ndarray:
        return self.kinematics.upper

    def point_reach(self, links: np.ndarray, distance: np.ndarray) -> np.ndarray:
        """(n, K): ``abs(dq) @ result[:, k]`` bounds how far a point of link ``links[k]`` at most ``distance[k]``
        from that link's origin moves along a straight joint-space step dq (see
        :meth:`.Kinematics.motion_bound_matrix`)."""
        reach = np.zeros((self.n, len(links)))
        radius = np.zeros(len(self.kinematics.link_names))
        for k, (link, d) in enumerate(zip(links, distance)):
            radius[link] = d
            reach[:, k] = self.kinematics.motion_bound_matrix(radius)[:, link]
        return reach

    def relative_reach(self, reach: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(n, pairs): ``abs(dq) @ result[:, p]`` bounds how much the distance between a point of element
        ``a[p]`` and one of element ``b[p]`` changes along a straight joint-space step dq, given *reach* (n, K)
        (:meth:`point_reach` of the K elements).

        A joint that moves both elements' links (an ancestor of both: both reach columns positive) moves them as
        one rigid body and leaves their distance as it is, so only the joints that move one of them count, each
        by that element's reach (the two motion bounds summed over those joints). With mimic joints (one
        variable driving several joints, one of them perhaps an ancestor of one link only) every joint counts,
        as for two unrelated elements."""
        variables = [source[0] for source, spec in zip(self.kinematics.sources, self.kinematics.joints)
                     if source[0] >= 0 and spec.kind != "fixed"]
        both = (reach[:, a] > 0) & (reach[:, b] > 0)
        if len(variables) != len(set(variables)):
            both[:] = False
        return np.where(both, 0.0, reach[:, a] + reach[:, b])

    def sphere_motion_bound(self, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
        """How far each sphere centre can move between *q_a* and *q_b* along the straight joint-space segment:
        (..., n), (..., n) -> (..., S); an upper bound valid in the whole joint range."""
        return np.abs(np.asarray(q_b, dtype=float) - q_a) @ self.sphere_reach

    def spheres(self, q: np.ndarray) -> np.ndarray:
        """The world centres of the collision spheres: (..., n) configurations -> (..., S, 3)."""
        q = np.asarray(q, dtype=float)
        top = self.kinematics.link_rows(q.reshape(-1, self.n))  # (links, m, 3, 4)
        m = top.shape[1]
        centers = np.empty((m, len(self.sphere_radius), 3))
        for link, which, homogeneous in self._sphere_groups:  # one matrix product per link
            centers[:, which] = (top[link].reshape(3 * m, 4) @ homogeneous).reshape(m, 3, -1).transpose(0, 2, 1)
        return centers.reshape(*q.shape[:-1], len(self.sphere_radius), 3)

    def end_effector(self, q: np.ndarray) -> np.ndarray:
        """The position of the group's tip link: (..., n) -> (..., 3)."""
        q = np.asarray(q, dtype=float)
        T = self.kinematics.link_transforms(q.reshape(-1, self.n))[:, self.tip, :3, 3]
        return T.reshape(*q.shape[:-1], 3)
