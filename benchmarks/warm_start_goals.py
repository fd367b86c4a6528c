"""The goals of issue 10, measured: does ``init = "shortest-path"`` find verified, near-best routes?

For each case (a scene and a path family) and each optimizer, both ``[optimizer] init`` values run on the
same seeds at population 40 and 100 iterations (``warm_start.BUDGET``), graded constraint, analytic checker,
continuous test (every feasible route is verified), 700 samples. Per optimizer and init: the share of seeds
with a verified route, the median ratio (length / lower bound, ``curveplan.shortest_path``) over them, and its
gap to the *reference*: the best verified ratio of a few seeds of every optimizer and init at 10x the
iterations (10x the evaluations) and of every run at the budget (what a run reaches at 1x is within reach
of 10x). The goals, for shortest-path init: verified on at least 99% of the seeds
and a median ratio within 0.5% of the reference, wherever the family can express a collision-free route (a
case where no run at all, 1x or 10x, finds one is reported as such and left out).

Time to ratio 1.05, 1.01 and 1.005: the run's best fitness after every iteration (the engine's callback; under
the graded constraint a fitness > 0 is 1 / length of a feasible, hence verified, route) with the wall time at
that callback, measured from the solver's start (``RunResult.search_seconds + polish_seconds`` less the time
after the last callback). Shortest-path init adds the warm start's one-off cost per problem (the shortest
paths of several homotopy classes and margins, and their fits; ``curveplan.warm_start.starts``), timed once
per case.

Scenes generated from a seed (``field``, ``corridor``, ``gaps``): see :func:`field_scene`,
:func:`corridor_scene`, :func:`gaps_scene`; ``--scenes`` prints them as TOML scenario tables.

Run (every default case and optimizer; one BLAS thread; several hours on a shared 2-core machine, the
generated scenes being the dearest):

    OPENBLAS_NUM_THREADS=1 nice -n 19 python benchmarks/warm_start_goals.py \\
        --raw docs/warm-start-goals-runs.jsonl > docs/warm-start-goals-output.md

The figures in docs/warm-start.md were made in parts, to fit in the time: the first measurement by that
command stopped during gen/corridor-1 (its raw file holds demo/slalom and the paper's five cases), and beside it

    ... warm_start_goals.py --cases gen/field-4 --optimizers gwo,de --raw docs/warm-start-goals-runs-field-gwo-de.jsonl
    ... warm_start_goals.py --cases gen/gaps-1 --raw docs/warm-start-goals-runs-gaps.jsonl
    ... warm_start_goals.py --cases gen/corridor-1 --optimizers gwo --raw docs/warm-start-goals-runs-corridor-gwo.jsonl

then every shortest-path cell again after each change of the warm start (``--inits shortest-path --cases
...``, in two or three processes), the random cells not run before, and the second generated scenes
(``--inits random --seeds 20``); docs/warm-start.md, "Files", lists the raw files and what each holds, and
``warm_start_goals.py --tables-from`` them in that order gives the tables.

``--quick`` (3 seeds, 1 reference seed) checks the script in a few minutes; ``--cases demo/slalom,paper/c``
picks cases by name (a name or its prefix); ``--list`` prints the case names.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import shapely
from warm_start import BUDGET

import curveplan
import curveplan.warm_start

#: The optimizers compared (``curveplan plugins``); hybrid and random are left out for time.
OPTIMIZERS = ("gwo", "de", "cma", "ga")
INITS = ("random", "shortest-path")
#: The ratios whose first reaching time is reported.
TARGETS = (1.05, 1.01, 1.005)
#: The goals: verified share for shortest-path init, and the median's largest gap to the reference.
GOAL_VERIFIED = 0.99
GOAL_GAP = 0.005
#: The reference's budget: this many times the iterations, at the same population.
REFERENCE_FACTOR = 10
#: The reference runs' seeds start here, apart from the measured seeds 0 ... N-1.
REFERENCE_SEED0 = 10_000
CONSTRAINT = "graded"
BSPLINE6 = {"family": "bspline", "control_points": 6}
BEZIER3 = {"family": "bezier"}
PAPER_CASES = ("paper/rectangle", "paper/circle", "paper/triangle", "paper/curve-two-lines", "paper/two-curves",
               "paper/combination-1", "paper/combination-2")
#: The seeds the generated scenes are drawn from, two scenes per kind: 1 and 2, except the fields': 4 and 8,
#: the two of seeds 1-15 whose shortest paths are the most winding (bound / distance 1.029 and 1.018; in the
#: others the obstacles leave an almost straight way through, 1.000-1.017, and most are below 1.008).
SCENE_SEEDS = {"field": (4, 8), "corridor": (1, 2), "gaps": (1, 2)}
#: An optimizer table for configs that are only built, never run.
_PROBE = {"name": "gwo", "population": 4, "iterations": 1}
#: How many obstacles the field draws at most before it gives up.
_ATTEMPTS = 100_000
#: The bounds of every generated scene.
_BOX = (0.0, 10.0, 0.0, 10.0)


# --- generated scenes --------------------------------------------------------------------------------------

def field_scene(seed: int) -> dict[str, Any]:
    """A random field of 20-50 non-overlapping obstacles, about half circles and half convex polygons of 3-6
    vertices, in the 10 x 10 box from (0.5, 0.5) to (9.5, 9.5); clearance 0.

    Every obstacle lies in a disc of radius 0.35-0.8 around its centre; discs keep 0.2 apart, 0.4 from start
    and goal and 0.05 inside the box, so the obstacles never overlap and the ends are free. Drawn by rejection
    from one Generator, so the scene is a function of *seed*.
    """
    rng = np.random.default_rng(seed)
    start, goal = np.array([0.5, 0.5]), np.array([9.5, 9.5])
    count = int(rng.integers(20, 51))
    discs: list[tuple[np.ndarray, float]] = []
    obstacles: list[dict[str, Any]] = []
    attempts = 0
    while len(obstacles) < count:
        attempts += 1
        if attempts > _ATTEMPTS:
            raise ValueError(f"field seed {seed}: {count} obstacles did not fit in {_ATTEMPTS} draws")
        radius = float(rng.uniform(0.35, 0.8))
        centre = rng.uniform(radius + 0.05, 10.0 - radius - 0.05, size=2)
        if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) < radius + 0.4:
            continue
        if any(np.linalg.norm(centre - c) < radius + r + 0.2 for c, r in discs):
            continue
        discs.append((centre, radius))
        if rng.random() < 0.5:
            obstacles.append({"kind": "circle", "center": _rounded(centre), "radius": round(radius, 4)})
        else:
            corners = int(rng.integers(3, 7))
            angles = np.sort(rng.uniform(0.0, 2 * np.pi, size=corners))
            vertices = centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
            obstacles.append({"kind": "polygon", "vertices": [_rounded(v) for v in vertices]})
    return _scene(f"gen/field-{seed}", f"{count} random circles and convex polygons (seed {seed})",
                  start, goal, obstacles)


def corridor_scene(seed: int) -> dict[str, Any]:
    """A corridor of width 1.0-1.4 with 3-5 turns through the 10 x 10 box, its walls two polygons: the box
    less the corridor, which runs from the left wall to the right, top or bottom wall (so it splits the box's
    rest in two). Horizontal legs go right, vertical legs up or down by 2.5-6; clearance 0.

    The start lies on the first leg 0.5 from the left wall, the goal on the last leg 0.5 from its wall.
    """
    rng = np.random.default_rng(seed)
    turns = int(rng.integers(3, 6))
    width = float(rng.uniform(1.0, 1.4))
    verticals = (turns + 1) // 2
    last_vertical = turns % 2 == 1  # legs alternate H, V, H, ...: an odd turn count ends on a vertical leg
    xs = _spaced(rng, verticals, 1.8, 8.2, 2 * width + 0.4)
    y = float(rng.uniform(2.0, 8.0))
    points = [(0.0, y)]
    for i, x in enumerate(xs):
        points.append((x, y))
        if last_vertical and i == verticals - 1:
            y = 0.0 if y > 5.0 else 10.0
        else:
            y = _next_level(rng, y)
        points.append((x, y))
    if not last_vertical:
        points.append((10.0, y))
    line = shapely.LineString(points)
    free = line.buffer(width / 2, cap_style="flat", join_style="mitre")
    walls = shapely.box(_BOX[0], _BOX[2], _BOX[1], _BOX[3]).difference(free)
    obstacles = [{"kind": "polygon", "vertices": [_rounded(v) for v in np.asarray(piece.exterior.coords)[:-1]]}
                 for piece in getattr(walls, "geoms", [walls]) if piece.area > 1e-6]
    start = np.asarray(line.interpolate(0.5).coords[0])
    goal = np.asarray(line.interpolate(line.length - 0.5).coords[0])
    return _scene(f"gen/corridor-{seed}", f"a corridor {width:.2f} wide with {turns} turns (seed {seed})",
                  start, goal, obstacles)


def gaps_scene(seed: int, clearance: float = 0.2) -> dict[str, Any]:
    """Three walls 0.25 thick across the 10 x 10 box, each with one gap 1.1-1.3 times the route's required
    width (2 x *clearance*) at a random height; start and goal at random heights near the left and right walls.
    Run with ``[objective] clearance = clearance``.
    """
    rng = np.random.default_rng(seed)
    thickness = 0.25
    obstacles: list[dict[str, Any]] = []
    gaps = []
    for x in (2.5, 5.0, 7.5):
        gap = 2 * clearance * float(rng.uniform(1.1, 1.3))
        low = float(rng.uniform(1.5, 8.5 - gap))
        gaps.append(round(gap / (2 * clearance), 3))
        for y0, y1 in ((-1.0, low), (low + gap, 11.0)):
            obstacles.append({"kind": "rectangle", "x": [x, x + thickness], "y": [round(y0, 4), round(y1, 4)]})
    start = np.array([0.5, rng.uniform(2.0, 8.0)])
    goal = np.array([9.5, rng.uniform(2.0, 8.0)])
    widths = ", ".join(f"{g:.2f}" for g in gaps)
    return _scene(f"gen/gaps-{seed}", f"three walls, gaps {widths} x the required width (seed {seed})",
                  start, goal, obstacles)


def _scene(name: str, description: str, start: np.ndarray, goal: np.ndarray,
           obstacles: list[dict[str, Any]]) -> dict[str, Any]:
    """A scenario table as the built-in TOML files write them."""
    return {"name": name, "description": description, "bounds": list(_BOX), "start": _rounded(start),
            "goal": _rounded(goal), "obstacles": obstacles}


def _rounded(point: Sequence[float] | np.ndarray) -> list[float]:
    return [round(float(v), 4) for v in point]


def _spaced(rng: np.random.Generator, n: int, low: float, high: float, gap: float) -> list[float]:
    """n sorted values in [low, high], consecutive ones at least *gap* apart (uniform spacings above the gap)."""
    slack = high - low - gap * (n - 1)
    if slack < 0:
        raise ValueError(f"{n} values {gap} apart do not fit in [{low}, {high}]")
    offsets = np.sort(rng.uniform(0.0, slack, size=n))
    return [float(low + offsets[i] + gap * i) for i in range(n)]


def _next_level(rng: np.random.Generator, y: float) -> float:
    """A new height 2.5-6 above or below *y*, within [1.5, 8.5] (the direction that has room, else either)."""
    while True:
        step = float(rng.uniform(2.5, 6.0)) * (1 if rng.random() < 0.5 else -1)
        if 1.5 <= y + step <= 8.5:
            return y + step


def check_scene(table: dict[str, Any], clearance: float = 0.0) -> float:
    """The lower bound (shortest collision-free polyline's length) of a scene table at *clearance*: finite
    when start and goal are free and connected; raises ValueError otherwise (and curveplan's ConfigError when
    the table is not a valid scenario or an end lies inside an obstacle)."""
    config = curveplan.load_config({"scenario": table, "objective": {"clearance": clearance},
                                    "optimizer": _PROBE})
    curveplan.build_problem(config)  # refuses an end inside an obstacle or on the bounds
    bound = curveplan.shortest_path(config.scenario, clearance).length
    if not math.isfinite(bound):
        raise ValueError(f"{table['name']}: no collision-free route at clearance {clearance}")
    return bound


def _toml(table: dict[str, Any]) -> str:
    """A scenario table as a ``[[scenario]]`` block of a scenarios file (numbers, strings, lists of them)."""
    def value(v: Any) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(u) for u in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = ["[[scenario]]"] + [f"{k} = {value(v)}" for k, v in table.items() if k != "obstacles"]
    for ob in table["obstacles"]:
        lines += ["", "[[scenario.obstacles]]"] + [f"{k} = {value(v)}" for k, v in ob.items()]
    return "\n".join(lines) + "\n"


# --- cases -------------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Case:
    """A scene, a path family and a clearance."""

    name: str
    scenario: dict[str, Any]
    path: dict[str, Any]
    clearance: float = 0.0

    @property
    def family(self) -> str:
        return f"bspline, {self.path['control_points']} points" if self.path["family"] == "bspline" else "cubic bezier"

    def config(self, optimizers: list[dict[str, Any]]) -> curveplan.Config:
        return curveplan.load_config({"scenario": self.scenario, "path": self.path,
                                      "objective": {"constraint": CONSTRAINT, "clearance": self.clearance},
                                      "optimizer": optimizers})


def _generated() -> dict[str, list[dict[str, Any]]]:
    """The generated scenes measured, per kind (field, corridor, gaps): one per seed of :data:`SCENE_SEEDS`."""
    make = {"field": field_scene, "corridor": corridor_scene, "gaps": gaps_scene}
    return {kind: [make[kind](seed) for seed in seeds] for kind, seeds in SCENE_SEEDS.items()}


def cases() -> list[Case]:
    """Every case: demo/slalom, the paper's seven, the generated scenes (corridors, gaps, fields), and the
    first field with the cubic Bezier."""
    scenes = _generated()
    first_field = scenes["field"][0]
    return [Case("demo/slalom", {"name": "demo/slalom"}, BSPLINE6),
            *(Case(name, {"name": name}, BEZIER3) for name in PAPER_CASES),
            *(Case(t["name"], t, BSPLINE6) for t in scenes["corridor"]),
            *(Case(t["name"], t, BSPLINE6, clearance=0.2) for t in scenes["gaps"]),
            *(Case(t["name"], t, BSPLINE6) for t in scenes["field"]),
            Case(first_field["name"] + " (bezier)", first_field, BEZIER3)]


#: The cases left out unless ``--cases`` names them, for time: at 100 seeds each costs 20-30 minutes here
#: (the curved regions' continuous test and the field's 42 obstacles make an evaluation 3-5x dearer).
SLOW_CASES = ("paper/curve-two-lines", "paper/two-curves", "gen/field-4 (bezier)")


# --- runs --------------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class RunRecord:
    """One seed's outcome: its final verified ratio (None if none) and when it first reached each target."""

    optimizer: str
    init: str
    seed: int
    iterations: int
    ratio: float | None
    seconds: float
    reached: dict[float, float | None]


class _Trace:
    """The engine's callback: (wall time, best fitness) after every iteration, one list per run (a run's first
    call comes after its initial population, with a history of one entry)."""

    def __init__(self) -> None:
        self.runs: list[list[tuple[float, float]]] = []

    def __call__(self, result: curveplan.OptimizeResult) -> None:
        if len(result.history) == 1:
            self.runs.append([])
        self.runs[-1].append((time.perf_counter(), result.fun))


def _reached(trace: list[tuple[float, float]], seconds: float, bound: float, extra: float) -> dict[float, float | None]:
    """The first time (solver seconds + *extra*) each target ratio is reached in one run's trace."""
    times = np.array([t for t, _ in trace])
    times = seconds - (times[-1] - times) + extra
    fitness = np.array([f for _, f in trace])
    with np.errstate(divide="ignore"):
        ratio = np.where(fitness > 0, 1.0 / (np.where(fitness > 0, fitness, 1.0) * bound), np.inf)
    out: dict[float, float | None] = {}
    for target in TARGETS:
        hit = np.flatnonzero(ratio <= target)
        out[target] = float(times[hit[0]]) if hit.size else None
    return out


def run_cell(case: Case, optimizer: str, init: str, seeds: Sequence[int], iterations: int,
             extra: float = 0.0) -> list[RunRecord]:
    """Every seed of one optimizer and init on *case* (one config, one problem), with their traces."""
    config = case.config([{"name": optimizer, "population": BUDGET["population"], "iterations": iterations,
                           "seed": s, "init": init, "label": f"s{s}"} for s in seeds])
    trace = _Trace()
    report = curveplan.run(config, callback=trace)
    if len(trace.runs) != len(report.runs):
        raise RuntimeError(f"{len(trace.runs)} traces for {len(report.runs)} runs")
    records = []
    for run, steps in zip(report.runs, trace.runs):
        row = run.to_dict()
        route = run.verified_route()
        bound = row["lower_bound"]
        solver = run.search_seconds + run.polish_seconds
        records.append(RunRecord(optimizer, init, run.seed, iterations,
                                 None if route is None else route["length"] / bound, solver,
                                 _reached(steps, solver, bound, extra)))
    return records


def warm_start_cost(case: Case) -> float:
    """Seconds to compute the warm start's fits on a freshly built problem (paid once per problem)."""
    problem = curveplan.build_problem(case.config([_PROBE]))
    started = time.perf_counter()
    curveplan.warm_start.starts(problem)
    return time.perf_counter() - started


def _best_ratio(records: list[RunRecord]) -> float | None:
    """The smallest verified ratio among *records*, None when none has a verified route."""
    ratios = [r.ratio for r in records if r.ratio is not None]
    return min(ratios) if ratios else None


@dataclasses.dataclass
class CaseResult:
    """Everything measured on one case."""

    case: Case
    bound: float
    warm_seconds: float
    runs: list[RunRecord]
    reference: list[RunRecord]

    @property
    def reference_ratio(self) -> float | None:
        """The best verified ratio of the 10x runs and of the 1x runs: what a 1x run reaches is within reach of
        10x its budget too, so the best any method reaches with 10x the budget is at most the better of the
        two (on paper/curve-two-lines four 1x runs of 400 reach 1.0416, the 10x runs 1.0622)."""
        return _best_ratio(self.reference + self.runs)

    @property
    def reference_by(self) -> str:
        """Which optimizer and init found the reference ratio, and at which budget ("-" when none did)."""
        found = [r for r in self.reference + self.runs if r.ratio is not None]
        if not found:
            return "-"
        best = min(found, key=lambda r: r.ratio or math.inf)
        return f"{best.optimizer} {best.init}, {'10x' if best in self.reference else '1x'} seed {best.seed}"

    @property
    def best_1x(self) -> float | None:
        """The best verified ratio of the runs at the budget."""
        return _best_ratio(self.runs)

    @property
    def expressible(self) -> bool:
        """Whether any run (1x or 10x) found a verified route."""
        return self.reference_ratio is not None or self.best_1x is not None

    def cell(self, optimizer: str, init: str) -> list[RunRecord]:
        return [r for r in self.runs if r.optimizer == optimizer and r.init == init]

    @property
    def optimizers(self) -> list[str]:
        """The optimizers measured on this case, in :data:`OPTIMIZERS` order."""
        return [o for o in OPTIMIZERS if any(r.optimizer == o for r in self.runs)]


def measure(case: Case, seeds: int, reference_seeds: int, log: Callable[[str], None],
            optimizers: Sequence[str] = OPTIMIZERS, inits: Sequence[str] = INITS) -> CaseResult:
    """The 1x runs of every optimizer and init on seeds 0 ... seeds-1 and the 10x reference runs."""
    bound = check_scene(case.scenario, case.clearance)
    warm = warm_start_cost(case)
    runs: list[RunRecord] = []
    reference: list[RunRecord] = []
    for optimizer in optimizers:
        for init in inits:
            extra = warm if init == "shortest-path" else 0.0
            started = time.perf_counter()
            runs += run_cell(case, optimizer, init, range(seeds), BUDGET["iterations"], extra)
            middle = time.perf_counter()
            reference += run_cell(case, optimizer, init,
                                  range(REFERENCE_SEED0, REFERENCE_SEED0 + reference_seeds),
                                  REFERENCE_FACTOR * BUDGET["iterations"], extra)
            log(f"{case.name} {optimizer} {init}: {middle - started:.0f} s for {seeds} seeds, "
                f"{time.perf_counter() - middle:.0f} s for {reference_seeds} at 10x")
    return CaseResult(case, bound, warm, runs, reference)


# --- tables ------------------------------------------------------------------------------------------------

def _median_ratio(records: list[RunRecord]) -> float | None:
    ratios = [r.ratio for r in records if r.ratio is not None]
    return float(np.median(ratios)) if ratios else None


def _fmt(value: float | None, spec: str = ".4f") -> str:
    return "-" if value is None else format(value, spec)


def goals_table(results: list[CaseResult]) -> str:
    """Per case, optimizer and init: verified share, median ratio, gap to the reference, goals met."""
    rows = ["| case | family | optimizer | init | verified | median ratio | reference | gap | goals |",
            "|---|---|---|---|---:|---:|---:|---:|---|"]
    for res in results:
        for optimizer in res.optimizers:
            for init in INITS:
                cell = res.cell(optimizer, init)
                if not cell:  # not run (a rerun of the other init's cells alone)
                    continue
                share, median, gap = _cell_figures(res, cell)
                ref = res.reference_ratio
                shown = "-" if gap is None else f"{100 * gap:.2f}%"
                rows.append(f"| {res.case.name} | {res.case.family} | {optimizer} | {init} | {share:.0%} | "
                            f"{_fmt(median)} | {_fmt(ref)} | {shown} | "
                            f"{_verdict(res, share, gap) if init == 'shortest-path' else ''} |")
    return "\n".join(rows)


def _cell_figures(res: CaseResult, cell: list[RunRecord]) -> tuple[float, float | None, float | None]:
    """Of one optimizer and init's runs (not empty): the verified share, the median ratio and its gap to the
    case's reference (None where either is missing)."""
    share = sum(r.ratio is not None for r in cell) / len(cell)
    median, ref = _median_ratio(cell), res.reference_ratio
    return share, median, None if median is None or ref is None else median / ref - 1


def _verdict(res: CaseResult, share: float, gap: float | None) -> str:
    if not res.expressible:
        return "no route found by any run: excluded"
    verified = share >= GOAL_VERIFIED
    close = gap is not None and gap <= GOAL_GAP
    if verified and close:
        return "met"
    return "not met: " + ", ".join(
        part for part, ok in ((f"verified < {GOAL_VERIFIED:.0%}", verified), (f"gap > {GOAL_GAP:.1%}", close))
        if not ok)


def cases_table(results: list[CaseResult]) -> str:
    """Per case: lower bound, reference, best 1x ratio, warm-start cost, goal count."""
    rows = ["| case | family | lower bound | reference | found by | best ratio at 1x | warm start s | "
            "shortest-path goals met |",
            "|---|---|---:|---:|---|---:|---:|---|"]
    for res in results:
        met = []
        for optimizer in res.optimizers:
            cell = res.cell(optimizer, "shortest-path")
            if not cell:
                continue
            share, _, gap = _cell_figures(res, cell)
            if _verdict(res, share, gap) == "met":
                met.append(optimizer)
        shown = ("excluded (no route)" if not res.expressible
                 else (", ".join(met) or "none") + f" of {len(res.optimizers)}")
        rows.append(f"| {res.case.name} | {res.case.family} | {res.bound:.4f} | {_fmt(res.reference_ratio)} | "
                    f"{res.reference_by} | {_fmt(res.best_1x)} | {res.warm_seconds:.2f} | {shown} |")
    return "\n".join(rows)


def time_table(results: list[CaseResult]) -> str:
    """Per case and optimizer: median seconds to each target ratio, random and shortest-path side by side,
    with the share of seeds that reached it; "-" when fewer than half did (the median is then not reached)."""
    head = " | ".join(f"{t} {init}" for t in TARGETS for init in ("random", "shortest-path"))
    rows = [f"| case | optimizer | {head} |", "|---|---|" + "---:|" * (2 * len(TARGETS))]
    for res in results:
        for optimizer in res.optimizers:
            cells = []
            for target in TARGETS:
                for init in INITS:
                    times = [r.reached[target] for r in res.cell(optimizer, init)]
                    if not times:
                        cells.append("not run")
                        continue
                    share = sum(t is not None for t in times) / len(times)
                    median = float(np.median([math.inf if t is None else t for t in times]))
                    cells.append(f"{_fmt(median if math.isfinite(median) else None, '.3f')} ({share:.0%})")
            rows.append(f"| {res.case.name} | {optimizer} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _raw(res: CaseResult) -> list[dict[str, Any]]:
    """One plain row per run (1x and 10x) of a case, for re-reading without rerunning (:func:`_from_raw`)."""
    return [{"case": res.case.name, "family": res.case.family, "lower_bound": res.bound,
             "warm_seconds": res.warm_seconds, "reference": reference, **dataclasses.asdict(rec),
             "reached": {str(k): v for k, v in rec.reached.items()}}
            for reference, records in ((False, res.runs), (True, res.reference)) for rec in records]


def _from_raw(paths: Sequence[str]) -> list[CaseResult]:
    """The case results written by ``--raw`` into *paths*, in the order written. A later file's run replaces
    an earlier one of the same case, optimizer, init, seed and budget (a rerun of some cells, ``--inits``),
    and its warm-start seconds replace the case's."""
    by_name = {c.name: c for c in cases()}
    results: dict[str, CaseResult] = {}
    records: dict[str, dict[tuple[Any, ...], tuple[bool, RunRecord]]] = {}
    for path in paths:
        with open(path, encoding="utf-8") as lines:
            rows = [json.loads(line) for line in lines]
        for row in rows:
            res = results.setdefault(row["case"], CaseResult(by_name[row["case"]], row["lower_bound"],
                                                             row["warm_seconds"], [], []))
            res.warm_seconds = row["warm_seconds"]
            fields = {f.name: row[f.name] for f in dataclasses.fields(RunRecord)}
            fields["reached"] = {float(k): v for k, v in row["reached"].items()}
            key = (row["reference"], row["optimizer"], row["init"], row["seed"], row["iterations"])
            records.setdefault(row["case"], {})[key] = (row["reference"], RunRecord(**fields))
    for name, res in results.items():
        for reference, record in records[name].values():
            (res.reference if reference else res.runs).append(record)
    return list(results.values())


def _tables(results: list[CaseResult]) -> str:
    return ("## Cases\n\n" + cases_table(results) + "\n\n## Verified share and median ratio\n\n"
            + goals_table(results) + "\n\n## Seconds to reach a ratio (median over seeds; share of seeds that "
            "reached it)\n\n" + time_table(results))


def _select(names: str | None) -> list[Case]:
    every = cases()
    if not names:
        return [c for c in every if c.name not in SLOW_CASES]
    if names == "all":
        return every
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    names_ = {c.name for c in every}  # a full name picks that case alone; anything else is a prefix
    chosen = [c for c in every if any(c.name == w if w in names_ else c.name.startswith(w) for w in wanted)]
    if not chosen:
        raise SystemExit(f"no case matches {names!r}; --list prints them")
    return chosen


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="seeds 0 ... N-1 per optimizer and init (100)")
    parser.add_argument("--reference-seeds", type=int, default=2,
                        help="seeds per optimizer and init at 10x the iterations for the reference (2)")
    parser.add_argument("--cases", help="comma-separated case names or prefixes, or 'all' (default: all but "
                        + ", ".join(SLOW_CASES) + ")")
    parser.add_argument("--optimizers", default=",".join(OPTIMIZERS),
                        help=f"comma-separated optimizers (default {','.join(OPTIMIZERS)})")
    parser.add_argument("--inits", default=",".join(INITS),
                        help=f"comma-separated inits (default {','.join(INITS)}); a rerun of one init's cells "
                        "merges with the others' by --tables-from")
    parser.add_argument("--quick", action="store_true", help="3 seeds and 1 reference seed, to check the script")
    parser.add_argument("--raw", help="also write every run as JSON lines to this file, case by case")
    parser.add_argument("--tables-from", metavar="RAW", nargs="+",
                        help="print the tables of --raw files (runs of one case in several files merge) and exit")
    parser.add_argument("--list", action="store_true", help="print the case names and exit")
    parser.add_argument("--scenes", action="store_true", help="print the generated scenes as TOML and exit")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(f"{c.name}  ({c.family}, clearance {c.clearance})" for c in cases()))
        return
    if args.tables_from:
        print(_tables(_from_raw(args.tables_from)))
        return
    if args.scenes:
        print("\n".join(_toml(t) for tables in _generated().values() for t in tables))
        return
    seeds, reference_seeds = (3, 1) if args.quick else (args.seeds, args.reference_seeds)
    chosen = _select(args.cases)

    def log(message: str) -> None:
        print(f"progress: {message}", file=sys.stderr, flush=True)

    started = time.perf_counter()
    if args.raw:
        open(args.raw, "w", encoding="utf-8").close()
    results = []
    for case in chosen:
        results.append(measure(case, seeds, reference_seeds, log, args.optimizers.split(","), args.inits.split(",")))
        if args.raw:
            with open(args.raw, "a", encoding="utf-8") as out:
                out.writelines(json.dumps(row) + "\n" for row in _raw(results[-1]))
    print(f"Made by `python benchmarks/warm_start_goals.py --seeds {seeds} --reference-seeds {reference_seeds}"
          f"{' --cases ' + args.cases if args.cases else ''}`: seeds 0 ... {seeds - 1}, population "
          f"{BUDGET['population']}, {BUDGET['iterations']} iterations; reference: {reference_seeds} seed(s) per "
          f"optimizer and init at {REFERENCE_FACTOR * BUDGET['iterations']} iterations; {CONSTRAINT} constraint, "
          f"analytic checker, continuous test, 700 samples; {time.perf_counter() - started:.0f} s in all.\n")
    print(_tables(results))


if __name__ == "__main__":
    main()
