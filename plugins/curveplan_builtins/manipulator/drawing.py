"""Figures of manipulator routes: the arm at poses along its joint-space route among the scene's obstacles
(matplotlib 3-D), and an animation of the route (a GIF through matplotlib.animation's PillowWriter).

**Simplified links.** Each collision element of a link is drawn as its convex hull (trimesh, through scipy's
qhull), computed once per robot and cached: a hull keeps the link's outline and drops its concave detail, and
mplot3d sorts every triangle by depth at each draw, so fewer triangles draw faster. Quadric decimation was
not used: trimesh's needs the fast-simplification package, not a dependency, and the Panda's collision meshes
are small and nearly convex already (their hulls have 32 to 300 triangles, as the meshes, but link6's 516
against 1,308: 2,680 for the arm against 3,472).

**What is drawn.** The scene's boxes, cylinders, spheres and meshes at their poses, translucent grey (one
``Poly3DCollection`` each, gid ``obstacle:<object id>``); the arm at ``poses`` configurations evenly spaced
along the route (one collection per link and pose, gid ``pose<k>:<link name>``), the earlier poses lighter,
the start green and the goal red; the end effector's path as a line. Axes have equal scale.

matplotlib is imported when a figure is drawn, as in :mod:`curveplan.plotting`. :class:`ArmDrawing` answers a
collision model's ``draw_routes`` and ``animate_routes`` (how ``curveplan run`` asks for path.png and path.gif).
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from curveplan import CurveplanError

from .moveit_scene import SceneShape
from .robot import CollisionGeometry, RobotModel

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

__all__ = ["LinkHull", "link_hulls", "arm_triangles", "shape_triangles", "draw_obstacles", "draw_arm",
           "draw_arm_route", "write_arm_animation", "ArmDrawing"]

#: The colours of the start pose, the goal pose and the poses between them (a colormap, light to dark).
START_COLOR, GOAL_COLOR, POSE_COLORMAP = "#2e9e44", "#d62728", "Blues"

#: The most triangles of one scene mesh drawn (a larger mesh is drawn from an even subset of its triangles).
MAX_SCENE_FACES = 20_000

#: The zorder of the end effector's path: above every collection (mplot3d gives collections the zorders from
#: the axes' up, in depth order), so the path shows through the arm.
LINE_ZORDER = 10_000

_HULLS: weakref.WeakKeyDictionary[RobotModel, tuple[LinkHull, ...]] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class LinkHull:
    """The drawn shape of one collision element: ``vertices`` (V, 3) in the frame of link ``link`` (the
    element's origin and scale applied) and triangles ``faces`` (F, 3)."""

    link: int
    vertices: np.ndarray
    faces: np.ndarray


def _figure(width: float, height: float) -> Figure:
    """A figure of *width* x *height* inches with constrained layout, not managed by pyplot (as
    ``curveplan.plotting.figure``, which is not in the plugin API)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _element_mesh(g: CollisionGeometry) -> Any:
    import trimesh

    if g.kind == "mesh":
        assert g.mesh is not None
        mesh: Any = trimesh.load(g.mesh, force="mesh", process=False)
        mesh.apply_scale(np.asarray(g.scale))
        return mesh.convex_hull
    if g.kind == "box":
        return trimesh.creation.box(extents=g.size)
    if g.kind == "cylinder":
        return trimesh.creation.cylinder(radius=g.size[0], height=g.size[1], sections=16)
    return trimesh.creation.icosphere(subdivisions=1, radius=g.size[0])


def link_hulls(robot: RobotModel) -> tuple[LinkHull, ...]:
    """The drawn shape of each of *robot*'s collision elements (``robot.geometry``, in its order): the convex
    hull of a mesh, a box, a 16-sided cylinder or an 80-triangle sphere. Computed once per robot (cached)."""
    hulls = _HULLS.get(robot)
    if hulls is None:
        built = []
        for g in robot.geometry:
            mesh = _element_mesh(g)
            vertices = np.asarray(mesh.vertices, dtype=float) @ g.origin[:3, :3].T + g.origin[:3, 3]
            built.append(LinkHull(g.link, vertices, np.asarray(mesh.faces, dtype=np.intp)))
        hulls = _HULLS[robot] = tuple(built)
    return hulls


def _configurations(robot: RobotModel, configurations: Any, who: str) -> np.ndarray:
    """*configurations* as a (T, n) float array of finite joint values, or a CurveplanError naming *who*."""
    try:
        q = np.asarray(configurations, dtype=float)
    except (TypeError, ValueError):
        raise CurveplanError(f"{who}: the configurations are not an array of numbers") from None
    if q.ndim == 1 and q.shape[0] == robot.n:
        q = q[None]
    if q.ndim != 2 or q.shape[0] == 0 or q.shape[1] != robot.n:
        raise CurveplanError(f"{who}: expected configurations of {robot.name}'s {robot.n} joints, shaped "
                             f"(T, {robot.n}) with T >= 1; got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise CurveplanError(f"{who}: the configurations hold non-finite joint values")
    return q


def arm_triangles(robot: RobotModel, configurations: np.ndarray) -> list[np.ndarray]:
    """The world triangles of each drawn element (:func:`link_hulls`) at each configuration: (P, n) ->
    a list over the elements of (P, F, 3, 3) arrays. One forward-kinematics call for all configurations."""
    q = _configurations(robot, configurations, "arm_triangles")
    T = robot.kinematics.link_transforms(q)  # (P, links, 4, 4)
    out = []
    for hull in link_hulls(robot):
        R, t = T[:, hull.link, :3, :3], T[:, hull.link, :3, 3]
        world = np.einsum("pij,vj->pvi", R, hull.vertices) + t[:, None, :]
        out.append(world[:, hull.faces])
    return out


def shape_triangles(shape: SceneShape) -> np.ndarray:
    """The world triangles (F, 3, 3) of a scene shape at its pose (a 24-sided cylinder, a 320-triangle sphere;
    a mesh as given, at most :data:`MAX_SCENE_FACES` of its triangles)."""
    import trimesh

    if shape.kind == "mesh":
        assert shape.vertices is not None and shape.faces is not None
        vertices, faces = np.asarray(shape.vertices, dtype=float), np.asarray(shape.faces, dtype=np.intp)
        if len(faces) > MAX_SCENE_FACES:
            faces = faces[:: -(-len(faces) // MAX_SCENE_FACES)]
    else:
        if shape.kind == "box":
            mesh = trimesh.creation.box(extents=shape.size)
        elif shape.kind == "cylinder":
            mesh = trimesh.creation.cylinder(radius=shape.size[0], height=shape.size[1], sections=24)
        else:
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=shape.size[0])
        vertices, faces = np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.intp)
    world = vertices @ shape.pose[:3, :3].T + shape.pose[:3, 3]
    return world[faces]


def draw_obstacles(ax: Axes3D, shapes: Sequence[SceneShape]) -> list[Poly3DCollection]:
    """Draw each scene shape on the 3-D axes *ax*, translucent grey, one collection each."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    drawn = []
    for shape in shapes:
        collection = Poly3DCollection(shape_triangles(shape), facecolors="0.6", linewidths=0.0, alpha=0.25,
                                      shade=True)
        collection.set_gid(f"obstacle:{shape.object_id}")
        ax.add_collection3d(collection, autolim=False)
        drawn.append(collection)
    return drawn


def draw_arm(ax: Axes3D, robot: RobotModel, triangles: Sequence[np.ndarray], *, color: Any, alpha: float = 1.0,
             gid: str = "arm") -> list[Poly3DCollection]:
    """Draw one pose of the arm on *ax*: *triangles* as :func:`arm_triangles` gives them for one configuration
    (a list of (F, 3, 3)), one collection per element (gid ``<gid>:<link name>``), shaded."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    names = robot.kinematics.link_names
    drawn = []
    for hull, tris in zip(link_hulls(robot), triangles):
        collection = Poly3DCollection(tris, facecolors=color, linewidths=0.0, alpha=alpha, shade=True)
        collection.set_gid(f"{gid}:{names[hull.link]}")
        ax.add_collection3d(collection, autolim=False)
        drawn.append(collection)
    return drawn


def _pose_colors(count: int) -> list[tuple[Any, float]]:
    """(colour, alpha) of *count* poses along a route: the start, the poses between (light to dark) and the
    goal."""
    from matplotlib import colormaps

    cmap = colormaps[POSE_COLORMAP]
    out: list[tuple[Any, float]] = []
    for k in range(count):
        if k == 0:
            out.append((START_COLOR, 0.8))
        elif k == count - 1:
            out.append((GOAL_COLOR, 0.8))
        else:
            f = k / (count - 1)
            out.append((cmap(0.25 + 0.6 * f), 0.15 + 0.3 * f))
    return out


def _frame(ax: Axes3D, points: np.ndarray, path: np.ndarray) -> None:
    """Equal-scale limits around *points* (N, 3), and a view from the side of the end effector's *path*
    (T, 3): looking across its main horizontal direction, from above."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.04 * float(np.max(hi - lo)) + 1e-9
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    xy = path[:, :2] - path[:, :2].mean(axis=0)
    direction = np.linalg.svd(xy, full_matrices=False)[2][0] if len(xy) > 1 and np.ptp(xy) > 0 else np.ones(2)
    across = np.degrees(np.arctan2(direction[1], direction[0])) - 90.0
    azimuth = (across + 180.0) % 360.0 - 180.0
    if abs(azimuth + 60.0) > 90.0:  # of the two sides, the one nearer matplotlib's default view
        azimuth = (azimuth + 360.0) % 360.0 - 180.0
    ax.view_init(elev=24.0, azim=azimuth)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def _pose_indices(samples: int, poses: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, samples - 1, min(poses, samples))).astype(int))


def draw_arm_route(robot: RobotModel, shapes: Sequence[SceneShape], configurations: Any, *, poses: int = 6,
                   ax: Axes3D | None = None, color: str = "C0", label: str = "end effector",
                   linestyle: str = "-", title: str | None = None) -> Figure:
    """Draw the scene's obstacles, the arm at *poses* configurations evenly spaced along the route (start and
    goal included; earlier poses lighter) and the end effector's path.

    :param configurations: the route, (T, n) joint values in order (e.g. a result's ``joint_path``).
    :param ax: a 3-D axes to draw on; default a new figure's.
    :returns: the figure.
    :raises CurveplanError: *configurations* are not (T, robot.n) finite joint values, or *poses* < 1.
    """
    q = _configurations(robot, configurations, "draw_arm_route")
    if poses < 1:
        raise CurveplanError(f"draw_arm_route: poses must be at least 1, got {poses}")
    if ax is None:
        fig = _figure(7.0, 6.0)
        ax = fig.add_subplot(projection="3d")
    draw_obstacles(ax, shapes)
    index = _pose_indices(len(q), poses)
    triangles = arm_triangles(robot, q[index])
    for k, (c, alpha) in enumerate(_pose_colors(len(index))):
        draw_arm(ax, robot, [t[k] for t in triangles], color=c, alpha=alpha, gid=f"pose{k}")
    path = robot.end_effector(q)
    ax.plot(*path.T, color=color, lw=2.5, ls=linestyle, label=label, zorder=LINE_ZORDER)
    ax.plot(*path[index].T, ls="none", marker="o", ms=5, mec="k", mew=0.5, color=color, zorder=LINE_ZORDER)
    cloud = [np.concatenate([t.reshape(-1, 3) for t in triangles]), path]
    cloud += [shape_triangles(s).reshape(-1, 3) for s in shapes]
    _frame(ax, np.concatenate(cloud), path)
    _legend_patches(ax)
    if title is not None:
        ax.set_title(title)
    return ax.get_figure()


def _legend_patches(ax: Axes3D) -> None:
    """The figure's one legend, below the axes: the lines drawn on *ax*, the start and goal poses, obstacles."""
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(color=START_COLOR, label="start pose"), Patch(color=GOAL_COLOR, label="goal pose"),
                Patch(color="0.6", alpha=0.4, label="obstacles")]
    fig = ax.get_figure()
    assert fig is not None
    for old in list(fig.legends):
        old.remove()
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small")


def write_arm_animation(robot: RobotModel, shapes: Sequence[SceneShape], configurations: Any,
                        path: str | os.PathLike[str], *, frames: int = 60, fps: int = 15, dpi: int = 80) -> int:
    """Write a GIF of the arm moving along the route: *frames* configurations evenly spaced along
    *configurations* (all of them when there are fewer), one frame each, the end effector's path so far
    drawn behind it. The scene is drawn once; each frame moves the links' collections (``set_verts``).

    :returns: the number of frames written.
    :raises CurveplanError: bad configurations, or *frames* or *fps* < 1.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    q = _configurations(robot, configurations, "write_arm_animation")
    if frames < 1 or fps < 1:
        raise CurveplanError(f"write_arm_animation: frames and fps must be at least 1, got {frames} and {fps}")
    index = _pose_indices(len(q), frames)
    triangles = arm_triangles(robot, q[index])
    tip = robot.end_effector(q[index])
    fig = _figure(6.0, 5.4)
    ax = fig.add_subplot(projection="3d")
    draw_obstacles(ax, shapes)
    links = draw_arm(ax, robot, [t[0] for t in triangles], color="C0", alpha=0.95)
    start, = ax.plot(*tip[:1].T, ls="none", marker="o", color=START_COLOR, zorder=LINE_ZORDER)
    goal, = ax.plot(*tip[-1:].T, ls="none", marker="*", ms=10, color=GOAL_COLOR, zorder=LINE_ZORDER)
    trail, = ax.plot(*tip[:1].T, color="C1", lw=2, zorder=LINE_ZORDER)
    cloud = [np.concatenate([t.reshape(-1, 3) for t in triangles]), tip]
    cloud += [shape_triangles(s).reshape(-1, 3) for s in shapes]
    _frame(ax, np.concatenate(cloud), tip)
    caption = ax.set_title(f"{robot.name}: configuration {len(index)} of {len(index)}")
    fig.draw_without_rendering()  # lay the figure out once (constrained layout), then keep it: a layout per
    fig.set_layout_engine(None)  # frame (or a placeholder engine) would draw every frame twice

    def update(k: int) -> list[Any]:
        for collection, tris in zip(links, triangles):
            collection.set_verts(tris[k])
        trail.set_data_3d(*tip[: k + 1].T)
        caption.set_text(f"{robot.name}: configuration {k + 1} of {len(index)}")
        return [*links, trail, caption, start, goal]

    animation = FuncAnimation(fig, update, frames=len(index), blit=False, repeat=False)
    animation.save(os.fspath(path), writer=PillowWriter(fps=fps), dpi=dpi)
    return len(index)


class ArmDrawing:
    """Draws the joint-space routes of *robot* among *shapes*, for a manipulator collision model's
    ``draw_routes`` (path.png) and ``animate_routes`` (``curveplan run --animate``): it holds one and passes
    both calls on. Routes come as core gives them: ``(label, configurations (T, n), verified)`` in run order."""

    def __init__(self, robot: RobotModel, shapes: Sequence[SceneShape], *, poses: int = 6, frames: int = 60,
                 fps: int = 15) -> None:
        self.robot = robot
        self.shapes = tuple(shapes)
        self.poses, self.frames, self.fps = poses, frames, fps

    def draw_routes(self, scenario: Any, routes: Sequence[tuple[str, np.ndarray, bool]]) -> Figure:
        """The arm at poses along the first verified route (else the first), and every other route's
        end-effector path in colour Ck (dashed: not verified); with no route, the scene alone. Titled with
        ``scenario.name``."""
        fig = _figure(7.5, 6.4)
        ax = fig.add_subplot(projection="3d")
        name = str(getattr(scenario, "name", ""))
        if not routes:
            draw_obstacles(ax, self.shapes)
            points = np.concatenate([shape_triangles(s).reshape(-1, 3) for s in self.shapes] or [np.zeros((1, 3))])
            _frame(ax, points, points)
            ax.set_title(f"{name}: no route" if name else "no route")
            return fig
        main = _main_route(routes)
        label, configurations, verified = routes[main]
        draw_arm_route(self.robot, self.shapes, configurations, poses=self.poses, ax=ax, color=f"C{main}",
                       label=label, linestyle="-" if verified else "--", title=name or None)
        for k, (label, configurations, verified) in enumerate(routes):
            if k != main:
                path = self.robot.end_effector(_configurations(self.robot, configurations, "draw_routes"))
                ax.plot(*path.T, color=f"C{k}", lw=1.5, ls="-" if verified else "--", label=label,
                        zorder=LINE_ZORDER)
        _legend_patches(ax)
        return fig

    def animate_routes(self, scenario: Any, routes: Sequence[tuple[str, np.ndarray, bool]],
                       path: str | os.PathLike[str]) -> bool:
        """Write the GIF of :func:`write_arm_animation` (:attr:`frames` frames) of the first verified route
        (else the first) into *path*; False, writing nothing, when there is no route."""
        if not routes:
            return False
        write_arm_animation(self.robot, self.shapes, routes[_main_route(routes)][1], path, frames=self.frames,
                            fps=self.fps)
        return True


def _main_route(routes: Sequence[tuple[str, np.ndarray, bool]]) -> int:
    """The index of the first verified route, else 0."""
    return next((k for k, (_, _, verified) in enumerate(routes) if verified), 0)
