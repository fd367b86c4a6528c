"""Figures of a report: the routes among the obstacles (the paper's Fig. 12b) and the best feasible route per
iteration (Fig. 12a, as a length ratio rather than fitness). Uses matplotlib's object API (no pyplot), so
nothing global is touched.

A 3-D scenario gets two views side by side: a 3-D view (mplot3d) of each obstacle's mesh, translucent, with
the routes in space and their shadows on the floor, and a top view of the obstacles' footprints (their meshes
projected) shaded by their top height, with the routes' heights written along them. Both are drawn from the
:class:`~curveplan.Solid` contract alone (``mesh()``, ``bbox()``), so any plugin's kind is drawn.
:func:`draw_scene` and :func:`draw_route` pick the view from the axes: a 3-D axes gets the 3-D view, a plain
one the top view.

matplotlib is imported by :func:`figure` and :func:`draw_scene`, when a figure is drawn: importing it costs
about 0.3 s, which a command that draws nothing (``curveplan plugins``, ``evaluate``) should not pay.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from .interfaces import PathFamily
from .obstacles import Solid
from .problem import RouteProblem
from .run import RunResult
from .scenario import Scenario

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Colormap, Normalize
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D
    from shapely.geometry.base import BaseGeometry

__all__ = ["figure", "draw_scene", "draw_route", "plot_routes", "routes_figure", "plot_convergence",
           "convergence_figure", "write_animation"]

#: A mesh with more triangles than this is drawn from a subset of them in the 3-D view (mplot3d sorts every
#: triangle by depth, in Python), and its footprint from all of them without the union's outline.
MAX_DRAWN_FACES = 20_000


def figure(width: float, height: float) -> Figure:
    """A new matplotlib figure of *width* x *height* inches with constrained layout, not managed by pyplot."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def draw_scene(ax: Axes, scenario: Scenario) -> None:
    """Draw *scenario*'s obstacles (polygonized finely), start and goal on *ax*, framed by its bounds.

    In 3-D: the 3-D view on a 3-D axes (``projection="3d"``), otherwise the top view (with its colorbar)."""
    if scenario.dim == 3:
        (_scene_3d if _is_3d(ax) else _scene_top)(ax, scenario)
        return
    from matplotlib.patches import Polygon as PolygonPatch

    tolerance = 1e-4 * scenario.extent
    for ob in scenario.obstacles:
        ax.add_patch(PolygonPatch(ob.outline(tolerance), closed=True, facecolor="0.75", edgecolor="0.3"))
    ax.plot(*scenario.start, "ks", ms=7)
    ax.plot(*scenario.goal, "k*", ms=11)
    ax.annotate("start", _xy(scenario.start), textcoords="offset points", xytext=(6, -12))
    ax.annotate("goal", _xy(scenario.goal), textcoords="offset points", xytext=(6, 4))
    xmin, xmax, ymin, ymax = scenario.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def draw_route(ax: Axes, family: PathFamily, x: np.ndarray, color: str, label: str, dashed: bool = False) -> None:
    """Draw the route of decision variables *x* (k,), densely sampled (dashed: an unverified route), and its
    control polygon if any."""
    t = np.linspace(0.0, 1.0, max(family.samples, 400))
    route = family.points(x, t)[0]
    control = family.control_points(x)
    if route.shape[1] == 3:
        (_route_3d if _is_3d(ax) else _route_top)(ax, route, None if control is None else control[0], color,
                                                  label, dashed)
        return
    ax.plot(route[:, 0], route[:, 1], color=color, lw=2, ls="--" if dashed else "-", label=label)
    if control is not None:
        ax.plot(control[0, :, 0], control[0, :, 1], color=color, lw=0.8, ls="--", marker="o", ms=4)


def plot_routes(problem: RouteProblem, runs: Sequence[RunResult], path: str | os.PathLike[str]) -> None:
    """Draw the obstacles, start, goal, each run's best route and its control polygon into *path* (PNG): the
    figure of :func:`routes_figure`."""
    routes_figure(problem, runs).savefig(path, dpi=120 if problem.scenario.dim == 2 else 110)


def routes_figure(problem: RouteProblem, runs: Sequence[RunResult]) -> Figure:
    """The figure of :func:`plot_routes`: the obstacles, start, goal, each run's best route and its control
    polygon; for a 3-D scenario a 3-D view and a top view side by side, with one legend below them.

    A route that is not verified (:meth:`RouteProblem.verify`; also when it cannot be verified) is drawn
    dashed, and its label never says feasible.
    """
    if problem.scenario.dim == 3:
        return _routes_figure_3d(problem, runs)
    if problem.scenario.dim > 3:
        return _routes_figure_nd(problem, runs)
    fig = figure(6.4, 6.0)
    ax = fig.add_subplot()
    draw_scene(ax, problem.scenario)
    shortest = problem.shortest.polyline
    if shortest is not None:
        ax.plot(shortest[:, 0], shortest[:, 1], color="0.55", lw=1, ls=":",
                label=f"shortest polyline {problem.lower_bound:.4f} (lower bound)")
    for k, (run, label, verified) in enumerate(_labelled(problem, runs)):
        if run is not None:
            assert run.result.x is not None  # _labelled gives None for a run without a route
            draw_route(ax, problem.family, run.result.x, f"C{k}", label, dashed=not verified)
    ax.set_title(f"{problem.scenario.name}: {problem.family.name} routes")
    ax.legend(loc="best", fontsize="small")
    return fig


def write_animation(problem: RouteProblem, runs: Sequence[RunResult], path: str | os.PathLike[str]) -> bool:
    """Write an animation of the runs' routes into *path* (``curveplan run --animate``'s path.gif) when the
    problem's collision model animates its routes (:meth:`~curveplan.CollisionModel.animate_routes`, a robot
    arm's): each route ``(label, points at 200 values of t, verified)``, as ``joint_path`` samples it.

    :returns: whether a file was written: False when the model animates nothing (the default) or no run has a
        route.
    """
    t = np.linspace(0.0, 1.0, 200)
    routes = [(label, problem.family.points(run.result.x, t)[0], verified)
              for run, label, verified in _labelled(problem, runs) if run is not None and run.result.x is not None]
    return bool(routes) and bool(problem.model.animate_routes(problem.scenario, routes, os.fspath(path)))


def _labelled(problem: RouteProblem, runs: Sequence[RunResult]) -> list[tuple[RunResult | None, str, bool]]:
    """Per run (in order, so that run k keeps colour Ck): the run (None when it has no route), its legend label
    and whether its route is verified."""
    out: list[tuple[RunResult | None, str, bool]] = []
    for run in runs:
        if run.result.x is None:
            out.append((None, "", False))
            continue
        ev = run.evaluation
        verified = ev is not None and ev.verified is not None and bool(ev.verified[0])
        if not run.result.success:
            label = f"{run.display_label}: no feasible route"
        elif verified:
            label = f"{run.display_label}: L = {1.0 / run.result.fun:.4f} (feasible, verified)"
        else:
            label = f"{run.display_label}: L = {1.0 / run.result.fun:.4f} ({problem.test} test only, NOT verified)"
        out.append((run, label, verified))
    return out


def _routes_figure_nd(problem: RouteProblem, runs: Sequence[RunResult]) -> Figure:
    """Beyond 3-D: the collision model's own figure (:meth:`~curveplan.CollisionModel.draw_routes`, a robot
    drawn along its route), else each route's coordinates against the curve parameter, one panel each."""
    t = np.linspace(0.0, 1.0, 200)
    routes = [(label, problem.family.points(run.result.x, t)[0], verified)
              for run, label, verified in _labelled(problem, runs) if run is not None and run.result.x is not None]
    drawn = problem.model.draw_routes(problem.scenario, routes)
    if drawn is not None:
        return cast("Figure", drawn)
    d = problem.scenario.dim
    columns = 4 if d > 6 else 3
    rows = -(-d // columns)
    fig = figure(2.6 * columns, 2.0 * rows + 0.8)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    lower, upper = problem.scenario.lower, problem.scenario.upper
    names = problem.scenario.world.joint_names if problem.scenario.world is not None else ()
    for j, ax in enumerate(axes):
        if j >= d:
            ax.set_visible(False)
            continue
        for k, (label, points, verified) in enumerate(routes):
            ax.plot(t, points[:, j], color=f"C{k}", ls="-" if verified else "--", lw=1.2,
                    label=label if j == 0 else None)
        ax.axhline(lower[j], color="0.6", lw=0.8, ls=":")
        ax.axhline(upper[j], color="0.6", lw=0.8, ls=":")
        ax.set_title(names[j] if names else f"coordinate {j}", fontsize="small")
        ax.tick_params(labelsize="x-small")
    fig.suptitle(f"{problem.scenario.name}: {problem.family.name} routes, each coordinate against t")
    if routes:
        fig.legend(loc="outside lower center", fontsize="small", ncol=min(len(routes), 3))
    return fig


def _routes_figure_3d(problem: RouteProblem, runs: Sequence[RunResult]) -> Figure:
    """routes_figure of a 3-D scenario: the 3-D view and the top view side by side, one legend below them."""
    scenario = problem.scenario
    fig = figure(12.5, 6.4)
    view = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    for ax in (view, top):
        draw_scene(ax, scenario)
    shortest = problem.shortest.polyline
    if shortest is not None:
        view.plot(*shortest.T, color="0.45", lw=1, ls=":",
                  label=f"straight line {problem.lower_bound:.4f} (lower bound)")
        top.plot(shortest[:, 0], shortest[:, 1], color="0.45", lw=1, ls=":")
    for k, (run, label, verified) in enumerate(_labelled(problem, runs)):
        if run is not None:
            assert run.result.x is not None  # _labelled gives None for a run without a route
            for ax in (view, top):
                draw_route(ax, problem.family, run.result.x, f"C{k}", label if ax is view else "",
                           dashed=not verified)
    view.set_title(f"{scenario.name}: {problem.family.name} routes (shadows on the floor)")
    top.set_title("top view: obstacle heights (shade, numbers), route heights (boxes)")
    handles, labels = view.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", fontsize="small")
    return fig


def _is_3d(ax: Axes) -> bool:
    return getattr(ax, "name", "") == "3d"


def _xy(point: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """The first two coordinates of *point*: the pair that ``Axes.annotate`` takes."""
    return point[0], point[1]


def _solids(scenario: Scenario) -> list[tuple[np.ndarray, np.ndarray, tuple[float, ...]]]:
    """Each obstacle's ``(vertices, faces, bbox)``, meshed to 0.05% of the scene's diagonal (fine enough to draw,
    coarse enough to sort)."""
    tolerance = 5e-4 * scenario.extent
    out = []
    for ob in scenario.obstacles:
        vertices, faces = cast(Solid, ob).mesh(tolerance)  # the kinds of 3-D scenarios derive from Solid
        out.append((np.asarray(vertices, dtype=float), np.asarray(faces), tuple(ob.bbox())))
    return out


def _heights(scenario: Scenario) -> tuple[Colormap, Normalize]:
    """The colormap and norm that shade obstacles by top height: light to mid grey over the scene's z range."""
    import matplotlib
    from matplotlib.colors import ListedColormap, Normalize

    greys = matplotlib.colormaps["Greys"]
    cmap = ListedColormap(greys(np.linspace(0.15, 0.7, 256)), name="curveplan-heights")
    return cmap, Normalize(float(scenario.lower[2]), float(scenario.upper[2]))


def _scene_3d(ax: Axes3D, scenario: Scenario) -> None:
    """The 3-D view: each obstacle's mesh, light, translucent and shaded, start and goal, the bounds' box."""
    from matplotlib.colors import LightSource
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    cmap, norm = _heights(scenario)
    light = LightSource(azdeg=225, altdeg=55)
    for vertices, faces, box in _solids(scenario):
        if len(faces) > MAX_DRAWN_FACES:
            faces = faces[:: -(-len(faces) // MAX_DRAWN_FACES)]
        ax.add_collection3d(Poly3DCollection(vertices[faces], facecolors=cmap(norm(box[5])),
                                             edgecolors=(0.3, 0.3, 0.3, 0.08), linewidths=0.3, alpha=0.35,
                                             shade=True, lightsource=light))
    for point, marker, ms, text in ((scenario.start, "s", 7, "start"), (scenario.goal, "*", 11, "goal")):
        ax.plot(*([v] for v in point), color="k", marker=marker, ms=ms, ls="none")
        ax.text(*point, f"  {text}", fontsize="small")
    lo, hi = scenario.lower, scenario.upper
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")


def _footprint(vertices: np.ndarray, faces: np.ndarray) -> BaseGeometry | None:
    """The union of the mesh's triangles projected on the plane z = 0 (a shapely geometry), or None for a mesh
    too large to union quickly."""
    import shapely

    if len(faces) > MAX_DRAWN_FACES:
        return None
    triangles = shapely.polygons(vertices[faces][:, :, :2])
    triangles = triangles[shapely.area(triangles) > 0.0]
    return shapely.union_all(triangles)


def _scene_top(ax: Axes, scenario: Scenario) -> None:
    """The top view: footprints shaded by top height (highest drawn last, as seen from above), each marked with
    its heights, start and goal with theirs, a colorbar."""
    import shapely
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    cmap, norm = _heights(scenario)
    solids = sorted(_solids(scenario), key=lambda s: s[2][5])
    for rank, (vertices, faces, box) in enumerate(solids):
        color, z = cmap(norm(box[5])), 1.0 + 0.01 * rank
        shape = _footprint(vertices, faces)
        if shape is None:
            ax.add_collection(PolyCollection(vertices[faces][:, :, :2], facecolors=color, edgecolors="none",
                                             zorder=z))
            anchor = ((box[0] + box[1]) / 2.0, (box[2] + box[3]) / 2.0)
        else:
            parts = [g for g in getattr(shape, "geoms", [shape]) if isinstance(g, shapely.Polygon) and g.area > 0]
            for part in parts:
                rings = [part.exterior, *part.interiors]
                path = Path.make_compound_path(*(Path(np.asarray(r.coords)[:, :2], closed=True) for r in rings))
                ax.add_patch(PathPatch(path, facecolor=color, edgecolor="0.3", lw=0.8, zorder=z))
            if not parts:
                continue
            anchor = _xy(max(parts, key=lambda g: g.area).point_on_surface().coords[0])
        floating = box[4] > scenario.lower[2] + 1e-9 * scenario.extent
        text = f"{box[4]:.3g}-{box[5]:.3g}" if floating else f"{box[5]:.3g}"
        ax.annotate(text, anchor, ha="center", va="center", fontsize=7, zorder=z)
    for point, marker, ms, text, offset in ((scenario.start, "s", 7, "start", (6, -12)),
                                            (scenario.goal, "*", 11, "goal", (6, 4))):
        ax.plot(point[0], point[1], color="k", marker=marker, ms=ms, ls="none", zorder=4)
        ax.annotate(f"{text} (z {point[2]:.3g})", _xy(point), textcoords="offset points", xytext=offset, zorder=4)
    lo, hi = scenario.lower, scenario.upper
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.figure.colorbar(ScalarMappable(norm, cmap), ax=ax, label="obstacle top height z", shrink=0.8)


def _route_3d(ax: Axes3D, route: np.ndarray, control: np.ndarray | None, color: str, label: str,
              dashed: bool) -> None:
    """A route in space (Line3D, dashed when unverified), its control polygon, its shadow on the floor."""
    ls = "--" if dashed else "-"
    ax.plot(route[:, 0], route[:, 1], route[:, 2], color=color, lw=2, ls=ls, label=label)
    floor = np.full(len(route), ax.get_zlim()[0])
    ax.plot(route[:, 0], route[:, 1], floor, color=color, lw=0.8, ls=ls, alpha=0.35)
    if control is not None:
        ax.plot(control[:, 0], control[:, 1], control[:, 2], color=color, lw=0.8, ls="--", marker="o", ms=3,
                alpha=0.6)


def _route_top(ax: Axes, route: np.ndarray, control: np.ndarray | None, color: str, label: str,
               dashed: bool) -> None:
    """A route seen from above (dashed when unverified), its height written at five points along it."""
    ax.plot(route[:, 0], route[:, 1], color=color, lw=2, ls="--" if dashed else "-", label=label or None,
            zorder=3)
    if control is not None:
        ax.plot(control[:, 0], control[:, 1], color=color, lw=0.8, ls="--", marker="o", ms=3, alpha=0.6,
                zorder=3)
    # The k-th route drawn on these axes writes its heights on the k-th side (left of its direction, then
    # right, ...) and a twelfth of the route further along per route, so that two routes that run side by
    # side do not write their heights over each other (matplotlib places annotations where asked to and has no
    # layout for them; measuring them needs a full draw, which costs seconds with a mesh in the 3-D view).
    k = sum(t.get_gid() == _HEIGHT_LABEL for t in ax.texts) // _HEIGHT_LABELS
    shift = (k % 2) / (2 * (_HEIGHT_LABELS + 1))
    fractions = (np.arange(1, _HEIGHT_LABELS + 1) / (_HEIGHT_LABELS + 1) + shift).clip(0, 1)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    scale = np.maximum([abs(x1 - x0), abs(y1 - y0)], 1e-300)
    for i in (fractions * (len(route) - 1)).round().astype(int):
        ahead = route[min(i + 1, len(route) - 1), :2] - route[max(i - 1, 0), :2]
        normal = np.array([-ahead[1], ahead[0]]) / scale
        normal = normal / (np.linalg.norm(normal) or 1.0) * (1 if k % 2 == 0 else -1)
        ax.plot(route[i, 0], route[i, 1], color=color, marker="o", ms=3, zorder=3)
        ax.annotate(f"{route[i, 2]:.3g}", _xy(route[i]), textcoords="offset points", xytext=tuple(6 * normal),
                    fontsize=7, color=color, zorder=5, gid=_HEIGHT_LABEL,
                    ha="left" if normal[0] >= 0 else "right", va="bottom" if normal[1] >= 0 else "top",
                    bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "0.6", "alpha": 0.8})


#: The gid of the route-height labels of a top view, and how many a route has.
_HEIGHT_LABEL = "curveplan-route-height"
_HEIGHT_LABELS = 5


def plot_convergence(runs: Sequence[RunResult], path: str | os.PathLike[str]) -> None:
    """Draw :func:`convergence_figure` into *path* (PNG)."""
    convergence_figure(runs).savefig(path, dpi=120)


def convergence_figure(runs: Sequence[RunResult]) -> Figure:
    """Each run's best feasible route after each iteration (iteration 0: the initial population): its ratio
    length / lower bound when the runs' problem has a finite lower bound, else its length.

    Lengths, not fitness: a constraint handler's fitness need not be 1/length (the graded one's is negative
    for an infeasible route, a third party's may be anything), while :attr:`RunResult.length_history` is a
    length whatever the handler. The iterations before any run has a feasible route are shaded and marked
    "no feasible route yet"; a run that never has one says so in the legend.
    """
    fig = figure(6.4, 4.0)
    ax = fig.add_subplot()
    bounds = [run.evaluation.lower_bound if run.evaluation is not None else None for run in runs]
    bound = next((b for b in bounds if b is not None and 0.0 < b < math.inf), None)
    first = math.inf
    for k, run in enumerate(runs):
        lengths = np.array([math.nan if v is None else v for v in run.length_history], dtype=float)
        values = lengths / bound if bound is not None else lengths
        found = np.flatnonzero(np.isfinite(values))
        label = run.display_label
        if found.size:
            first = min(first, int(found[0]))
        else:
            label += " (no feasible route)"
        ax.plot(np.arange(values.size), values, color=f"C{k}", marker=".", label=label)
    last = max((len(run.length_history) for run in runs), default=0) - 1
    if first > 0 and last >= 0:
        end = first - 0.5 if first != math.inf else last + 0.5
        ax.axvspan(-0.5, end, color="0.85", zorder=0, label="no feasible route yet")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best feasible length / lower bound" if bound is not None else "best feasible length")
    ax.set_title("convergence of the best feasible route")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return fig
