"""The stateless parallel map: serial, threads, a spawn-based process pool, or dask.

Every task is a pure function of its arguments, so every backend and worker count gives the
same numbers. Results come back in submission order; progress is reported as tasks finish, and
``on_result(index, result)`` is called in the parent as each one finishes, so a caller can write
it to disk at once (nothing finished is lost when the run is killed later).
"""

from __future__ import annotations

import concurrent.futures as cf
from typing import Any, Callable, Sequence

from femdem_cli.parallel.dask_client import (ClusterLost, WorkerWatch, close_dask, open_dask,
                                             reraise_interrupt, watched_result, workers_of)
from femdem_cli.parallel.process_pool import start_pool, stop_pool
from femdem_cli.progress import SILENT, Reporter


def pmap(fn: Callable, items: Sequence[Any], kind: str = "serial", workers: int = 1,
         reporter: Reporter = SILENT, description: str = "tasks", address: str | None = None,
         cluster: dict | None = None, info: Callable[[Any], str] | None = None,
         on_result: Callable[[int, Any], None] | None = None) -> list:
    """Apply ``fn`` to every item; return the results in order.

    ``on_result(i, result)`` runs in the calling process as soon as item ``i`` finishes (in
    completion order). An exception (KeyboardInterrupt included) stops every worker before it
    propagates; results already passed to ``on_result`` are the ones that survive.
    """
    items = list(items)
    results: list = [None] * len(items)

    def done(i: int, r: Any, advance) -> None:
        results[i] = r
        if on_result is not None:
            on_result(i, r)
        advance(1, info(r) if info else "")

    with reporter.task(description, len(items)) as advance:
        if kind == "serial" or (workers <= 1 and kind in ("process", "threads")) or len(items) <= 1:
            for i, it in enumerate(items):
                done(i, fn(it), advance)
            return results
        if kind == "dask":
            client, owned = open_dask(address, cluster, workers)
            try:
                try:
                    futs = {client.submit(fn, it, pure=False): i for i, it in enumerate(items)}
                    try:
                        for fut, r in _as_completed(client, futs):
                            done(futs[fut], r, advance)
                    except ClusterLost:
                        raise
                    except Exception as exc:  # futures cancelled: the scheduler is gone
                        workers_of(client)
                        if type(exc).__name__ == "KilledWorker":  # workers died under a task
                            raise ClusterLost(f"dask: {' '.join(str(exc).split())}") from None
                        raise
                finally:
                    close_dask(client, owned)
            except Exception as exc:
                reraise_interrupt(exc)
                raise
            return results
        if kind == "threads":
            pool: cf.Executor = cf.ThreadPoolExecutor(max_workers=workers)
        else:
            pool = start_pool(workers)
        try:
            futs = {pool.submit(fn, it): i for i, it in enumerate(items)}
            for fut in cf.as_completed(futs):
                done(futs[fut], fut.result(), advance)
        except BaseException:
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)
    return results


def _as_completed(client, futs):
    """(future, result) as the futures finish, the cluster watched meanwhile
    (``WorkerWatch``): a scheduler gone or every worker gone is a ClusterLost, not a wait for
    ever."""
    from dask.distributed import wait

    watch = WorkerWatch(client)
    pending = set(futs)
    while pending:
        try:
            finished, pending = wait(pending, timeout=watch.period_s, return_when="FIRST_COMPLETED")
        except TimeoutError:  # distributed's TimeoutError is the builtin one
            watch.check()
            continue
        for fut in finished:
            # watched too: a result whose worker dies before it is fetched is lost (seen in
            # CI, every worker killed: a bare result() waited for ever)
            yield fut, watched_result(fut, watch.check, watch.period_s)
