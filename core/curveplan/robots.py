"""Robots: scenarios in the joint space of an arm, contributed by plugins (``curveplan_register_robots``).

A config plans for a robot by naming it in its scenario table instead of giving bounds, start, goal and
obstacles::

    [scenario]
    robot = "panda"                    # a registered robot, or a robot file ("arm.urdf") a robot kind reads
    moveit_scene = "scene.yaml"        # the world (relative to the config's folder)
    moveit_request = "request.yaml"    # the start and goal
    # or: problem = "box/0001"         # one of the robot's built-in problems, instead of the two files

The scenario is then d-dimensional, d the number of the planning group's joints: its bounds are the joint
limits, its start and goal the request's configurations, and its world (:attr:`curveplan.Scenario.world`) is
the :class:`RobotWorld` the robot kind built. curveplan itself knows nothing about kinematics or scene
formats: the robot kind reads the files, and a checker of the same plugin compiles the world it built into a
collision model. Path families that take any dimension (``dims = ANY_DIMS``) plan in that space.
"""

from __future__ import annotations

import abc
import dataclasses
import os
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

from .errors import ConfigError
from .options import NoOptions, check_value

if TYPE_CHECKING:
    from .registry import Registry

__all__ = ["Robot", "RobotSpec", "RobotWorld", "ROBOT_KEYS", "ROBOT_FILE_KEYS", "robot_world"]

#: The ``[scenario]`` keys of a robot scenario; ``robot`` is the one that makes a scenario a robot's.
ROBOT_KEYS = ("robot", "srdf", "group", "spherized_urdf", "moveit_scene", "moveit_request", "problem")

#: The keys among :data:`ROBOT_KEYS` that name files, taken relative to the config's folder.
ROBOT_FILE_KEYS = ("srdf", "spherized_urdf", "moveit_scene", "moveit_request")


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """What a ``[scenario]`` table says about its robot, files as absolute paths; None where not given.

    :param robot: the registered robot's name (``"panda"``), or the robot file's absolute path.
    :param kind: the name of the robot kind that reads it (the robot's own name for a registered robot).
    """

    robot: str
    kind: str
    srdf: str | None = None
    group: str | None = None
    spherized_urdf: str | None = None
    moveit_scene: str | None = None
    moveit_request: str | None = None
    problem: str | None = None

    @property
    def file(self) -> str | None:
        """The robot file, when the table named one (``robot = "arm.urdf"``), else None."""
        return self.robot if self.robot != self.kind else None

    def to_dict(self) -> dict[str, str]:
        """The keys as a scenario table writes them back (absolute paths), those not given left out."""
        return {k: v for k in ROBOT_KEYS if (v := getattr(self, k)) is not None}


@dataclasses.dataclass(frozen=True, eq=False)
class RobotWorld:
    """A scenario's world in a robot's joint space, built by a :class:`Robot` kind.

    Compared and hashed by identity (a scenario holding it is one problem); plain data goes through
    :attr:`spec`, which :meth:`curveplan.Scenario.to_dict` writes back.

    :param spec: the table's robot keys, from which the world was built.
    :param robot: the robot's name, for labels.
    :param joint_names: the planning group's joints, in the order of the scenario's coordinates.
    :param lower: the joint limits (d,), the scenario's bounds.
    :param upper: the upper joint limits (d,).
    :param start: the start configuration (d,).
    :param goal: the goal configuration (d,).
    :param model: the plugin's own description of robot and scene, read by its checker (opaque to curveplan).
    :param label: the problem's name (``"panda/box/0001"``), the scenario's default name.
    """

    spec: RobotSpec
    robot: str
    joint_names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    start: tuple[float, ...]
    goal: tuple[float, ...]
    model: Any = None
    label: str = ""


class Robot(abc.ABC):
    """A robot kind, contributed through ``curveplan_register_robots``: it reads a robot and its problem
    files into a :class:`RobotWorld`.

    A registered robot (``robot = "panda"``) is the kind of that name; a kind with :attr:`suffixes` also reads
    robot files ending in one of them (``robot = "arm.urdf"``). A kind's checker (a :class:`curveplan.Checker`
    of the same plugin) compiles the worlds it builds.

    :cvar name: the robot's name in configs (lowercase, ``[a-z0-9_-]``).
    :cvar description: one line for ``curveplan plugins``.
    :cvar suffixes: the robot-file suffixes the kind reads (``(".urdf",)``); empty for a robot of its own.
    :cvar problems: the names of the robot's built-in problems (``problem = "box/0001"``).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    suffixes: ClassVar[tuple[str, ...]] = ()
    problems: ClassVar[tuple[str, ...]] = ()
    Options: ClassVar[type] = NoOptions
    dependencies: ClassVar[tuple[str, ...]] = ()

    @classmethod
    @abc.abstractmethod
    def world(cls, spec: RobotSpec, prefix: str = "scenario") -> RobotWorld:
        """Read the robot and the problem *spec* names into a world.

        :raises ConfigError: a file is missing or malformed, a key is missing or wrong; naming the file (its
            ``source``) and the key (under *prefix*: ``scenario.moveit_request``, or the file's own key).
        """


def robot_world(table: Mapping[str, Any], robots: Registry[type[Robot]] | None, prefix: str = "scenario",
                base: str | os.PathLike[str] | None = None) -> RobotWorld:
    """The world of a robot scenario table (its :data:`ROBOT_KEYS`), read by the robot kind its ``robot``
    names, or whose suffix ends the robot file's name. Relative file names are taken from the folder *base*.

    :raises ConfigError: naming the key (under *prefix*) and, for a file's contents, the file.
    """
    if robots is None:
        raise ConfigError(f"{prefix}.robot", "robot scenarios need the robot registry (from_table(..., robots=...))")
    name = check_value(table["robot"], str, f"{prefix}.robot")
    values: dict[str, str | None] = {}
    for key in ROBOT_KEYS[1:]:
        value = table.get(key)
        value = None if value is None else check_value(value, str, f"{prefix}.{key}")
        if value is not None and key in ROBOT_FILE_KEYS:
            value = os.path.abspath(os.path.join(base or os.curdir, value))
        values[key] = value
    if name in robots.names():
        kind, robot = name, name
    else:
        readers = [(s, n) for n in robots.names() for s in robots.get(n).suffixes if name.lower().endswith(s)]
        if not readers:
            suffixes = sorted({s for n in robots.names() for s in robots.get(n).suffixes})
            try:
                robots.get(name)  # the registry's message: the known names, the closest one
            except LookupError as err:
                raise ConfigError(f"{prefix}.robot", f"{err}; or a robot file ending in "
                                  f"{', '.join(suffixes) or '(no robot kind reads files)'}") from None
        kind = max(readers)[1]  # the longest matching suffix
        robot = os.path.abspath(os.path.join(base or os.curdir, name))
        if not os.path.isfile(robot):
            raise ConfigError(f"{prefix}.robot", f"no such robot file: {robot}")
    cls = robots.get(kind)
    if values["problem"] is not None:
        for key in ("moveit_scene", "moveit_request"):
            if values[key] is not None:
                raise ConfigError(f"{prefix}.{key}", "give problem = \"NAME\" or the scene and request files, "
                                  "not both")
        if values["problem"] not in cls.problems:
            raise ConfigError(f"{prefix}.problem", f"robot {kind!r} has no built-in problem {values['problem']!r}; "
                              f"known: {', '.join(cls.problems) or 'none'}")
    else:
        for key in ("moveit_scene", "moveit_request"):
            if values[key] is None:
                raise ConfigError(f"{prefix}.{key}", "missing: a robot scenario needs moveit_scene and "
                                  "moveit_request (files), or problem = \"NAME\" of the robot's built-in ones"
                                  + (f" ({', '.join(cls.problems)})" if cls.problems else ""))
            if not os.path.isfile(values[key] or ""):
                raise ConfigError(f"{prefix}.{key}", f"no such file: {values[key]}")
    spec = RobotSpec(robot=robot, kind=kind, **values)
    world = cls.world(spec, prefix)
    if not isinstance(world, RobotWorld):
        raise TypeError(f"robot kind {kind!r}: world() must give a curveplan.RobotWorld, got {type(world).__name__}")
    return world
