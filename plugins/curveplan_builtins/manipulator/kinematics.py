"""Forward kinematics of a URDF robot, vectorized over a population of configurations.

yourdfpy parses the URDF and can pose its scene graph, but one configuration at a time. Here the joint origins,
axes and types are read from yourdfpy's parsed model once, and the transforms of every link are computed for a
whole (P, n) array of joint values in numpy: a loop over the (few) links, never over configurations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from curveplan import ConfigError

if TYPE_CHECKING:
    import yourdfpy

__all__ = ["JointSpec", "Kinematics", "load_urdf", "resolve_mesh_path"]

_MOVING = ("revolute", "continuous", "prismatic")
_KNOWN = (*_MOVING, "fixed")


def resolve_mesh_path(filename: str, urdf: str | Path) -> str:
    """A mesh path written in the URDF at *urdf* as a file path: ``package://pkg/meshes/x.obj``,
    ``package://meshes/x.obj`` and ``meshes/x.obj`` are looked up relative to the URDF's folder (with and
    without the package name); ROS package lookup is not available outside ROS."""
    root = Path(urdf).resolve().parent
    name = filename.removeprefix("package://").removeprefix("file://")
    candidates = [root / name]
    if "/" in name:
        candidates.append(root / name.split("/", 1)[1])
    for path in candidates:
        if path.is_file():
            return str(path)
    return str(candidates[0])


def load_urdf(path: str | Path) -> yourdfpy.URDF:
    """Parse the URDF at *path* with yourdfpy, without loading meshes (they are loaded where they are needed).

    :raises ConfigError: the file is missing or is not a URDF yourdfpy can read (naming the file).
    """
    import yourdfpy

    path = Path(path)
    if not path.is_file():
        raise ConfigError("robot", f"no URDF file {str(path)!r}", source=str(path))
    try:
        return yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                                  filename_handler=lambda f: resolve_mesh_path(f, path))
    except Exception as exc:  # yourdfpy raises lxml, ValueError and its own errors for malformed files
        raise ConfigError("robot", f"cannot read the URDF: {exc}".splitlines()[0], source=str(path)) from exc


@dataclass(frozen=True)
class JointSpec:
    """One joint as forward kinematics needs it: parent/child link indices, the origin (4, 4), the unit axis."""

    name: str
    kind: str
    parent: int
    child: int
    origin: np.ndarray
    axis: np.ndarray


class Kinematics:
    """Forward kinematics of every link of a URDF tree, in the frame of its root link.

    *joint_names* are the variables (in order, e.g. a planning group's joints); every other moving joint is held
    at *fixed_values* (default 0). Mimic joints follow their source joint. Axes are normalized (the URDF
    specification asks for unit axes; yourdfpy moves prismatic joints by the axis as written). The links are
    kept in topological order, root first: ``link_names[i]`` is the link posed by ``link_transforms(q)[:, i]``.

    :raises ConfigError: a named joint is missing or does not move, a joint type is not supported, or the tree
        has no single root.
    """

    def __init__(self, urdf: yourdfpy.URDF, joint_names: Sequence[str],
                 fixed_values: Mapping[str, float] | None = None) -> None:
        robot = urdf.robot
        joints = {j.name: j for j in robot.joints}
        for name in joint_names:
            if name not in joints:
                raise ConfigError("group", f"joint {name!r} is not in the URDF")
            if joints[name].type not in _MOVING:
                raise ConfigError("group", f"joint {name!r} is {joints[name].type}; a variable must move")
        links = {link.name for link in robot.links}
        for j in robot.joints:
            for end in (j.parent, j.child):
                if end not in links:
                    raise ConfigError(f"joint[{j.name}]", f"link {end!r} is not in the URDF")
        children = {j.child for j in robot.joints}
        roots = [link.name for link in robot.links if link.name not in children]
        if len(roots) != 1:
            raise ConfigError("robot", f"the URDF has {len(roots)} root links; expected one tree")
        order: list[str] = [roots[0]]
        by_parent: dict[str, list] = {}
        for j in robot.joints:
            by_parent.setdefault(j.parent, []).append(j)
        specs: list[JointSpec] = []
        raw = []
        index = {roots[0]: 0}
        for link in order:  # breadth-first: the list grows while it is walked
            for j in by_parent.get(link, []):
                if j.type not in _KNOWN:
                    raise ConfigError("robot", f"joint {j.name!r} has type {j.type!r}; supported: {', '.join(_KNOWN)}")
                index[j.child] = len(order)
                order.append(j.child)
                axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
                if not np.linalg.norm(axis) > 0:  # fixed joints may carry a zero axis
                    axis = np.array([1.0, 0.0, 0.0])
                origin = np.asarray(j.origin if j.origin is not None else np.eye(4), dtype=float)
                specs.append(JointSpec(j.name, j.type, index[link], index[j.child], origin,
                                       axis / np.linalg.norm(axis)))
                raw.append(j)
        self.link_names: tuple[str, ...] = tuple(order)
        self.joint_names: tuple[str, ...] = tuple(joint_names)
        self.joints: tuple[JointSpec, ...] = tuple(specs)
        fixed = dict(fixed_values or {})
        variable = {name: i for i, name in enumerate(joint_names)}
        # each joint's value as (variable index or -1, multiplier, offset): value = mult * q[idx] + offset
        sources: list[tuple[int, float, float]] = []
        for j in raw:
            if j.mimic is not None and j.mimic.joint in variable:
                mult = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
                off = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
                sources.append((variable[j.mimic.joint], mult, off))
            elif j.name in variable:
                sources.append((variable[j.name], 1.0, 0.0))
            else:
                sources.append((-1, 0.0, float(fixed.get(j.name, 0.0))))
        self.sources: tuple[tuple[int, float, float], ...] = tuple(sources)
        lower, upper = [], []
        for name in joint_names:
            limit = joints[name].limit
            if joints[name].type == "continuous" or limit is None or limit.lower is None or limit.upper is None:
                lo, hi = -np.pi, np.pi
            else:
                lo, hi = float(limit.lower), float(limit.upper)
            lower.append(lo)
            upper.append(hi)
        self.lower = np.array(lower)
        self.upper = np.array(upper)
        self._terms = [_joint_terms(spec) for spec in self.joints]

    @property
    def n(self) -> int:
        """The number of variables (joint-space dimensions)."""
        return len(self.joint_names)

    def link_index(self, name: str) -> int:
        """The index of link *name* in :attr:`link_names`.

        :raises ConfigError: no link has this name.
        """
        try:
            return self.link_names.index(name)
        except ValueError:
            raise ConfigError("robot", f"no link {name!r} in the URDF") from None

    def motion_bound_matrix(self, radius: np.ndarray) -> np.ndarray:
        """A bound on how far the links move along a straight joint-space segment, for any configuration.

        *radius* (links,) bounds the distance of a link's points from the link's origin. The result M (n, links)
        bounds the workspace displacement of any such point of link k between q and q + dq by
        ``abs(dq) @ M[:, k]`` (and by the fraction t of it after the fraction t of the segment): a revolute
        joint moves a point by at most |dq| times the point's distance from its axis, which is at most the sum
        of the joint offsets (and prismatic travels) below the joint plus the radius; a prismatic joint moves it
        by |dq|. The bound holds everywhere in the joint limits, so it is computed once.
        """
        radius = np.asarray(radius, dtype=float)
        M = np.zeros((self.n, len(self.link_names)))
        by_child = {spec.child: (spec, source) for spec, source in zip(self.joints, self.sources)}
        for k in range(len(self.link_names)):
            acc, link = float(radius[k]), k
            while link in by_child:
                spec, (idx, mult, off) = by_child[link]
                travel = 0.0
                if spec.kind == "prismatic":
                    travel = abs(off) + (abs(mult) * max(abs(self.lower[idx]), abs(self.upper[idx])) if idx >= 0 else 0)
                if idx >= 0 and spec.kind != "fixed":
                    M[idx, k] += abs(mult) * (1.0 if spec.kind == "prismatic" else acc)
                acc += float(np.linalg.norm(spec.origin[:3, 3])) + travel
                link = spec.parent
        return M

    def link_transforms(self, q: np.ndarray) -> np.ndarray:
        """The pose of every link for each configuration: (P, n) -> (P, links, 4, 4), or (n,) -> (links, 4, 4)
        (:meth:`link_rows`)."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        top = self.link_rows(np.atleast_2d(q))
        out = np.empty((top.shape[1], top.shape[0], 4, 4))
        out[:, :, :3] = top.transpose(1, 0, 2, 3)
        out[:, :, 3] = (0.0, 0.0, 0.0, 1.0)
        return out[0] if single else out

    def link_rows(self, q: np.ndarray) -> np.ndarray:
        """The top three rows of every link's pose, link-major: (P, n) -> (links, P, 3, 4) (a pose's last row
        is (0, 0, 0, 1)); what the collision spheres need, without assembling (P, links, 4, 4).

        Each joint's pose relative to its parent link is ``origin @ motion(value)``, which is
        ``A0 + sin(value) A1 + (1 - cos(value)) A2`` for a revolute joint (Rodrigues' formula), ``A0 + value A1``
        for a prismatic one and ``A0`` for a fixed one, with constant matrices A (:func:`_joint_terms`). So a
        link's pose is its parent's times those constants, a matrix product of all P parents at once, (3 P, 4)
        by (4, 4) (a product's top rows need only its left factor's top rows), then weighted by the joint
        values: no product of P small matrices one by one, which is what a stacked matmul of (P, 4, 4) arrays
        does (the Panda's links posed 2x faster at P = 1 and 16, 2.4x at 128, 3.7x at 2,048 than with stacked
        matmuls, measured)."""
        q2 = np.asarray(q, dtype=float)
        if q2.ndim != 2 or q2.shape[1] != self.n:
            raise ValueError(f"expected configurations of shape (P, {self.n}), got {q2.shape}")
        P = q2.shape[0]
        top = np.empty((len(self.link_names), P, 3, 4))
        top[0] = np.eye(4)[:3]
        for spec, (idx, mult, off), terms in zip(self.joints, self.sources, self._terms):
            parent, child = top[spec.parent].reshape(3 * P, 4), top[spec.child]
            np.matmul(parent, terms[0], out=child.reshape(3 * P, 4))
            if len(terms) == 1:
                continue
            value = np.full(P, off) if idx < 0 else mult * q2[:, idx] + off
            weights = [value] if len(terms) == 2 else [np.sin(value), 1.0 - np.cos(value)]
            for term, weight in zip(terms[1:], weights):
                part = (parent @ term).reshape(P, 3, 4)
                part *= weight[:, None, None]
                child += part
        return top


def _joint_terms(spec: JointSpec) -> np.ndarray:
    """The constant matrices of a joint's ``origin @ motion(value)``, (m, 4, 4) (see
    :meth:`Kinematics.link_rows`): ``[origin]`` (fixed), ``[origin, origin @ T]`` with T the unit
    translation along the axis (prismatic), ``[origin, origin @ K, origin @ K @ K]`` with K the axis's cross
    product matrix (revolute and continuous: Rodrigues' formula, rotation = I + sin K + (1 - cos) K K)."""
    origin = spec.origin
    if spec.kind == "fixed":
        return origin[None].copy()
    step = np.zeros((4, 4))
    if spec.kind == "prismatic":
        step[:3, 3] = spec.axis
        return np.stack([origin, origin @ step])
    x, y, z = spec.axis
    step[:3, :3] = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
    return np.stack([origin, origin @ step, origin @ step @ step])
