"""Robot models shipped with curveplan, and the MotionBenchMaker problems that go with them.

The data are plain files (URDF, SRDF, OBJ meshes, MoveIt YAML) installed as package data; this module only says
where they are. The Panda (``panda/``) comes from the VAMP planner's resources under the Apache License 2.0
(``panda/LICENSE.txt``, provenance in ``panda/README.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["ROBOTS_DIR", "RobotFiles", "MoveItProblemFiles", "builtin_robot", "builtin_problems"]

ROBOTS_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class RobotFiles:
    """The files that describe one robot: its URDF (collision meshes), a spherized URDF and an SRDF."""

    name: str
    urdf: Path
    spherized_urdf: Path
    srdf: Path
    group: str


@dataclass(frozen=True)
class MoveItProblemFiles:
    """One MotionBenchMaker problem: a MoveIt planning scene and the motion plan request that goes with it."""

    family: str
    index: int
    scene: Path
    request: Path

    @property
    def label(self) -> str:
        """``family/NNNN``, e.g. ``box/0001``."""
        return f"{self.family}/{self.index:04d}"


_BUILTIN = {
    "panda": RobotFiles(
        name="panda",
        urdf=ROBOTS_DIR / "panda" / "panda.urdf",
        spherized_urdf=ROBOTS_DIR / "panda" / "panda_spherized.urdf",
        srdf=ROBOTS_DIR / "panda" / "panda.srdf",
        group="panda_arm",
    ),
}


def builtin_robot(name: str = "panda") -> RobotFiles:
    """The files of the built-in robot *name* (only ``"panda"`` today).

    :raises KeyError: no built-in robot has this name (the message lists the known ones).
    """
    try:
        return _BUILTIN[name]
    except KeyError:
        raise KeyError(f"no built-in robot {name!r}; known: {', '.join(sorted(_BUILTIN))}") from None


def builtin_problems(robot: str = "panda") -> list[MoveItProblemFiles]:
    """The shipped MotionBenchMaker problems of *robot*, sorted by family then index.

    A family's folder is ``problems/<family>_<robot>/`` holding ``sceneNNNN.yaml`` and ``requestNNNN.yaml``.
    """
    root = builtin_robot(robot).urdf.parent / "problems"
    suffix = f"_{robot}"
    found = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and p.name.endswith(suffix)):
        family = folder.name[: -len(suffix)]
        for scene in sorted(folder.glob("scene*.yaml")):
            number = scene.stem[len("scene"):]
            found.append(MoveItProblemFiles(family, int(number), scene, folder / f"request{number}.yaml"))
    return found
