"""A study's runs in the IOHprofiler format, which IOHanalyzer reads (its "Supported Data Format": meta-data
``.info`` files, each naming a raw-data ``.dat`` file of runs).

IOHanalyzer compares algorithms on a problem, a (function, dimension) pair: every algorithm it is to set side
by side must be on the same function and the same ``DIM``. So each cell (its label: family, optimizer and
whatever the grid varies) is an algorithm (``algId``), each scenario a function (``funcId``, numbered in the
study's order, ``funcName`` its name), and the dimension is the scenario's (2 or 3: the space the routes are
in), the same for every cell of a scenario whatever its number of decision variables (which ``algInfo``
states). Each seed is a run of instance 1.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..output import write_atomic
from .names import slug
from .result import StudyResult
from .stats import groups

__all__ = ["write_ioh", "IOH_HEADER"]

#: The separation line that starts each run's block of a ``.dat`` file (IOHprofiler's five columns).
IOH_HEADER = '"function evaluation" "current f(x)" "best-so-far f(x)" "current af(x)+b" "best af(x)+b"'


def _quoted(text: str) -> str:
    """*text* as a value of the ``.info`` header line: quoted by ``'``, with no ``'`` inside (made ``"``) and no
    comma (made ``;``): IOHanalyzer splits the line as CSV, and a comma within a quoted value is not safe from
    every CSV reader (a quote that does not open a field does not quote)."""
    return "'" + str(text).replace("'", '"').replace(",", ";") + "'"


def _block(record: Mapping[str, Any]) -> str:
    """One run's block: a row per history entry with a fitness (the evaluations at which the best fitness
    improved, and the run's last evaluation, with which the block must end)."""
    rows = [IOH_HEADER]
    for nfev, fitness, *_ in record["evaluation_history"]:
        if fitness is not None:
            rows.append(f"{nfev} {fitness:+.10e} {fitness:+.10e} {fitness:+.10e} {fitness:+.10e}")
    return "\n".join(rows)


def write_ioh(result: StudyResult, folder: Path) -> list[Path]:
    """Export the runs into *folder*/ioh (replacing what an earlier export left there): per cell a folder
    ``ioh/<label>/`` (the label as a file name) with, per scenario, the meta-data file
    ``IOHprofiler_f<i>_<scenario>.info`` and the raw data ``data_f<i>_<scenario>/IOHprofiler_f<i>_DIM<d>.dat``,
    d the scenario's dimension. Each run (one per seed, instance 1) is a block headed by
    ``"function evaluation" ...`` whose rows are the evaluations at which the best fitness (maximized: 1/length
    for a collision-free route) improved, and the last evaluation. The paths written, ``.info`` before its
    ``.dat``."""
    root = folder / "ioh"
    if root.is_dir():
        shutil.rmtree(root)
    dims = {cell.scenario: cell.loaded.scenario.dim for cell in result.study.cells}
    by_scenario = groups(result.records)
    functions = {scenario: i + 1 for i, scenario in enumerate(by_scenario)}
    folders: dict[str, Path] = {}
    written: list[Path] = []
    for scenario, cells in by_scenario.items():
        fid, name, dim = functions[scenario], slug(scenario), dims[scenario]
        for label, runs in cells.items():
            if label not in folders:  # one folder per label, a suffix where two labels make one name
                base, n = slug(label, "cell"), 1
                while (root / (base if n == 1 else f"{base}-{n}")) in folders.values():
                    n += 1
                folders[label] = root / (base if n == 1 else f"{base}-{n}")
            algorithm = folders[label]
            dat = algorithm / f"data_f{fid}_{name}" / f"IOHprofiler_f{fid}_DIM{dim}.dat"
            dat.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(dat, "\n".join(_block(r) for r in runs) + "\n")
            summaries = [f"1:{r['evaluations']}|{r['fitness'] if r['fitness'] is not None else float('nan'):.10e}"
                         for r in runs]
            k = next((len(r["params"]) for r in runs if r["params"] is not None), None)
            family, optimizer = runs[0]["family"], runs[0]["optimizer"]
            about = f"curveplan study: {family} with {optimizer}" + (f"; {k} decision variables" if k else "")
            header = ", ".join([f"suite = {_quoted('curveplan')}", f"funcId = {fid}", f"funcName = {_quoted(name)}",
                                f"DIM = {dim}", f"maximization = {_quoted('T')}", f"algId = {_quoted(label)}",
                                f"algInfo = {_quoted(about)}"])
            info = algorithm / f"IOHprofiler_f{fid}_{name}.info"
            write_atomic(info, f"{header}\n%\n{dat.relative_to(algorithm).as_posix()}, {', '.join(summaries)}\n")
            written += [info, dat]
    return written
