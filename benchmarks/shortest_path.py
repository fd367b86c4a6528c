"""Benchmark: the cost of the lower bound, ``curveplan.shortest_path``, at 10, 100 and 1,000 obstacle vertices.

Scenes of m regular pentagons (5 m vertices) on a jittered grid in the 10 x 10 box, start and goal at
opposite corners, clearance 0 and 0.05; the time of ``shortest_path`` (the visibility graph and scipy's
Dijkstra; computed once per problem, cached per process by the engine) and of ``shortest_paths`` with the
warm start's four homotopy classes (the detours of curveplan.homotopy). Best of --repeat
calls, each on a fresh scenario object (the engine's cache is not involved: these are the functions
themselves).

Run:  python benchmarks/shortest_path.py [--repeat 3]   (the output goes into docs/warm-start.md)
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

import curveplan
from curveplan.shortest_path import clear_cache, shortest_path, shortest_paths
from curveplan.warm_start import HOMOTOPY_CLASSES

#: Obstacle vertex counts measured, 5 per pentagon.
VERTICES = (10, 100, 1000)


def grid_cells(count: int, rng: np.random.Generator) -> Iterator[tuple[np.ndarray, float]]:
    """The centres of *count* cells of a square grid over (0.5, 9.5)^2, each moved at random within 0.15 cell
    widths, with the cell width: drawn one at a time, so that a caller may draw more between two cells."""
    side = math.ceil(math.sqrt(count))
    cell = 9.0 / side
    for index in range(count):
        row, col = divmod(index, side)
        yield 0.5 + cell * (np.array([col, row]) + 0.5) + rng.uniform(-0.15, 0.15, 2) * cell, cell


def pentagons(count: int, seed: int = 0) -> dict[str, Any]:
    """A scenario table of *count* regular pentagons, one per cell of a square grid over (0.5, 9.5)^2, each
    of radius 0.3 cell widths, rotated and moved within its cell at random (so they never overlap)."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for centre, cell in grid_cells(count, rng):
        angles = rng.uniform(0, 2 * np.pi) + np.arange(5) * 2 * np.pi / 5
        vertices = centre + 0.3 * cell * np.column_stack([np.cos(angles), np.sin(angles)])
        obstacles.append({"kind": "polygon", "vertices": vertices.round(6).tolist()})
    return {"bounds": [0, 10, 0, 10], "start": [0.1, 0.1], "goal": [9.9, 9.9], "obstacles": obstacles}


def best(call: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """The fastest of *repeat* calls, in seconds, and the last call's answer."""
    seconds, out = math.inf, None
    for _ in range(repeat):
        clear_cache()
        started = time.perf_counter()
        out = call()
        seconds = min(seconds, time.perf_counter() - started)
    return seconds, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"Made by `python benchmarks/shortest_path.py --repeat {args.repeat}` (curveplan {curveplan.__version__}); "
          "seconds, best of the repeats.\n")
    print("| obstacle vertices | obstacles | clearance | graph nodes | shortest_path (s) | bound / straight | "
          f"shortest_paths, {HOMOTOPY_CLASSES} classes (s) | classes found |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for vertices in VERTICES:
        table = pentagons(vertices // 5)
        for clearance in (0.0, 0.05):
            def scenario() -> curveplan.Scenario:
                return curveplan.load_config({"scenario": table, "optimizer": {"name": "gwo"}}).scenario

            one, path = best(lambda: shortest_path(scenario(), clearance), args.repeat)
            some, paths = best(lambda: shortest_paths(scenario(), HOMOTOPY_CLASSES, clearance), args.repeat)
            straight = math.dist(table["start"], table["goal"])
            nodes = "-" if path.polyline is None else _nodes(scenario(), clearance)
            print(f"| {vertices} | {vertices // 5} | {clearance} | {nodes} | {one:.4f} | "
                  f"{path.length / straight:.4f} | {some:.3f} | {len(paths)} |", flush=True)


def _nodes(scenario: curveplan.Scenario, clearance: float) -> int:
    """How many nodes the visibility graph has (start, goal and the region's convex vertices)."""
    from curveplan.shortest_path import scenario_visibility

    return len(scenario_visibility(scenario, clearance).nodes)


if __name__ == "__main__":
    main()
