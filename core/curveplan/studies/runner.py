"""Running a study: every run not finished in its folder, in this process, in worker processes or on Dask,
then its tables and report."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Callable, Mapping
from typing import Any

from ..errors import ConfigError
from ..output import csv_text, dumps, write_atomic
from .backends import dask_client, run_dask, run_pool
from .execute import execute
from .report import write_report
from .result import StudyResult
from .spec import Study, load_study
from .stats import SUMMARY_COLUMNS, summary_rows
from .store import RUN_COLUMNS, Store, check_folder, current, design

__all__ = ["study"]

_log = logging.getLogger("curveplan")


def study(study: str | os.PathLike[str] | Mapping[str, Any] | Study, out: str | os.PathLike[str], *,
          jobs: int = 1, dask: str | None = None, progress: bool = False, report: bool = True,
          started: Callable[[int], None] | None = None) -> StudyResult:
    """Run a study file into the folder *out*: every run not already finished there, then the tables (and,
    with *report*, tests.csv, report.md and its figures).

    :param jobs: worker processes (1: in this process).
    :param dask: ``"local"`` for a local Dask cluster of two single-threaded workers, or a scheduler's address.
    :param progress: a progress bar with ETA on stderr.
    :param started: called with the number of runs to do once they are about to start (after the folder is
        checked and a Dask scheduler answered), e.g. to say what runs.
    :raises ConfigError: a mistake in the study (before anything runs) or an unusable *out*.
    """
    checked = study if isinstance(study, Study) else load_study(study)
    start = time.perf_counter()
    if jobs < 1:
        raise ConfigError("--jobs", f"expected at least 1, got {jobs}")
    folder = check_folder(out)
    store = Store(folder)
    found = store.open()
    try:
        plan = [(cell, seed, cell.key(seed)) for cell, seed in checked.runs()]
        keys = {key for _, _, key in plan}
        done = {k: v for k, v in found.items() if k in keys and current(v)}
        discarded = len(found) - len(done)
        if discarded:
            _log.warning("%d finished run(s) in %s belong to a changed config (or an older curveplan's records); "
                         "they are rerun, not reused",
                         discarded, folder)
        todo = [{"key": key, "label": cell.label, "config": cell.run_config(seed), "seed": seed}
                for cell, seed, key in plan if key not in done]
        write_atomic(folder / "study.json", dumps(checked.to_dict(), indent=2) + "\n")
        with contextlib.ExitStack() as stack:
            # connect first: an unreachable scheduler is one error line, not a progress bar stuck at 0
            client = stack.enter_context(dask_client(dask)) if dask is not None and todo else None
            if started is not None:
                started(len(todo))
            bar = None
            if progress and todo:
                from tqdm import tqdm

                bar = stack.enter_context(tqdm(total=len(todo), unit="run", desc="study", file=sys.stderr,
                                               dynamic_ncols=True))

            def finished(record: dict[str, Any]) -> None:
                store.append(record)
                done[record["key"]] = record
                if bar is not None:
                    bar.update(1)

            if client is not None:
                run_dask(todo, client, finished)
            elif jobs > 1 and len(todo) > 1:
                run_pool(todo, jobs, finished)
            else:
                for task in todo:
                    finished(execute(task))
        records = tuple(done[key] for _, _, key in plan)
        write_atomic(store.path, "".join(dumps(r, sort_keys=True) + "\n" for r in records))
    finally:
        store.close()
    columns, values = design(checked.cells)  # what each cell set, beside its label
    write_atomic(folder / "runs.csv", csv_text([{**r, **values[(r["scenario"], r["label"])]} for r in records],
                                               [*RUN_COLUMNS[:2], *columns, *RUN_COLUMNS[2:]]))
    write_atomic(folder / "summary.csv", csv_text([{**r, **values[(r["scenario"], r["label"])]}
                                                   for r in summary_rows(records)],
                                                  [*SUMMARY_COLUMNS[:2], *columns, *SUMMARY_COLUMNS[2:]]))
    result = StudyResult(study=checked, folder=folder, records=records, ran=len(todo), discarded=discarded,
                         seconds=checked.seconds + time.perf_counter() - start)
    if report:
        write_report(result)
    return result
