"""Where a study's runs go: worker processes on this machine or a Dask cluster (in this process, a loop in
:func:`curveplan.studies.study`). Workers get plain data only and build their own problems; BLAS runs
single-threaded there (the environment of :data:`SINGLE_THREADED`, and threadpoolctl inside each run)."""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Callable, Iterator
from typing import Any

from ..errors import ConfigError
from .execute import execute

__all__ = ["SINGLE_THREADED", "add_parallel_arguments", "run_pool", "dask_client", "run_dask"]

#: Environment set for worker processes, so that BLAS thread counts cannot change results or oversubscribe.
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def add_parallel_arguments(parser: Any) -> None:
    """Declare ``--jobs N`` and ``--dask ADDRESS`` on an argparse parser: how a command that runs a study
    (``curveplan study``, a plugin's command) spreads its runs; pass them on to :func:`study`."""
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    parser.add_argument("--dask", metavar="ADDRESS", help="run on Dask: 'local' (two single-threaded workers) or a "
                        "scheduler address")


def _worker_start() -> None:
    """A pool worker leaves Ctrl-C to the parent, which stops the pool (and keeps what finished)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_pool(todo: list[dict[str, Any]], jobs: int, finished: Callable[[dict[str, Any]], None]) -> None:
    """Runs in *jobs* spawned worker processes with single-threaded BLAS; records arrive as runs finish. On an
    error or Ctrl-C the runs in progress are stopped at once (the pool's processes are this process's children
    that appeared with it, :func:`multiprocessing.active_children`) and the others cancelled."""
    import concurrent.futures as cf  # here, not at start-up: only --jobs needs them
    import multiprocessing

    saved = {k: os.environ.get(k) for k in SINGLE_THREADED}
    os.environ.update(SINGLE_THREADED)  # inherited by the spawned workers before they import numpy
    try:
        pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(todo)), initializer=_worker_start,
                                      mp_context=multiprocessing.get_context("spawn"))
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    started = set(multiprocessing.active_children())
    futures: list[cf.Future[dict[str, Any]]] = []
    try:
        # cells stay together, so that each worker builds few problems
        futures = [pool.submit(execute, task) for task in todo]
        for future in cf.as_completed(futures):
            finished(future.result())
    except BaseException:
        for future in futures:
            future.cancel()
        for process in set(multiprocessing.active_children()) - started:  # the pool's: stop its runs now
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


@contextlib.contextmanager
def dask_client(address: str) -> Iterator[Any]:
    """A Dask client: ``"local"`` starts a cluster of two single-threaded worker processes, anything else is a
    scheduler's address, connected to within Dask's ``distributed.comm.timeouts.connect`` (30 s unless
    configured, e.g. ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=60s``).

    :raises ConfigError: on ``--dask``, naming the address, when dask is missing, the address is malformed or
        no scheduler answers there in time.
    """
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("--dask", "needs dask[distributed]: pip install \"dask[distributed]\"") from None

    cluster = None
    with dask.config.set({"distributed.nanny.pre-spawn-environ": SINGLE_THREADED}):
        if address == "local":
            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                   env=SINGLE_THREADED)
            client = Client(cluster)
        else:
            timeout = dask.config.get("distributed.comm.timeouts.connect")
            try:
                client = Client(address, timeout=timeout)
            except ValueError as err:
                raise ConfigError("--dask", f"{address!r} is not a scheduler address ('local' or like "
                                  f"tcp://host:8786): {err}") from None
            except OSError as err:  # TimeoutError included
                raise ConfigError("--dask", f"no Dask scheduler answered at {address!r} within {timeout} "
                                  f"({err}; the limit is Dask's distributed.comm.timeouts.connect)") from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_dask(todo: list[dict[str, Any]], client: Any, finished: Callable[[dict[str, Any]], None]) -> None:
    """Runs on a Dask cluster; workers get plain data and build their own problems."""
    from dask.distributed import as_completed

    futures = [client.submit(execute, task, key=f"curveplan-run-{task['key']}", pure=False) for task in todo]
    for future in as_completed(futures):
        finished(future.result())
