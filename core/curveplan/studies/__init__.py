"""Studies: many seeds of many configurations, the runs a comparison of methods rests on (docs/studies.md).

:func:`study` runs a study file: a run config's tables plus ``[study]``, expanded into cells (scenario x
variant x grid point, :mod:`.spec`), each run for every seed (:mod:`.execute`, through the same
:func:`curveplan.run.run_one` as ``curveplan run``) in this process, in worker processes or on a Dask cluster
(:mod:`.backends`); finished runs are kept in ``runs.jsonl`` as they finish, so an interrupted study resumes
where it stopped (:mod:`.store`). The tables' statistics are in :mod:`.stats` (bootstrap intervals in
:mod:`.bootstrap`, the tests' smallest attainable p in :mod:`.power`), the curves and times against time in
:mod:`.anytime`, report.md and its figures in :mod:`.report`, the cells compared across a study's scenes
(performance profile, ECDF of (scene, target) pairs, ranks and their tests) in :mod:`.across`.
:func:`run_seeds` and :func:`summarize` are the minimal helpers for one problem.
"""

from __future__ import annotations

from .backends import SINGLE_THREADED, add_parallel_arguments
from .execute import execute, run_seeds
from .result import StudyResult
from .runner import study
from .spec import Cell, Study, load_study
from .stats import SUMMARY_COLUMNS, SeedSummary, success, summarize, summary_rows, wilson
from .store import RECORD_FIELDS, RUN_COLUMNS

__all__ = ["run_seeds", "SeedSummary", "summarize", "Study", "Cell", "StudyResult", "load_study", "study",
           "add_parallel_arguments", "execute", "success", "summary_rows", "wilson", "RUN_COLUMNS", "SUMMARY_COLUMNS",
           "RECORD_FIELDS", "SINGLE_THREADED"]
