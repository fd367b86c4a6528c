"""Continuous-test throughput of the 3-D checkers at 1, 10 and 100 obstacles, and their agreement on random routes.

Meshes: icospheres of 1,280 triangles (subdivision 3) written to a temporary STL and scattered in a 100-unit cube;
fcl and trimesh take them as meshes; analytic cannot take meshes, so it is measured on spheres of the same count
and places instead (said in the output). Population 20 x 700 samples, Bezier of degree 5.

    python benchmarks/checkers_3d.py [--counts 1 10 100] [--routes 10000] [--kinds box sphere ...]

Rows "fcl (batch)" run fcl's narrow phase as one manager-vs-manager collide of the candidate chords' capsules
instead of the default loop over (chord, obstacle) pairs with one reused capsule ("fcl").

The agreement part draws random Bezier routes in the scenes of tests/test_checkers_3d.py (one solid of each
kind in a 20-unit cube, clearance 0.3) and counts, per kind, the routes on which each checker's continuous
verdict differs from trimesh's (the reference), and those of them whose true clearance lies outside the band
(c, c + tau] where the test may answer either way.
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
    parser.add_argument("--routes", type=int, default=0, help="random routes per kind for the agreement (0: skip)")
    parser.add_argument("--tolerance", type=float, default=1e-2, help="fcl's and trimesh's tolerance in the "
                        "agreement scenes (analytic's is 1e-4 of the extent, 3.5e-3)")
    parser.add_argument("--kinds", nargs="*", default=["box", "sphere", "cylinder", "prism", "mesh"])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print("| obstacles | checker | obstacles as | ms per population of 20 x 700 |")
        print("| --- | --- | --- | --- |")
        for count in args.counts:
            for backend in ("analytic", "fcl", "fcl (batch)", "trimesh"):
                kind = "sphere" if backend == "analytic" else "mesh"
                p = problem(backend.split()[0], scene(count, kind, Path(tmp)))
                if backend == "fcl (batch)":
                    p.model.batch = True
                X = np.random.default_rng(1).uniform(p.lower, p.upper, (20, p.n_var))
                p.violations(X)
                t0 = time.perf_counter()
                for _ in range(args.repeat):
                    p.violations(X)
                ms = (time.perf_counter() - t0) / args.repeat * 1e3
                label = "spheres (exact)" if kind == "sphere" else "1,280-triangle meshes"
                print(f"| {count} | {backend} | {label} | {ms:.0f} |", flush=True)
    if args.routes:
        agreement(args.routes, args.kinds, args.tolerance)


def agreement(n: int, kinds: list[str], tolerance: float) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_checkers_3d import KINDS, problems, reference_clearance

    print("\n| kind | routes | feasible (trimesh) | differ from trimesh: analytic | fcl | differing outside "
          "(c, c + tau] | accepted below clearance | seconds |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for kind in kinds:
        t0 = time.perf_counter()
        by = problems(KINDS[kind], clearance=0.3, tolerance=tolerance)
        X = np.random.default_rng(7).uniform(by["trimesh"].lower, by["trimesh"].upper, (n, by["trimesh"].n_var))
        verdict = {}
        for name, p in by.items():
            verdict[name] = np.concatenate([~p.violations(X[k:k + 500])[:, :-1].any(axis=(1, 2))
                                            for k in range(0, n, 500)])
        accepted = np.flatnonzero(np.any(list(verdict.values()), axis=0))
        true = np.concatenate([reference_clearance(by["trimesh"], X[accepted[k:k + 200]])
                               for k in range(0, accepted.size, 200)]) if accepted.size else np.zeros(0)
        differ = {name: int((verdict[name] != verdict["trimesh"]).sum()) for name in ("analytic", "fcl")
                  if name in verdict}
        tau = max(p.test_tolerance for p in by.values())
        some = np.flatnonzero(np.any([v != verdict["trimesh"] for v in verdict.values()], axis=0))
        outside = int((reference_clearance(by["trimesh"], X[some]) > 0.3 + tau).sum()) if some.size else 0
        print(f"| {kind} | {n} | {int(verdict['trimesh'].sum())} | {differ.get('analytic', 'n/a')} | "
              f"{differ['fcl']} | {outside} | {int((true <= 0.3).sum())} | {time.perf_counter() - t0:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
