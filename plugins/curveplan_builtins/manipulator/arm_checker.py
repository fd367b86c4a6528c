"""Plugin checker ``arm``: a robot scenario's collision model, spheres in the search and meshes in verification.

The scenario's points are joint configurations (d = the planning group's joints). The model has one obstacle,
the configuration-space obstacle: every configuration where a collision sphere of the robot comes closer than
``clearance`` (metres) to the scene, or to a sphere of a link it may collide with (the SRDF's and the scene's
allowed pairs excepted).

- **The search's test** (:meth:`ArmCollisionModel.pieces_violate`, the continuous test's primitive) asks whether
  every configuration within a joint-space radius r of a straight joint-space piece a -> b is free: the
  conservative segment test of :meth:`.SphereCollisionModel.segment_free` with each sphere's clearance raised
  by r times the most it moves per radian (``sphere_speed``), vectorized over all pieces of a population.
- **The samples test** (:meth:`inside`) is the spheres' gaps at the configurations.
- **Verification** (:meth:`ArmCollisionModel.verify_polylines`) is independent: the URDF's collision meshes
  through fcl (:class:`.MeshVerifier`), along the verification polyline, continuously against the scene grown
  by ``verify_tau`` and at the same spacing for self-collision (discrete there; see :mod:`.mesh_verifier`).
  The polyline strays from the curve by the verification tolerance epsilon (radians), which moves a mesh by at
  most epsilon times its reach (about 1e-5 m at the default tolerances): within ``verify_tau``'s slack but not
  added to it. The clearance reported is the spheres' smallest gap (metres) at the polyline's vertices.
- **The warm start** (:meth:`ArmCollisionModel.plan_polylines`) is the batched RRT-Connect and shortcutting of
  :mod:`.rrt_connect`, from the checker's own seed (a problem's warm start is computed once), planned again
  where no path is found or the path winds (``planner_retries``, ``detour``), the spheres grown where the
  meshes reject its paths (``cover_rounds``).
- **After the search** (:meth:`ArmCollisionModel.refine_rejected`): where the meshes reject the best route, the
  spheres grown at the witness points the same way, for the run to search again (undone after the run).
- **Result fields** (:meth:`ArmCollisionModel.describe_route`): ``joint_names``, ``joint_path`` (the
  configurations at the points given, >= 200 along the curve) and ``end_effector_length`` (metres, the tip
  link's path through those points).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from curveplan.plugin import ANY_DIMS, Checker, CollisionModel, InapplicableError, Scenario, require_range

from .robot_kinds import ArmWorld

if TYPE_CHECKING:
    from .mesh_verifier import MeshVerifier

__all__ = ["ArmChecker", "ArmCollisionModel"]


class ArmCollisionModel(CollisionModel):
    """The collision model of a robot scenario (module docstring); built by :class:`ArmChecker`."""

    n_obstacles = 1

    def __init__(self, scenario: Scenario, world: ArmWorld, options: ArmChecker.Options) -> None:
        from .sphere_model import SphereCollisionModel  # (numpy kinematics: imported when a robot is planned for)

        self.scenario = scenario
        self.world = world
        self.options = options
        self.robot = world.robot
        self.spheres = SphereCollisionModel(world.robot, world.scene.shapes, world.scene.allowed_pairs,
                                            clearance=options.clearance)
        self._verifier: MeshVerifier | None = None  # fcl's BVH models, built when first verifying

    @property
    def verifier(self) -> MeshVerifier:
        """The mesh verifier (fcl objects), built once, when first needed."""
        if self._verifier is None:
            from .mesh_verifier import MeshVerifier

            scene = self.world.scene
            self._verifier = MeshVerifier(self.robot, scene.shapes, tau=self.options.verify_tau,
                                          allowed_pairs=scene.allowed_pairs)
        return self._verifier

    def _gaps(self, q: np.ndarray) -> np.ndarray:
        """How far (radians, joint-space Euclidean) each configuration (..., d) is at least from the obstacle:
        the smallest of each sphere's gap beyond the clearance over the most it moves per radian; 0 inside."""
        world, own = self.spheres.sphere_distances(q)
        c, speed = self.options.clearance, self.spheres.sphere_speed
        reach = (world - c) / speed
        if own.shape[-1]:
            pair = self.spheres.pair_speed
            reach = np.minimum(reach.min(axis=-1), ((own - c) / pair).min(axis=-1))
        else:
            reach = reach.min(axis=-1)
        return np.maximum(reach, 0.0)

    def inside(self, points: np.ndarray) -> np.ndarray:
        return self.spheres.in_collision(points)[:, None, :]

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A lower bound of the joint-space distance (P, 1, N) from each piece a -> b to the obstacle: every
        point of a piece is within half its length of an endpoint, each endpoint at least :meth:`_gaps` away."""
        gap = np.minimum(self._gaps(a), self._gaps(b)) - np.linalg.norm(b - a, axis=-1) / 2.0
        return np.maximum(gap, 0.0)[:, None, :]

    def pieces_violate(self, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
        P, N, d = a.shape
        r = np.repeat(np.asarray(radius, dtype=float).reshape(-1), N)
        flat_a, flat_b = a.reshape(-1, d), b.reshape(-1, d)
        gaps = None
        if N > 1 and np.array_equal(a[:, 1:], b[:, :-1]):  # a curve's consecutive pieces: each point once
            points = np.concatenate([a, b[:, -1:]], axis=1)
            world, own = self.spheres.sphere_distances(points)
            gaps = (world[:, :-1].reshape(P * N, -1), own[:, :-1].reshape(P * N, -1),
                    world[:, 1:].reshape(P * N, -1), own[:, 1:].reshape(P * N, -1))
        free = self.spheres.segment_free(flat_a, flat_b, self.options.tau, self.options.max_depth, margin=r,
                                         gaps=gaps)
        return ~free.reshape(P, 1, N)

    def verify_polylines(self, polylines: np.ndarray, tolerance: float, clearance: float
                         ) -> tuple[np.ndarray, np.ndarray]:
        """The collision meshes through fcl along each polyline (P, N, d) (module docstring): ``(verified,
        clearance)``, the clearance the spheres' smallest gap at the vertices (metres). One polyline at a
        time: fcl poses one configuration per call, and verification is for a run's best routes."""
        verified = np.array([self.verifier.verify(line).ok for line in polylines], dtype=bool)
        gaps = self.spheres.distance(polylines).min(axis=-1)
        if clearance > 0.0:  # a joint-space clearance (objective.clearance) on top: the samples' lower bound
            verified &= self._gaps(polylines).min(axis=-1) > clearance + tolerance
        return verified, gaps

    def plan_polylines(self, scenario: Scenario) -> list[np.ndarray]:
        """The warm start's polylines: ``planner_starts`` runs of RRT-Connect (:meth:`_plan_once`)
        and shortcutting, or of OMPL's RRTConnect and simplifyMax (``planner = "ompl"``), each within
        ``planner_seconds``, with up to ``planner_retries`` more where the paths wind or none is found
        (:meth:`_plan`); the straight start-goal line when none is found (then the search starts from it,
        fitted, and the repair moves it).

        Each polyline found is verified with the meshes; where one fails, the spheres are grown to cover the
        mesh points that met the scene or another link there (:meth:`.MeshVerifier.witnesses`,
        :meth:`.SphereCollisionModel.cover`, by ``verify_tau`` more), unless that would put the start or the
        goal in collision, and the planning is done again, at most ``cover_rounds`` times (a run whose path
        before shortcutting is still free is only shortcut again). The search then
        works with the grown spheres, so its routes avoid what the meshes rejected."""
        start, goal = np.asarray(scenario.start), np.asarray(scenario.goal)
        o = self.options
        ends = np.stack([start, goal])
        raw: dict[int, np.ndarray | None] = {}
        for _ in range(o.cover_rounds):
            paths = self._plan(start, goal, raw)
            grew = False
            for path in paths:
                grown = self._cover(path, ends)
                grew = grew or (grown is not None and bool(grown.any()))
            if not grew:
                return paths or [ends]
        return self._plan(start, goal, raw) or [ends]

    def _cover(self, path: np.ndarray, ends: np.ndarray) -> np.ndarray | None:
        """Verify the polyline *path* (N, d) with the meshes and, where they reject it, grow the spheres at
        the witness points of its first rejected pose (:meth:`.SphereCollisionModel.cover`, by ``verify_tau``
        more); the growth (S,), or None where the path passes, no pose is named, or the growth would put
        one of the configurations *ends* (2, d) in collision (then undone)."""
        verdict = self.verifier.verify(path)
        if verdict.ok or verdict.where is None:
            return None
        k = min(int(verdict.where), len(path) - 2)
        q = path[k] + (verdict.where - k) * (path[k + 1] - path[k])
        links, points = self.verifier.witnesses(q)
        grown = self.spheres.cover(q, links, points, self.options.verify_tau)
        if self.spheres.in_collision(ends).any():  # the ends must stay free: leave these spheres
            self.spheres.uncover(grown)
            return None
        return grown

    def refine_rejected(self, polyline: np.ndarray) -> Callable[[], None] | None:
        """After the meshes rejected a route the spheres accepted: the spheres grown at the witness points of
        its first rejected pose (:meth:`_cover`), as the warm start's cover rounds do; the undo returned
        shrinks them back. None where nothing grew (the meshes pass the polyline, or the growth would put
        the start or the goal in collision)."""
        ends = np.stack([np.asarray(self.scenario.start), np.asarray(self.scenario.goal)])
        grown = self._cover(np.asarray(polyline, dtype=float), ends)
        if grown is None or not grown.any():
            return None
        return functools.partial(self.spheres.uncover, grown)

    def _plan(self, start: np.ndarray, goal: np.ndarray, raw: dict[int, np.ndarray | None]) -> list[np.ndarray]:
        """The planner's polylines (none where it finds none), as :meth:`plan_polylines` describes, shortest
        first: ``planner_starts`` runs, then, while none has found a path or the shortest path found is longer
        than ``detour`` times the straight start-goal distance, up to ``planner_retries`` more runs (each with
        its own ``planner_seconds``), of which the ``planner_starts`` shortest paths are kept. *raw* holds each
        run's path before shortcutting (RRT-Connect's): a run whose raw path is still free for the spheres
        (grown since) is only shortcut again, not planned again; the dict is updated."""
        from .rrt_connect import joint_path_length

        o = self.options
        straight = float(np.linalg.norm(goal - start))
        found: list[np.ndarray] = []
        for k in range(o.planner_starts + o.planner_retries):
            if k >= o.planner_starts and found and min(map(joint_path_length, found)) <= o.detour * straight:
                break
            path = self._plan_once(k, start, goal, raw)
            found.extend([] if path is None else [path])
        return sorted(found, key=joint_path_length)[:o.planner_starts]

    def _plan_once(self, k: int, start: np.ndarray, goal: np.ndarray, raw: dict[int, np.ndarray | None]
                   ) -> np.ndarray | None:
        """Planning run *k* of :meth:`_plan`, or None where it finds nothing: RRT-Connect and shortcutting from
        the Generator of ``planner_seed`` (run 0) or of the entropy ``[planner_seed, k]`` (streams independent
        of other seeds' runs); OMPL's from the seed ``planner_seed + k``."""
        from .rrt_connect import rrt_connect, shortcut

        o = self.options
        if o.planner == "ompl":
            from .ompl_start import ompl_rrt_connect

            return ompl_rrt_connect(self.spheres, start, goal, o.planner_seed + k, o.planner_seconds)
        rng = np.random.default_rng(o.planner_seed if k == 0 else [o.planner_seed, k])
        deadline = time.perf_counter() + o.planner_seconds
        before = raw.get(k)
        if before is None or not self.spheres.segment_free(before[:-1], before[1:], o.tau, o.max_depth).all():
            before = raw[k] = rrt_connect(self.spheres, start, goal, rng, tau=o.tau, max_depth=o.max_depth,
                                          deadline=deadline).path
        if before is None:
            return None
        return shortcut(before, self.spheres, rng, tau=o.tau, max_depth=o.max_depth, deadline=deadline)

    def describe_route(self, points: np.ndarray) -> dict[str, Any]:
        tip = self.robot.end_effector(points)
        return {"joint_names": list(self.world.robot.kinematics.joint_names), "joint_path": points.tolist(),
                "end_effector_length": float(np.linalg.norm(np.diff(tip, axis=0), axis=1).sum())}

    def draw_routes(self, scenario: Scenario, routes: list[tuple[str, np.ndarray, bool]]) -> Any:
        """path.png: the arm at poses along the first verified route in its scene (:mod:`.drawing`)."""
        from .drawing import ArmDrawing  # here: matplotlib is imported only to draw

        return ArmDrawing(self.robot, self.world.scene.shapes).draw_routes(scenario, routes)

    def animate_routes(self, scenario: Scenario, routes: list[tuple[str, np.ndarray, bool]], path: str) -> bool:
        """``--animate``: the GIF of the arm along that route (:mod:`.drawing`)."""
        from .drawing import ArmDrawing

        return ArmDrawing(self.robot, self.world.scene.shapes).animate_routes(scenario, routes, path)


class ArmChecker(Checker):
    """Robot scenarios: the arm as collision spheres in the search, its meshes (fcl) in verification."""

    name = "arm"
    description = "robot scenarios: the arm's collision spheres in the search, its meshes (fcl) in verification"
    dims = ANY_DIMS
    compiles_worlds = True
    dependencies = ("python-fcl", "trimesh")

    @dataclasses.dataclass(frozen=True)
    class Options:
        #: the distance (metres) every collision sphere keeps from the scene and from the other links.
        clearance: float = 0.005
        #: the segment test's tolerance (metres): a piece passing within about this of the clearance is rejected.
        tau: float = 0.002
        #: the segment test's halvings before a piece not proven free counts as colliding (conservative).
        max_depth: int = 8
        #: the mesh verification's tolerance (metres): the scene is grown by it, poses checked at 2 x it.
        verify_tau: float = 0.002
        #: the warm start's planner: curveplan's batched RRT-Connect + shortcuts (its edges proven free by the
        #: continuous segment test), or OMPL's RRTConnect + simplifyMax (the optional ompl extra; discrete edges).
        planner: Literal["rrt-connect", "ompl"] = "rrt-connect"
        #: the warm start: how many planning runs' paths it fits (the shortest, when it retries).
        planner_starts: int = 1
        #: the warm start's seed (a problem's warm start is the same whatever the optimizer's seed).
        planner_seed: int = 0
        #: more planning runs (other seeds) while none has found a path or the shortest is longer than ``detour``
        #: times the straight start-goal distance: a first path that winds (through a cage) is often several
        #: times longer than another run's, and the families' fits of it collide; and a run that finds nothing
        #: within its time is often one seed's bad luck (docs/manipulator.md).
        planner_retries: int = 2
        #: see ``planner_retries``.
        detour: float = 2.0
        #: the most seconds each warm-start planning run (RRT-Connect, then shortcutting) takes.
        planner_seconds: float = 30.0
        #: how many times the warm start may grow the spheres where its polylines fail the mesh verification,
        #: and plan again (:meth:`ArmCollisionModel.plan_polylines`); 0: the spherized URDF as it is.
        cover_rounds: int = 3

        def __post_init__(self) -> None:
            require_range(self.clearance, "clearance", 0.0, 1.0)
            require_range(self.tau, "tau", 1e-6, 1.0)
            require_range(self.max_depth, "max_depth", 0, 30)
            require_range(self.verify_tau, "verify_tau", 1e-6, 1.0)
            require_range(self.planner_starts, "planner_starts", 0, 64)
            require_range(self.planner_seed, "planner_seed", 0)
            require_range(self.planner_retries, "planner_retries", 0, 64)
            require_range(self.detour, "detour", 1.0)
            require_range(self.planner_seconds, "planner_seconds", 0.0, 86400.0)
            require_range(self.cover_rounds, "cover_rounds", 0, 20)

    def _compile(self, scenario: Scenario) -> CollisionModel:
        if self.options.planner == "ompl":
            try:
                import ompl  # noqa: F401
            except ImportError:
                raise InapplicableError("planner = \"ompl\" needs the optional ompl package (pip install "
                                        "curveplan[ompl])") from None
        world = scenario.world
        model = None if world is None else world.model
        if not isinstance(model, ArmWorld):
            raise InapplicableError("checker 'arm' compiles robot scenarios only ([scenario] robot = \"panda\", or a "
                                    "URDF file)")
        return ArmCollisionModel(scenario, model, self.options)
