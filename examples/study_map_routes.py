"""The figure of what each cell of a study found on one of its scenarios: the map, the shortest polyline (the
lower bound) and each cell's shortest route over the seeds (dashed where it failed verification), framed on the
routes. Made for examples/study-map.toml (docs/studies.md, "A study over a map's queries"):

    python examples/study_map_routes.py examples/study-map.toml results/study-map denver/query-625 OUT.png
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from curveplan.plotting import draw_scene, figure
from curveplan.studies import load_study


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", help="the study file")
    parser.add_argument("folder", help="the study's output folder (its runs.jsonl)")
    parser.add_argument("scenario", help="the scenario's name, e.g. denver/query-625")
    parser.add_argument("out", help="the PNG to write")
    args = parser.parse_args()
    cells = [c for c in load_study(args.study).cells if c.scenario == args.scenario]
    with open(os.path.join(args.folder, "runs.jsonl")) as lines:
        records = [r for r in map(json.loads, lines) if r["scenario"] == args.scenario]
    fig = figure(6.4, 7.0)
    ax = fig.add_subplot()
    problem = cells[0].problem()
    draw_scene(ax, problem.scenario)
    shortest = problem.shortest.polyline
    frame = [shortest]
    ax.plot(shortest[:, 0], shortest[:, 1], color="0.3", lw=1, ls=":", label=f"shortest polyline "
            f"{problem.lower_bound:.2f} (lower bound)")
    for k, cell in enumerate(cells):
        mine = [r for r in records if r["label"] == cell.label and r["params"] is not None]
        if not mine:
            continue
        best = min(mine, key=lambda r: (not r["verified"], r["length"] if r["length"] is not None else np.inf))
        family = cell.problem().family
        route = family.points(np.asarray(best["params"], float), np.linspace(0.0, 1.0, 800))[0]
        frame.append(route)
        verified = sum(bool(r["verified"]) for r in records if r["label"] == cell.label)
        state = f"ratio {best['ratio']:.4f}" if best["verified"] else "NOT verified"
        ax.plot(route[:, 0], route[:, 1], color=f"C{k}", lw=1.6, ls="-" if best["verified"] else "--",
                label=f"{cell.label}: {state} ({verified}/{len([r for r in records if r['label'] == cell.label])}"
                      " seeds verified)")
    points = np.vstack(frame)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    half = 0.55 * float(np.max(points.max(axis=0) - points.min(axis=0))) + 2.0  # a square frame round the routes
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_title(f"{args.scenario}: each cell's shortest route over the seeds", fontsize="medium")
    fig.legend(loc="outside lower center", fontsize="x-small", ncols=2)
    fig.savefig(args.out, dpi=80)


if __name__ == "__main__":
    main()
