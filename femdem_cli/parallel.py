"""A switchable parallel map: serial, threads, a spawn-based process pool, or dask.

Every task is a pure function of its arguments, so every backend and worker count gives the
same numbers. Results come back in submission order; progress is reported as tasks finish.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
from typing import Any, Callable, Sequence

from femdem_cli.progress import SILENT, Reporter


def _limit_threads() -> None:
    # one numba/BLAS thread per worker process: the pool already uses the cores
    os.environ["NUMBA_NUM_THREADS"] = "1"
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["OPENBLAS_NUM_THREADS"] = "1"


def _dask_client(address: str | None, cluster: dict | None, workers: int):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise RuntimeError("executor.kind dask needs the 'dask' extra: pip install 'femdem-cli[dask]'") from exc
    if address:
        return Client(address)
    cluster = dict(cluster or {})
    kind = cluster.pop("kind", "local")
    if kind == "slurm":
        from dask_jobqueue import SLURMCluster  # optional dependency

        c = SLURMCluster(**cluster)
        c.scale(workers)
        return Client(c)
    return Client(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, **cluster))


def pmap(fn: Callable, items: Sequence[Any], kind: str = "serial", workers: int = 1,
         reporter: Reporter = SILENT, description: str = "tasks", address: str | None = None,
         cluster: dict | None = None, info: Callable[[Any], str] | None = None) -> list:
    """Apply ``fn`` to every item; return the results in order."""
    items = list(items)
    results: list = [None] * len(items)
    with reporter.task(description, len(items)) as advance:
        if kind == "serial" or (workers <= 1 and kind in ("process", "threads")) or len(items) <= 1:
            for i, it in enumerate(items):
                results[i] = fn(it)
                advance(1, info(results[i]) if info else "")
            return results
        if kind == "dask":
            client = _dask_client(address, cluster, workers)
            try:
                from dask.distributed import as_completed

                futs = {client.submit(fn, it, pure=False): i for i, it in enumerate(items)}
                for fut in as_completed(futs):
                    i = futs[fut]
                    results[i] = fut.result()
                    advance(1, info(results[i]) if info else "")
            finally:
                client.close()
            return results
        if kind == "threads":
            pool = cf.ThreadPoolExecutor(max_workers=workers)
        else:
            pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                          initializer=_limit_threads)
        with pool:
            futs = {pool.submit(fn, it): i for i, it in enumerate(items)}
            for fut in cf.as_completed(futs):
                i = futs[fut]
                results[i] = fut.result()
                advance(1, info(results[i]) if info else "")
    return results
