"""A switchable parallel map: serial, threads, a spawn-based process pool, or dask.

Every task is a pure function of its arguments, so every backend and worker count gives the
same numbers. Results come back in submission order; progress is reported as tasks finish, and
``on_result(index, result)`` is called in the parent as each one finishes, so a caller can write
it to disk at once (nothing finished is lost when the run is killed later).

Worker processes die with their parent, a SIGKILLed parent included (:func:`worker_init`); a
Ctrl-C or SIGTERM in the parent stops the workers at once instead of waiting for their tasks.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Sequence

from femdem_cli.errors import InputError
from femdem_cli.progress import SILENT, Reporter

PR_SET_PDEATHSIG = 1  # linux/prctl.h
_WATCH_PERIOD_S = 0.5


def _limit_threads() -> None:
    # one numba/BLAS thread per worker process: the pool already uses the cores
    os.environ["NUMBA_NUM_THREADS"] = "1"
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    if "numba" in sys.modules:  # already imported: the variable alone comes too late
        try:
            sys.modules["numba"].set_num_threads(1)
        except Exception:  # pragma: no cover - numba without a threading layer
            pass


def _watch_parent(parent: int) -> None:
    # a reparented process has a new getppid(); the parent is gone, so is our work
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(_WATCH_PERIOD_S)


def die_with_parent() -> None:
    """Make this process exit when its parent does, even when the parent is SIGKILLed.

    Two mechanisms: on Linux the kernel sends SIGKILL at the parent's death
    (``prctl(PR_SET_PDEATHSIG)``; it fires when the parent *thread* that started us exits, which
    for our pools is the parent's main thread); everywhere, a daemon thread polls ``getppid()``
    and exits when the process was reparented (catches the death before prctl was set, and
    platforms without prctl).
    """
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - exotic libc
            pass
    if os.getppid() != parent or parent == 1:  # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="femdem-parent-watch").start()


def worker_init() -> None:
    """Initializer of every worker process: one numba thread, die with the parent, and leave
    Ctrl-C to the parent (which stops the pool itself and records what finished).

    A no-op outside a multiprocessing child, so that calling it in the main process by mistake
    (a dask LocalCluster's nannies live there) cannot tie the user's session to its shell."""
    if mp.parent_process() is None:
        return
    _limit_threads()
    die_with_parent()
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread (a dask worker runs plugins elsewhere)
        pass


DASK_EXTRA = 'pip install ".[dask]"'
# keywords of LocalCluster that executor.workers already sets
_SET_BY_US = ("n_workers", "threads_per_worker", "processes")
CONNECT_TIMEOUT_S = 5.0


def _need(module: str, what: str):
    """Import an optional dependency, or say which extra installs it (exit 2)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(f"{what} needs the optional package {module.split('.')[0]}, which is "
                         f"not installed: {DASK_EXTRA}") from None


def _keywords(*classes) -> set[str]:
    import inspect

    out: set[str] = set()
    for c in classes:
        for name, p in inspect.signature(c.__init__).parameters.items():
            if name != "self" and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
                out.add(name)
    return out


def _check_cluster(cluster: dict) -> tuple[str, dict]:
    """``executor.cluster`` as (kind, keywords), each keyword one dask takes, or InputError."""
    opts = dict(cluster or {})
    kind = opts.pop("kind", "local")
    if kind == "slurm":
        jq = _need("dask_jobqueue", "executor.cluster.kind slurm")
        from dask_jobqueue.core import Job

        cls, accepted = jq.SLURMCluster, _keywords(jq.SLURMCluster, jq.slurm.SLURMJob, Job)
    elif kind == "local":
        dd = _need("dask.distributed", "executor.kind dask")
        cls = dd.LocalCluster
        accepted = _keywords(dd.LocalCluster, dd.Nanny, dd.Worker) - set(_SET_BY_US)
        ours = sorted(set(opts) & set(_SET_BY_US))
        if ours:
            raise InputError(f"executor.cluster.{ours[0]}: is set by executor.workers (one "
                             "thread per worker process); remove it from executor.cluster")
    else:  # the config refuses it; a caller from Python may not have gone through it
        raise InputError(f"executor.cluster.kind: {kind!r} is not a cluster kind (local, slurm)")
    unknown = sorted(k for k in opts if k not in accepted)
    if unknown:
        near = sorted(accepted)[:8]
        raise InputError(f"executor.cluster.{unknown[0]}: not a keyword of dask's {cls.__name__} "
                         f"(it takes e.g. {', '.join(near)}, ...)")
    return kind, opts


def check_address(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Refuse a scheduler address nobody listens on (exit 2 before any work), instead of a
    client that waits 30 s and fails the run."""
    import socket
    from urllib.parse import urlsplit

    text = address if "://" in address else f"tcp://{address}"
    parts = urlsplit(text)
    if parts.scheme not in ("tcp", "tls"):
        return  # ucx, inproc, ...: let dask say
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if not host or port is None:
        raise InputError(f"executor.address: {address!r} is not host:port (e.g. "
                         "tcp://10.0.0.1:8786)")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        why = exc.strerror or str(exc) or type(exc).__name__
        raise InputError(f"executor.address: no dask scheduler answers at {address} ({why}); "
                         "start it first, or drop address to start a local cluster") from None


def check_executor(kind: str, address: str | None = None, cluster: dict | None = None) -> None:
    """What a dask executor needs, checked before any work (exit 2, one line): dask (and
    dask_jobqueue for slurm) installed, the cluster's keywords known to dask, a scheduler
    listening at ``address``."""
    if kind != "dask":
        return
    _need("dask.distributed", "executor.kind dask")
    if address:
        check_address(address)
    else:
        _check_cluster(cluster or {})


def _dask_client(address: str | None, cluster: dict | None, workers: int):
    """A client and the cluster it owns (None for an external scheduler, which outlives us)."""
    check_executor("dask", address, cluster)
    from dask.distributed import Client, LocalCluster

    if address:
        return Client(address), None
    kind, opts = _check_cluster(cluster or {})
    if kind == "slurm":
        from dask_jobqueue import SLURMCluster  # optional dependency

        c = SLURMCluster(**opts)
        c.scale(workers)
        return Client(c), c
    # a cancelled task (Ctrl-C) is expected here, not worth a warning per worker on stderr
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    # nor the tornado callback error a Ctrl-C can leave in the client's cancel (seen once in CI:
    # 12 log lines where the run says one)
    logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    c = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, **opts)
    client = Client(c)
    # the worker processes die with us (a SIGKILLed parent included); their nannies are
    # objects of this process, not processes of their own
    client.run(worker_init)
    return client, c


DASK_WAIT_S = 300.0     # default wait for the workers asked for; FEMDEM_DASK_WAIT overrides
DASK_WAIT_ENV = "FEMDEM_DASK_WAIT"


def dask_wait_s() -> float:
    """Seconds to wait for a dask cluster's workers: ``FEMDEM_DASK_WAIT`` or DASK_WAIT_S."""
    text = os.environ.get(DASK_WAIT_ENV, "").strip()
    if not text:
        return DASK_WAIT_S
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0 or value == float("inf"):
        raise InputError(f"{DASK_WAIT_ENV}={text!r}: give the seconds to wait for the dask "
                         "workers, a positive number")
    return value


def wait_for_dask_workers(client, n: int, timeout: float | None = None) -> list[str]:
    """Block until the scheduler has ``n`` running workers; their addresses, sorted.

    A SLURMCluster's ``scale`` only submits jobs, and workers started by hand join when they
    join: placing shards on the workers present at the first one would put all of them there.
    Fewer than ``n`` within ``timeout`` (default :func:`dask_wait_s`) is an InputError that says
    how many came and what to do."""
    timeout = dask_wait_s() if timeout is None else timeout
    try:
        client.wait_for_workers(n, timeout=timeout)
    except TimeoutError:  # distributed's WorkerStartTimeoutError is one
        have = len(client.scheduler_info(n_workers=-1)["workers"])
        where = getattr(client.scheduler, "address", None) or "the scheduler"
        raise InputError(f"dask: {have} of the {n} workers asked for (executor.workers) joined "
                         f"{where} within {timeout:g} s: start more (`dask worker {where}`), "
                         f"wait longer ({DASK_WAIT_ENV}=seconds) or ask for fewer") from None
    return sorted(client.scheduler_info(n_workers=-1)["workers"])


def close_dask(client, cluster) -> None:
    """Close the client and the cluster it started (Client.close alone leaves workers alive)."""
    try:
        client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _reraise_interrupt(exc: BaseException) -> None:
    """Raise the Ctrl-C / SIGTERM behind ``exc``, if there is one.

    A KeyboardInterrupt that lands inside a lock's acquire/release pair (dask's as_completed,
    its client's close) surfaces as "RuntimeError: cannot release un-acquired lock" raised
    while handling it; the run was interrupted, not broken (seen once in five runs of the
    Ctrl-C-to-a-dask-cluster test: exit 3 instead of 130).
    """
    seen = exc.__context__
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            raise seen from None
        seen = seen.__context__


def _stop_pool(pool: cf.Executor) -> None:
    """Stop a pool now: cancel what has not started and end the workers' running tasks."""
    procs = list((getattr(pool, "_processes", None) or {}).values()) if isinstance(pool, cf.ProcessPoolExecutor) else []
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:  # the running tasks would otherwise go on to their end
        try:
            p.terminate()
        except (OSError, AttributeError):
            pass
    for p in procs:
        p.join(timeout=5)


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
            client, owned = _dask_client(address, cluster, workers)
            try:
                try:
                    from dask.distributed import as_completed

                    futs = {client.submit(fn, it, pure=False): i for i, it in enumerate(items)}
                    for fut in as_completed(futs):
                        done(futs[fut], fut.result(), advance)
                finally:
                    close_dask(client, owned)
            except Exception as exc:
                _reraise_interrupt(exc)
                raise
            return results
        if kind == "threads":
            pool: cf.Executor = cf.ThreadPoolExecutor(max_workers=workers)
        else:
            pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                          initializer=worker_init)
        try:
            futs = {pool.submit(fn, it): i for i, it in enumerate(items)}
            for fut in cf.as_completed(futs):
                done(futs[fut], fut.result(), advance)
        except BaseException:
            _stop_pool(pool)
            raise
        pool.shutdown(wait=True)
    return results
