"""One run of a study, in this process or in a worker, from plain data only: :func:`curveplan.run.run_one`
plus the run's key."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Mapping
from typing import Any

from ..config import OptimizerSpec
from ..output import finite
from ..problem import RouteProblem
from ..result import OptimizeResult
from ..run import loaded_config, run_one, run_optimizer

__all__ = ["execute", "run_seeds"]


def execute(task: Mapping[str, Any]) -> dict[str, Any]:
    """Carry out one run of a study: *task* holds plain data only (``key``, ``label``, ``config``, the resolved
    run config, ``seed``), so it can be sent to another process or machine. Returns the run's record (one
    line of runs.jsonl): :meth:`curveplan.RunResult.to_dict` with the run's ``key``, labelled as its cell."""
    start = time.perf_counter()
    config = loaded_config(task["config"])
    spec = dataclasses.replace(config.optimizers[0], seed=int(task["seed"]), label=task["label"])
    result = run_one(config, spec, setup_seconds=time.perf_counter() - start)
    return finite({"key": task["key"], **result.to_dict()})


def run_seeds(problem: RouteProblem, spec: OptimizerSpec, seeds: Iterable[int]) -> list[OptimizeResult]:
    """The results of *spec*'s optimizer on *problem*, one search per seed (its budget and options kept)."""
    return [run_optimizer(problem, dataclasses.replace(spec, seed=int(seed)))[0] for seed in seeds]
