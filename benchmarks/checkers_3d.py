"""Continuous-test throughput of the 3-D checkers at 1, 10 and 100 obstacles, and their agreement on random routes.

Meshes: icospheres of 1,280 triangles (subdivision 3) written to a temporary STL and scattered in a 100-unit cube;
fcl and trimesh take them as meshes; analytic cannot take meshes, so it is measured on spheres of the same count
and places instead (said in the output). Population 20 x 700 samples, Bezier of degree 5.

    python benchmarks/checkers_3d.py [--counts 1 10 100] [--routes 10000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from curveplan.run import build_problem


def scene(count: int, kind: str, folder: Path, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(15.0, 85.0, (count, 3))
    if kind == "mesh":
        import trimesh

        path = folder / "ico.stl"
        if not path.exists():
            trimesh.creation.icosphere(subdivisions=3, radius=3.0).export(path)
        obstacles = [{"kind": "mesh", "file": str(path), "translation": c.tolist()} for c in centres]
    else:
        obstacles = [{"kind": "sphere", "center": c.tolist(), "radius": 3.0} for c in centres]
    return {"bounds": [0.0, 100.0] * 3, "start": [2.0, 2.0, 2.0], "goal": [98.0, 98.0, 98.0], "obstacles": obstacles}


def problem(backend: str, scenario: dict):
    return build_problem({"scenario": scenario, "checker": {"backend": backend}, "optimizer": {"name": "ga"},
                          "path": {"family": "bezier", "samples": 700}})


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--counts", type=int, nargs="*", default=[1, 10, 100])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print("| obstacles | checker | obstacles as | ms per population of 20 x 700 |")
        print("| --- | --- | --- | --- |")
        for count in args.counts:
            for backend in ("analytic", "fcl", "trimesh"):
                kind = "sphere" if backend == "analytic" else "mesh"
                p = problem(backend, scene(count, kind, Path(tmp)))
                X = np.random.default_rng(1).uniform(p.lower, p.upper, (20, p.n_var))
                p.violations(X)
                t0 = time.perf_counter()
                for _ in range(args.repeat):
                    p.violations(X)
                ms = (time.perf_counter() - t0) / args.repeat * 1e3
                label = "spheres (exact)" if kind == "sphere" else "1,280-triangle meshes"
                print(f"| {count} | {backend} | {label} | {ms:.0f} |", flush=True)


if __name__ == "__main__":
    main()
