"""Plugin: the ``curveplan paper`` command, the paper's experiments over many seeds.

``curveplan paper [--seeds N] [--out DIR] [--cases a,b] [--jobs N] [--dask ADDRESS|local] [--quiet]`` runs the
study files shipped in ``curveplan_builtins/studies``: ``paper.toml``, GA and GWO at the paper's settings
(population 20, 25 iterations, 700 samples, Simpson's rule; GA with 10 bits, mutation rate 0.1, selection
rate 0.5) with the cubic Bezier on each of the seven built-in ``paper/*`` scenarios, and
``paper-polynomial.toml``, the quartic polynomial path (Section V.E) on combination-1 and on the triangle.
``--seeds N`` sets their ``[study] seeds`` (0 .. N-1; default: the files' 30) and ``--cases`` keeps only
those scenarios. They run on the engine of ``curveplan study`` (:func:`curveplan.study`), into
``DIR/study/paper`` and ``DIR/study/paper-polynomial`` (runs.csv, runs.jsonl, summary.csv, study.json).

From the study's runs it writes ``DIR/paper.json`` (every run's fitness and the statistics), ``DIR/paper.md``
(the table: per case and method the published fitness and ours: best, median, interquartile range and
success rate, the share of seeds that found any collision-free route by the paper's test,
``test = "samples"``, next to the share whose best route also passes the continuous test and the
verification), and PNGs in DIR: per case and family the best seed's route of each method
(``<case>-<family>-routes.png``, like the paper's Figs. 12b-16; dashed where it fails verification), the
fitness evolution as the median over the seeds with an IQR band per method (``<case>-<family>-evolution.png``,
like Figs. 12a-17), and the scene with the published routes (``<case>-published.png``).
"""

from __future__ import annotations

import argparse
import tomllib
from collections.abc import Callable, Mapping, Sequence
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np

import curveplan
from curveplan import Command
from curveplan.plugin import add_parallel_arguments, draw_route, draw_scene, dumps, figure, output_folder

__all__ = ["PUBLISHED", "STUDY_FILES", "cases", "load_studies", "tables", "write_outputs"]

#: The published solutions (Tables I-VI; NOTES.md): case -> family -> method -> (fitness, params or None).
PUBLISHED: dict[str, dict[str, dict[str, tuple[float, list[float] | None]]]] = {
    "paper/triangle": {"bezier": {"ga": (0.15987, [3.8807, 0.2346, 1.6129, 0.41056]),
                                  "gwo": (0.1614, [1.3488, 0.9339, 3.5406, 0.8569])}},
    "paper/curve-two-lines": {"bezier": {"ga": (0.056481, [16.4809, 0.449658, 12.7273, 14.8387]),
                                         "gwo": (0.061327, [8.9254, 0.53751, -2.2413, 1.6396])}},
    "paper/two-curves": {"bezier": {"ga": (0.079292, [12.1017, -0.762463, 16.911, 5.14174]),
                                    "gwo": (0.08071, [11.347, -0.89891, 11.96, 1.2131])}},
    "paper/combination-1": {"bezier": {"ga": (0.064472, [0.579014, 5.29616, 12.5145, 18.2526]),
                                       "gwo": (0.071091, [0.22883, 2.9223, 8.2377, 17.273])},
                            "polynomial": {"ga": (0.070343, [-0.00394, 0.022641, 0.36347]),
                                           "gwo": (0.074111, None)}},
    "paper/combination-2": {"bezier": {"ga": (0.0561, [1.597, 3.812, 16.4, -6.92897]),
                                       "gwo": (0.053024, [20.0, 1.2472, 11.153, 1.3631])}},
}

#: The package holding the shipped study files, and the paper's, in the order their tables list them.
STUDIES_PACKAGE = "curveplan_builtins.studies"
STUDY_FILES = ("paper.toml", "paper-polynomial.toml")

#: One run's record (a line of a study's runs.jsonl).
Record = Mapping[str, Any]


def _read(name: str) -> dict[str, Any]:
    return tomllib.loads((files(STUDIES_PACKAGE) / name).read_text(encoding="utf-8"))


def cases() -> tuple[str, ...]:
    """The paper's cases: the scenarios of the shipped study files, in their order."""
    names = [s["name"] for name in STUDY_FILES for s in _read(name)["study"]["scenarios"]]
    return tuple(dict.fromkeys(names))


def load_studies(seeds: int | None = None, only: Sequence[str] | None = None) -> list[curveplan.Study]:
    """The shipped study files, checked: with ``[study] seeds = seeds`` (0 .. seeds-1) if given, and only the
    scenarios named in *only* (a file left without scenarios is left out)."""
    checked = []
    for name in STUDY_FILES:
        data = _read(name)
        table = data["study"]
        if seeds is not None:
            table["seeds"] = seeds
        if only is not None:
            table["scenarios"] = [s for s in table["scenarios"] if s["name"] in only]
            if not table["scenarios"]:
                continue
        checked.append(curveplan.load_study(data, source=f"{STUDIES_PACKAGE}/{name}"))
    return checked


def _fitness(record: Record) -> float:
    """A run's best fitness as its optimizer found it, 1/L, if that route is collision-free by the study's
    test, else 0."""
    return float(record["fun"]) if record["feasible"] else 0.0


def _settings(study: curveplan.Study) -> dict[str, Any]:
    """The settings paper.json and paper.md state: the shared budget, each method's own options as the study
    file sets them, and the seeds."""
    config = study.cells[0].config
    methods: dict[str, dict[str, Any]] = {}
    for cell in study.cells:
        methods.setdefault(cell.config["optimizer"][0]["name"],
                           {k.split(".", 1)[1]: v for k, v in cell.overrides.items()
                            if k.startswith("optimizer.") and k != "optimizer.name"})
    optimizer = config["optimizer"][0]
    return {"population": optimizer["population"], "iterations": optimizer["iterations"],
            "samples": config["path"]["samples"], **methods, "seeds": len(study.seeds),
            "checker": config["checker"]["backend"], "test": config["checker"]["test"],
            "constraint": config["objective"]["constraint"]}


def _row(case: str, family: str, method: str, runs: Sequence[Record]) -> dict[str, Any]:
    """paper.json's entry for one case, family and method over its seeds."""
    fitness = np.array([_fitness(r) for r in runs])
    q25, median, q75 = (float(v) for v in np.percentile(fitness, [25, 50, 75]))
    published, params = PUBLISHED.get(case, {}).get(family, {}).get(method, (None, None))
    best = runs[int(np.argmax(fitness))]
    found = [r for r in runs if r["feasible"]]  # the runs whose best route passes the study's (samples) test
    return {
        "case": case, "family": family, "method": method, "published": published, "published_params": params,
        "best": float(fitness.max()), "median": median, "q25": q25, "q75": q75, "iqr": q75 - q25,
        "success_rate": len(found) / len(runs),
        "continuous_rate": sum(r["continuous_feasible"] is True for r in found) / len(runs),
        "verified_rate": sum(r["verified"] is True for r in found) / len(runs),
        "best_seed": best["seed"], "best_params": best["params"],
        "fitness": fitness.tolist(), "history": [list(r["iteration_history"]) for r in runs],
    }


def tables(done: Sequence[curveplan.StudyResult], progress: Callable[[str], None] | None = None) \
        -> tuple[dict[str, Any], dict[tuple[str, str], Any]]:
    """paper.json's content from the finished studies' runs, and per (case, family) the problem and the runs
    by method (for the figures)."""
    summary: dict[str, Any] = {"settings": _settings(done[0].study), "results": []}
    kept: dict[tuple[str, str], Any] = {}
    groups: list[tuple[curveplan.StudyResult, str, str, dict[str, list[Record]]]] = []
    for result in done:
        by_case: dict[tuple[str, str], dict[str, list[Record]]] = {}
        for record in result.records:
            by_case.setdefault((record["scenario"], record["family"]), {}).setdefault(
                record["optimizer"], []).append(record)
        groups += [(result, case, family, runs) for (case, family), runs in by_case.items()]
    for k, (result, case, family, runs) in enumerate(groups, 1):
        label = next(iter(runs.values()))[0]["label"]
        problem = next(c for c in result.study.cells if (c.scenario, c.label) == (case, label)).problem()
        line = []
        for method, rs in runs.items():
            row = _row(case, family, method, rs)
            summary["results"].append(row)
            fitness = np.array(row["fitness"])
            line.append(f"{method} median {np.median(fitness):.6f} best {fitness.max():.6f} "
                        f"success {np.mean(fitness > 0):.0%}")
        kept[(case, family)] = (problem, runs)
        if progress is not None:
            seconds = sum(r["seconds"] for rs in runs.values() for r in rs)
            progress(f"[{k}/{len(groups)}] {case} ({family}): {'; '.join(line)} ({seconds:.1f} s)")
    return summary, kept


# ---------------------------------------------------------------------------------------------------------
# Output


def _target_note(rows: list[dict[str, Any]], case: str) -> str:
    """Whether the case meets the target: the better method's median >= the best published fitness, and
    success 100% (90% for combination-2)."""
    bez = [r for r in rows if r["case"] == case and r["family"] == "bezier"]
    if not bez:
        return ""
    better = max(bez, key=lambda r: r["median"])
    published = [r["published"] for r in bez if r["published"] is not None]
    need = 0.9 if case == "paper/combination-2" else 1.0
    ok_success = better["success_rate"] >= need
    if not published:
        return f"no published fitness; {better['method'].upper()} success {better['success_rate']:.0%}"
    ok_median = better["median"] >= max(published)
    verdict = "reached" if ok_median and ok_success else "NOT reached"
    return (f"{verdict}: better median {better['median']:.6f} ({better['method'].upper()}) vs published best "
            f"{max(published):.6f}; success {better['success_rate']:.0%} (need {need:.0%})")


def markdown(summary: dict[str, Any], command: str) -> str:
    """The results as a Markdown report."""
    s = summary["settings"]
    lines = [
        "# curveplan paper: results",
        "",
        f"Made by `{command}` (curveplan {curveplan.__version__}).",
        "",
        f"Settings: population {s['population']}, {s['iterations']} iterations, {s['samples']} samples, "
        f"Simpson's rule, death penalty, analytic checker; GA with {s['ga']['bits']} bits, mutation rate "
        f"{s['ga']['mutation_rate']}, selection rate {s['ga']['selection_rate']}; seeds 0..{s['seeds'] - 1}.",
        "Fitness is 1/L of the best collision-free route of a run (0 if it found none); success is the share "
        "of seeds that found any collision-free route by the paper's test (`test = \"samples\"`: the 700 "
        "samples, bounds not checked); continuous is the share of seeds whose best route also passes the "
        "continuous test (the whole curve, inside the bounds: curveplan's default); verified is the share "
        "whose best route passes the independent verification at a finer tolerance (RouteProblem.verify); "
        "IQR = q75 - q25 of the per-seed best fitness.",
        "",
        "| case | path | method | published | best | median | IQR (q25-q75) | success | continuous | verified |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["results"]:
        pub = "-" if r["published"] is None else f"{r['published']:.6g}"
        lines.append(f"| {r['case']} | {r['family']} | {r['method'].upper()} | {pub} | {r['best']:.6f} | "
                     f"{r['median']:.6f} | {r['iqr']:.6f} ({r['q25']:.6f}-{r['q75']:.6f}) | "
                     f"{r['success_rate']:.0%} | {r['continuous_rate']:.0%} | {r['verified_rate']:.0%} |")
    lines += ["", "Target per case (Bezier): the median of the better of GA and GWO is at least the best "
              "published fitness, and the success rate is 100% (combination-2: at least 90%).", ""]
    for case in dict.fromkeys(r["case"] for r in summary["results"]):
        note = _target_note(summary["results"], case)
        if note:
            lines.append(f"- {case}: {note}")
    return "\n".join(lines) + "\n"


def plot_published(problem: curveplan.RouteProblem, case: str, path: Path) -> None:
    """The scene with the published GA and GWO routes of *case* (if any)."""
    fig = figure(6.0, 5.6)
    ax = fig.add_subplot()
    draw_scene(ax, problem.scenario)
    for k, (method, (fitness, params)) in enumerate(PUBLISHED.get(case, {}).get("bezier", {}).items()):
        route = problem.family.points(params)[0]
        ax.plot(route[:, 0], route[:, 1], color=f"C{k}", lw=1.8, label=f"published {method.upper()}: F = {fitness}")
    ax.set_title(f"{case}: obstacles" + (" and published routes" if case in PUBLISHED else ""))
    if case in PUBLISHED:
        ax.legend(loc="best", fontsize="small")
    fig.savefig(path, dpi=110)


def plot_evolution(runs: Mapping[str, Sequence[Record]], title: str, path: Path) -> None:
    """Median best fitness per iteration over the seeds, with the IQR band, per method."""
    fig = figure(6.4, 4.0)
    ax = fig.add_subplot()
    for k, (method, rs) in enumerate(runs.items()):
        histories = [r["iteration_history"] for r in rs]
        length = max(len(h) for h in histories)
        h = np.array([np.pad(h, (0, length - len(h)), mode="edge") for h in histories])
        q25, median, q75 = np.percentile(h, [25, 50, 75], axis=0)
        it = np.arange(length)
        ax.plot(it, median, color=f"C{k}", marker=".", label=f"{method.upper()} median of {len(rs)} seeds")
        ax.fill_between(it, q25, q75, color=f"C{k}", alpha=0.25, label=f"{method.upper()} IQR")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best fitness (1 / length)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    fig.savefig(path, dpi=110)


def plot_best_routes(problem: curveplan.RouteProblem, runs: Mapping[str, Sequence[Record]], title: str,
                     path: Path) -> None:
    """The best seed's route of each method."""
    fig = figure(6.0, 5.6)
    ax = fig.add_subplot()
    draw_scene(ax, problem.scenario)
    for k, (method, rs) in enumerate(runs.items()):
        best = max(rs, key=_fitness)
        if best["params"] is None or not best["feasible"]:
            ax.plot([], [], color=f"C{k}", label=f"{method.upper()}: no collision-free route")
            continue
        verified = best["verified"] is True
        verdict = "verified" if verified else "samples only, NOT verified"
        draw_route(ax, problem.family, best["params"], f"C{k}",
                   f"{method.upper()} (seed {best['seed']}): F = {_fitness(best):.6f} ({verdict})",
                   dashed=not verified)
    ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    fig.savefig(path, dpi=110)


def write_outputs(summary: dict[str, Any], kept: dict[tuple[str, str], Any], out: Path, command: str) -> list[Path]:
    """Write paper.json, paper.md and the figures into *out*; returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    (out / "paper.json").write_text(dumps({"command": command, **summary}, indent=1) + "\n", encoding="utf-8")
    (out / "paper.md").write_text(markdown(summary, command), encoding="utf-8")
    written += [out / "paper.json", out / "paper.md"]
    for (case, family), (problem, runs) in kept.items():
        stem = case.split("/")[-1]
        if family == "bezier":
            plot_published(problem, case, out / f"{stem}-published.png")
            written.append(out / f"{stem}-published.png")
        plot_best_routes(problem, runs, f"{case}: best {family} routes of {len(runs['ga'])} seeds",
                         out / f"{stem}-{family}-routes.png")
        plot_evolution(runs, f"{case} ({family}): fitness evolution", out / f"{stem}-{family}-evolution.png")
        written += [out / f"{stem}-{family}-routes.png", out / f"{stem}-{family}-evolution.png"]
    return written


# ---------------------------------------------------------------------------------------------------------
# The command


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, metavar="N", help="seeds 0..N-1 per method (default: the study "
                        "files' 30)")
    parser.add_argument("--out", default="results/paper", metavar="DIR", help="output folder (default results/paper)")
    parser.add_argument("--cases", metavar="A,B", help="comma-separated subset of the cases, e.g. "
                        "triangle,combination-1 (default: all seven)")
    add_parallel_arguments(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress and no results printed (as the global -q)")
    parser.add_argument("--force", action="store_true", help="replace what a previous run left in --out")


def _run(args: argparse.Namespace) -> int:
    if args.seeds is not None and args.seeds < 1:
        raise curveplan.ConfigError("--seeds", f"expected an integer >= 1, got {args.seeds}")
    known = cases()
    only = None
    if args.cases:
        wanted = [c.strip() for c in args.cases.split(",") if c.strip()]
        names = {c.split("/")[-1]: c for c in known}
        unknown = [w for w in wanted if w not in names and w not in known]
        if unknown or not wanted:
            raise curveplan.ConfigError("--cases", f"unknown case {unknown[0] if unknown else args.cases!r}; "
                                        f"known: {', '.join(names)}")
        only = [c for c in known if c in wanted or c.split("/")[-1] in wanted]
    quiet = args.quiet or args.less > 0
    checked = load_studies(args.seeds, only)
    command = "curveplan paper --seeds {}{} --out {}".format(
        len(checked[0].seeds), f" --cases {args.cases}" if args.cases else "", args.out)

    def progress(line: str) -> None:
        """A result line (a case's figures, the files written) on standard output, as the README says."""
        if not quiet:
            print(line, flush=True)

    folder = output_folder(args.out, force=args.force)
    written: list[Path] = []

    def write(staging: Path) -> None:
        done = [curveplan.study(s, staging / "study" / Path(s.source).stem, jobs=args.jobs, dask=args.dask,
                                progress=not quiet, report=False) for s in checked]
        summary, kept = tables(done, progress)
        written.extend(write_outputs(summary, kept, staging, command))

    folder.write(write)
    progress(f"wrote {len(written)} files to {args.out} (paper.md, paper.json, figures; the runs in study/)")
    return 0


PAPER = Command(name="paper", description="run the paper's experiments (GA and GWO, 7 cases) over many seeds",
                add_arguments=_add_arguments, run=_run)


@curveplan.hookimpl
def curveplan_register_commands() -> list[Command]:
    return [PAPER]
