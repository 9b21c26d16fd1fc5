"""Where sweep jobs run: in this process, a spawn process pool (the default), or a Dask
cluster (``--scheduler``; the ``dask`` extra)."""

from __future__ import annotations

import multiprocessing
import os
import shutil
import tempfile
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import apfcc2d
from apfcc2d.apps.sweep.jobs import SweepError, run_job


def execute(todo: list[dict[str, Any]], workers: int, scheduler: str | None,
            on_row: Callable[[dict[str, Any]], None]) -> None:
    """Run jobs on a process pool (spawn) or a Dask cluster; call on_row as rows finish."""
    if not todo:
        return
    if scheduler:
        _execute_dask(todo, scheduler, on_row)
        return
    if workers == 1:
        for job in todo:
            on_row(run_job(job))
        return
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=one_thread)
    try:
        futures = [pool.submit(run_job, job) for job in todo]
        for fut in as_completed(futures):
            on_row(fut.result())
    except BaseException:  # a signal or an error: stop now, not after every queued job
        _stop(pool)
        raise
    pool.shutdown()


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what is queued and end the workers at once (their rows are not written)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def one_thread() -> None:
    """A pool worker is one of many that keep the cores busy: its numba kernels run on one
    thread (unless NUMBA_NUM_THREADS says otherwise), not one per core each. Set before
    numba loads: the kernels are imported only when a run first needs them."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def _execute_dask(todo, scheduler: str, on_row) -> None:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise SweepError("--scheduler: Dask is not installed: pip install "
                         "'apfcc2d[dask]'") from None
    cluster = None
    if scheduler == "local":  # an in-process cluster: threads, for tests and laptops
        cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except OSError as e:
            raise SweepError(f"--scheduler: cannot reach {scheduler}: {e}") from None
        _upload_package(client)
    try:
        futures = client.map(run_job, todo, pure=False)
        for fut in dask_completed(futures):
            on_row(fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _upload_package(client) -> None:
    """Ship this apfcc2d to a remote cluster's workers (they need its dependencies)."""


    pkg = Path(apfcc2d.__file__).parent
    with tempfile.TemporaryDirectory() as d:
        base = shutil.make_archive(str(Path(d) / "apfcc2d"), "zip", pkg.parent, pkg.name)
        client.upload_file(base)
