"""Does fcl on meshes get slower with fewer samples? Whole runs and the continuous test's cost against the
number of samples, on demo/mesh's geometry with its ring remeshed finer (issue 23).

The ring is demo/mesh's torus (major radius 4, tube 1.2, about the x axis at (10, 10, 10)) made by
``trimesh.creation.torus`` at 1,280, 5,120 and 20,480 triangles, behind demo/mesh's ball; the route is a cubic
B-spline of 4 free control points (examples/mesh.toml), the continuous test, fcl, the graded constraint, GA and
GWO at 20 x 25. For each mesh and sample count it reports the median over the seeds of the whole run's time and
its search and verification, with the continuous test's chord stride k, the calls to fcl's
``pieces_violate`` (a call per batch of chords: the base pass, then one per refinement), the chords (capsules)
they test and the microseconds per capsule.

    python benchmarks/mesh_samples.py [--faces 1280 5120 20480] [--samples 150 300 500 700 1000 2000]
                                      [--seeds 3] [--optimizers ga gwo]

Why the cost can depend on the samples at all: a chord between two samples strays from its curve by at most
delta = h^2 M / 8 (h the parameter step, M the curve's acceleration bound), so the continuous test grows each
obstacle by delta; with fewer samples delta grows as 1 / n^2, the capsules get fat, a fat capsule near the
mesh overlaps more of its BVH's boxes (fcl walks more of the tree per capsule), and the chords the base pass
cannot decide are refined (more calls). The chord stride k (``RouteProblem.chord_stride``) takes every k-th
sample so that most routes need no refinement: above a few hundred samples the chords the test uses no longer
depend on the sample count, which is why the cost stops growing with it.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from curveplan.run import build_problem, loaded_config, run_one
from curveplan_builtins.checkers import _fcl3d

_STATS: Counter[str] = Counter()
_ORIGINAL = _fcl3d.Fcl3dModel.pieces_violate


def _counted(self: Any, a: np.ndarray, b: np.ndarray, radius: np.ndarray) -> np.ndarray:
    start = time.perf_counter()
    out = _ORIGINAL(self, a, b, radius)
    _STATS["seconds"] += time.perf_counter() - start
    _STATS["calls"] += 1
    _STATS["capsules"] += a.shape[0] * a.shape[1]
    return out


def ring(faces: int, folder: Path) -> Path:
    """demo/mesh's torus with about *faces* triangles (2 x major x minor sections, major = 2.5 x minor)."""
    import trimesh

    minor = max(4, round((faces / 5.0) ** 0.5))
    torus = trimesh.creation.torus(major_radius=4.0, minor_radius=1.2, major_sections=int(2.5 * minor),
                                   minor_sections=minor)
    torus.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0.0, 1.0, 0.0]))
    torus.apply_translation([10.0, 10.0, 10.0])
    path = folder / f"torus-{len(torus.faces)}.stl"
    torus.export(path)
    return path


def config(mesh: Path, samples: int, optimizer: str, seed: int) -> dict[str, Any]:
    return {
        "scenario": {"name": "mesh-samples", "bounds": [0.0, 20.0] * 3, "start": [1.0, 10.0, 10.0],
                     "goal": [19.0, 10.0, 10.0],
                     "obstacles": [{"kind": "sphere", "center": [5.5, 10.0, 10.0], "radius": 2.0},
                                   {"kind": "mesh", "file": str(mesh)}]},
        "path": {"family": "bspline", "control_points": 4, "samples": samples},
        "checker": {"backend": "fcl", "test": "continuous"},
        "objective": {"constraint": "graded"},
        "optimizer": [{"name": optimizer, "population": 20, "iterations": 25, "seed": seed}],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, nargs="*", default=[1280, 5120, 20480])
    parser.add_argument("--samples", type=int, nargs="*", default=[150, 300, 500, 700, 1000, 2000])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--optimizers", nargs="*", default=["ga", "gwo"])
    args = parser.parse_args()
    _fcl3d.Fcl3dModel.pieces_violate = _counted  # type: ignore[method-assign]
    print("| triangles | optimizer | samples | k | run s | search s | verify s | fcl calls | capsules "
          "| us per capsule | verified |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for faces in args.faces:
            mesh = ring(faces, Path(tmp))
            triangles = mesh.stem.split("-")[1]
            for optimizer in args.optimizers:
                for samples in args.samples:
                    rows = []
                    for seed in range(1, args.seeds + 1):
                        cfg = loaded_config(config(mesh, samples, optimizer, seed))
                        _STATS.clear()
                        result = run_one(cfg)
                        rows.append((result.seconds, result.search_seconds, result.verify_seconds,
                                     _STATS["calls"], _STATS["capsules"], _STATS["seconds"],
                                     bool(result.evaluation is not None and result.evaluation.verified)))
                    stride = build_problem(cfg).chord_stride
                    med = [statistics.median(r[i] for r in rows) for i in range(6)]
                    per = 1e6 * sum(r[5] for r in rows) / max(1, sum(r[4] for r in rows))
                    print(f"| {triangles} | {optimizer} | {samples} | {stride} | {med[0]:.2f} | {med[1]:.2f} "
                          f"| {med[2]:.2f} | {med[3]:.0f} | {med[4]:.0f} | {per:.1f} "
                          f"| {sum(r[6] for r in rows)}/{len(rows)} |", flush=True)


if __name__ == "__main__":
    main()
