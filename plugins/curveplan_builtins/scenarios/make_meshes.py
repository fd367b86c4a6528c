"""Writes the mesh files of the built-in 3-D scenarios (``python -m curveplan_builtins.scenarios.make_meshes``).

torus.stl: a ring of major radius 4 and tube radius 1.2 about the x axis, centred at (10, 10, 10), 1,280
triangles, made by trimesh.creation.torus; demo/mesh flies through or around it. The file is committed, so
this script only documents how it was made (and remakes it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def main() -> None:
    import trimesh

    torus = trimesh.creation.torus(major_radius=4.0, minor_radius=1.2, major_sections=40, minor_sections=16)
    turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0])  # its axis from z to x
    torus.apply_transform(turn)
    torus.apply_translation([10.0, 10.0, 10.0])
    assert torus.is_watertight and torus.volume > 0
    torus.export(Path(__file__).with_name("torus.stl"))


if __name__ == "__main__":
    main()
