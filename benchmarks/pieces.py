"""Benchmark of the broad phase (issue 9): the samples test (``inside``) against the continuous test
(``pieces_violate``) per checker at 1, 10, 100 and 1,000 obstacles, and at the paper's setting.

Run ``python benchmarks/pieces.py`` (add ``--default`` to time the base class's ``pieces_violate``, which
compares every segment's exact distance to every obstacle: the figures before the broad phase). It prints
markdown tables (kept in docs/checkers.md and docs/performance.md). Not a test.

Scenes are benchmarks/checkers.py's random ``mix`` in a 10 x 10 box (bounds 1 beyond it); routes are random
cubic Beziers of 700 samples at populations 20 and 2,000. "points/s" counts samples tested by ``inside``;
"segments/s" counts the 699 chords per route tested by ``pieces_violate`` with radius 1e-3 (the primitive
alone: the continuous test itself joins every ``chord_stride``-th sample, see benchmarks/continuous.py).
"first inside" is the first point test of a population of 20, with what it builds on first use (the raster
among more than 16 obstacles). A cell is "-" where a run was skipped (the reason is printed below the table).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

import curveplan
from curveplan import CollisionModel

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from checkers import BACKENDS, mix, timed  # noqa: E402  (the sibling benchmark's scene generator)

RADIUS = 1e-3
#: The base class's pieces_violate builds a float (P, m, N) array: skip it beyond this many entries.
DEFAULT_LIMIT = 2e8


def config(obstacles: list[dict], backend: str) -> dict:
    return {"scenario": {"bounds": [-1, 11, -1, 11], "start": [0, 0], "goal": [10, 10], "obstacles": obstacles},
            "checker": {"backend": backend}, "optimizer": {"name": "ga"}}


def scaling(default: bool) -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(0.0, 10.0, (2000, 4))
    skipped: list[str] = []
    print("| obstacles | backend | compile (ms) | first inside, P = 20 (ms) | inside points/s, P = 20 | P = 2,000 "
          "| pieces_violate segments/s, P = 20 | P = 2,000 |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for m in (1, 10, 100, 1000):
        obstacles = mix(m, rng)
        for be in BACKENDS:
            t = time.perf_counter()
            pr = curveplan.build_problem(config(obstacles, be))
            compile_s = time.perf_counter() - t
            model = pr.model
            pieces = (lambda a, b, r: CollisionModel.pieces_violate(model, a, b, r)) if default \
                else model.pieces_violate
            t = time.perf_counter()
            model.inside(pr.family.points(X[:20]))  # builds what the point test builds on first use
            first_s = time.perf_counter() - t
            inside, cont = [], []
            for P in (20, 2000):
                pts = pr.family.points(X[:P])
                a, b, r = pts[:, :-1], pts[:, 1:], np.full(P, RADIUS)
                slow = P == 2000 and (be == "fcl" or m == 1000)
                inside.append(P * pts.shape[1] / timed(lambda: model.inside(pts), 1 if slow else 10))
                if default and P * m * a.shape[1] > DEFAULT_LIMIT:
                    cont.append(math.nan)
                    skipped.append(f"{be}, {m} obstacles, P = {P}: the default's (P, m, N) float array "
                                   f"({P * m * a.shape[1] * 8 / 2**30:.1f} GiB) and its time")
                    continue
                cont.append(P * a.shape[1] / timed(lambda: pieces(a, b, r), 1 if slow else 10))
            cells = [f"{v:,.0f}" if math.isfinite(v) else "-" for v in inside + cont]
            print(f"| {m} | {be} | {compile_s * 1e3:.1f} | {first_s * 1e3:.1f} | " + " | ".join(cells) + " |",
                  flush=True)
    for line in skipped:
        print(f"\nskipped: {line}")


def paper(default: bool) -> None:
    """The paper's setting: 20 routes of 700 samples on demo/five-obstacles, one population per call."""
    rng = np.random.default_rng(2)
    print("\n| backend | samples: inside (ms) | continuous: pieces_violate (ms) | continuous / samples |")
    print("|---|---:|---:|---:|")
    for be in BACKENDS:
        pr = curveplan.build_problem({"scenario": {"name": "demo/five-obstacles"}, "checker": {"backend": be},
                                      "optimizer": {"name": "ga"}})
        model = pr.model
        pieces = (lambda a, b, r: CollisionModel.pieces_violate(model, a, b, r)) if default \
            else model.pieces_violate
        X = rng.uniform(pr.lower, pr.upper, (20, pr.n_var))
        pts = pr.family.points(X)
        a, b, r = pts[:, :-1], pts[:, 1:], np.full(20, RADIUS)
        s = timed(lambda: model.inside(pts), 20)
        c = timed(lambda: pieces(a, b, r), 20)
        print(f"| {be} | {s * 1e3:.3f} | {c * 1e3:.3f} | {c / s:.2f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--default", action="store_true", help="time the base class's pieces_violate")
    args = parser.parse_args()
    print(f"pieces_violate: {'CollisionModel default (distance <= radius)' if args.default else 'backends'}\n")
    paper(args.default)
    print()
    scaling(args.default)


if __name__ == "__main__":
    main()
