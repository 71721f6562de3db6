"""Local worker processes: how each one starts, and a pool of them stopped at once.

Worker processes die with their parent, a SIGKILLed parent included (:func:`worker_init`); a
Ctrl-C or SIGTERM in the parent stops the workers at once instead of waiting for their tasks
(:func:`stop_pool`). :func:`worker_init` is also what every dask worker
(:mod:`~femdem_cli.parallel.dask_client`) and every resident executor's process
(``coupling/worker``) runs first. Standard library only: a worker imports it before numba.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time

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


def start_pool(workers: int) -> cf.ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes, each started by :func:`worker_init` (spawned:
    a fork of a process that runs threads can inherit a lock one of them holds)."""
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                  initializer=worker_init)


def stop_pool(pool: cf.Executor) -> None:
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
