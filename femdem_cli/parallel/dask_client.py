"""A dask client and the cluster it owns: checked, started or connected to, waited for, closed.

What ``executor.kind: dask`` needs is checked before any work (:func:`check_executor`, exit 2
with one line); :func:`open_dask` connects to an existing scheduler (``address``) or starts a
``LocalCluster`` or a dask-jobqueue ``SLURMCluster`` (``executor.cluster``), whose workers run
:func:`~femdem_cli.parallel.process_pool.worker_init`; :func:`close_dask` closes both. dask is
an optional dependency, imported only here and only when used.
"""

from __future__ import annotations

import logging
import os
import sys
import time

from femdem_cli.errors import InputError, RunFailed
from femdem_cli.parallel.process_pool import worker_init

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
        import shutil

        if shutil.which("sbatch") is None:  # dask-jobqueue would retry its submission for minutes
            raise InputError("executor.cluster.kind: slurm submits its workers with sbatch, "
                             "which is not on PATH (not a SLURM login node?); run where "
                             "sbatch is, or use executor.cluster.kind local")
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
    """Refuse, before any work (exit 2, one line naming the key), a scheduler address that is
    malformed, that nobody listens on, or where what listens is not a dask scheduler (a web
    server, another service: a client would wait there for minutes, saying nothing)."""
    import socket

    from femdem_cli.parallel.addresses import address_parts

    try:
        scheme, host, port = address_parts(address)
    except ValueError as exc:  # a caller from Python may not have gone through the config
        raise InputError(f"executor.address: {exc}") from None
    if scheme == "ucx":
        import importlib.util

        if importlib.util.find_spec("ucp") is None:
            raise InputError(f"executor.address: {address!r} needs dask's UCX transport "
                             "(the ucx-py package), which is not installed; use tcp://")
        return
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        why = exc.strerror or str(exc) or type(exc).__name__
        raise InputError(f"executor.address: no dask scheduler answers at {address} ({why}); "
                         "start it first, or drop address to start a local cluster") from None
    why = _not_a_scheduler(address if "://" in address else f"{scheme}://{address}", timeout)
    if why:
        raise InputError(f"executor.address: what listens at {address} is not a dask "
                         f"scheduler ({why}); give the scheduler's address (`dask scheduler` "
                         "prints it)")


def _not_a_scheduler(address: str, timeout: float) -> str | None:
    """Why ``address`` is not a dask scheduler (None: it is one): dask's handshake and an
    ``identity`` call, within ``timeout`` seconds."""
    import asyncio

    from distributed.comm import connect

    async def identity():
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            await comm.close()

    try:
        info = asyncio.run(asyncio.wait_for(identity(), timeout))
    except (asyncio.TimeoutError, TimeoutError):
        return f"no dask answer within {timeout:g} s"
    except Exception as exc:  # a closed connection, bytes that are not dask's protocol
        if isinstance(exc, OSError) and "closed" in str(exc).lower() or isinstance(
                exc, (ConnectionError, EOFError)):
            return "it closed the connection at dask's handshake"
        return f"its answer is not dask's protocol: {type(exc).__name__}"
    kind = info.get("type") if isinstance(info, dict) else None
    return None if kind == "Scheduler" else f"it answers as {kind or type(info).__name__!s}"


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


def quiet_logs() -> None:
    """distributed's loggers (each has a level of its own) at CRITICAL in this process."""
    for name in ["distributed", *logging.root.manager.loggerDict]:
        if name == "distributed" or name.startswith("distributed."):
            logging.getLogger(name).setLevel(logging.CRITICAL)


def open_dask(address: str | None, cluster: dict | None, workers: int):
    """A client and the cluster it owns (None for an external scheduler, which outlives us)."""
    check_executor("dask", address, cluster)
    from dask.distributed import Client, LocalCluster

    # the client's own log lines (a lost connection, its reconnection attempts) are not for a
    # user: the run's one line says what failed (ClusterLost)
    quiet_logs()
    if address:
        return _quiet_all_exit(Client(address)), None
    kind, opts = _check_cluster(cluster or {})
    if kind == "slurm":
        from dask_jobqueue import SLURMCluster  # optional dependency

        c = SLURMCluster(**opts)
        c.scale(workers)
        return _quiet_all_exit(Client(c)), c
    # a cancelled task (Ctrl-C) is expected here, not worth a warning per worker on stderr;
    # nor a worker's "failed to communicate with scheduler during heartbeat" (ERROR, with a
    # 30-line traceback) when a Ctrl-C to the process group ends the scheduler first (seen in
    # a fresh-clone CI run): the run's one line says what happened
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
    # nor the tornado callback error a Ctrl-C can leave in the client's cancel (seen once in CI:
    # 12 log lines where the run says one)
    logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    c = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, **opts)
    client = _quiet_all_exit(Client(c))
    # the worker processes die with us (a SIGKILLed parent included); their nannies are
    # objects of this process, not processes of their own
    client.run(worker_init)
    return client, c


def _quiet_all_exit(client):
    """``client`` with its event loop dropping dask's own AllExit (a control-flow exception of
    its gather) when the task that raised it was never awaited: a result fetch given up after
    its timeout (pmap's watched wait) leaves one, and asyncio logged it as "Task exception was
    never retrieved" with a traceback, on a run whose one line says what happened. Every
    other unhandled exception goes to asyncio's default handler, as before."""
    loop = client.loop.asyncio_loop

    def handler(lp, context):
        if type(context.get("exception")).__name__ != "AllExit":
            lp.default_exception_handler(context)

    loop.set_exception_handler(handler)
    return client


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


class ClusterLost(RunFailed):
    """The dask cluster stopped working under a run (its scheduler gone, every worker gone for
    longer than :func:`dask_wait_s`): exit 1, the run's file records why and ``--resume``
    continues it on a cluster that works."""


SAY_EVERY_S = 30.0   # a waiting line at once, then this often


def _say(msg: str) -> None:
    # a wait is never silent, -q or not: it says what it waits for and for how long
    print(msg, file=sys.stderr, flush=True)


def where(client) -> str:
    return getattr(client.scheduler, "address", None) or "the scheduler"


def workers_of(client) -> dict:
    """The scheduler's workers now; ClusterLost when the scheduler no longer answers (the
    client reconnects for 30 s, then reports no workers at all, as a KeyError)."""
    lost = ClusterLost(f"dask: the scheduler at {where(client)} stopped answering: the run "
                       "lost its cluster; --resume continues it once a scheduler runs")
    if client.status != "running":
        raise lost
    try:  # scheduler_info, bounded: a scheduler that hangs is no better than a dead one
        info = client.sync(client.scheduler.identity, n_workers=-1,
                           callback_timeout=CONNECT_TIMEOUT_S)
    except Exception:
        raise lost from None
    workers = info.get("workers") if isinstance(info, dict) else None
    if workers is None or client.status != "running":
        raise lost
    return workers


def wait_for_dask_workers(client, n: int, timeout: float | None = None,
                          during_run: bool = False) -> list[str]:
    """Block until the scheduler has ``n`` running workers; their addresses, sorted.

    A SLURMCluster's ``scale`` only submits jobs, and workers started by hand join when they
    join: placing shards on the workers present at the first one would put all of them there.
    While fewer than ``n`` are there it says so on stderr, with the time left (at once, then
    every SAY_EVERY_S). Fewer than ``n`` within ``timeout`` (default :func:`dask_wait_s`): an
    InputError (exit 2) before the run, a ClusterLost (exit 1) ``during_run`` (every worker
    lost); both say how many came and what to do. A scheduler gone: ClusterLost."""
    timeout = dask_wait_s() if timeout is None else timeout
    at = where(client)
    start = time.monotonic()
    said = None
    while True:
        have = len(workers_of(client))
        if have >= n:
            return sorted(workers_of(client))
        now = time.monotonic()
        left = timeout - (now - start)
        if left <= 0:
            break
        if said is None or now - said >= SAY_EVERY_S:
            what = (f"every worker of {at} left; waiting for one to join" if during_run
                    else f"waiting for the {n} workers of executor.workers at {at} ({have} "
                         "joined)")
            _say(f"dask: {what}: {left:.0f} s left ({DASK_WAIT_ENV} sets the wait)")
            said = now
        try:
            client.wait_for_workers(n, timeout=min(1.0, left))
        except Exception:  # TimeoutError; the scheduler's loss is seen by workers_of
            pass
    if during_run:
        raise ClusterLost(f"dask: every worker of {at} left and {have} of the {n} needed "
                          f"joined within {timeout:g} s; the run stopped: start workers "
                          f"(`dask worker {at}`) and --resume")
    raise InputError(f"dask: {have} of the {n} workers asked for (executor.workers) joined "
                     f"{at} within {timeout:g} s: start more (`dask worker {at}`), "
                     f"wait longer ({DASK_WAIT_ENV}=seconds) or ask for fewer")


def watched_result(fut, check, period_s: float = 1.0):
    """A dask future's (or actor call's) result, ``check()`` run every ``period_s`` while it
    is not there: ``check`` raises to give up (a scheduler gone, a worker lost). A bare
    ``result()`` can wait for ever: for a result lost with its worker (the scheduler computes
    it again, on a worker that may never come), for a call to a killed worker (the 30 s
    connect timeout). A task's own TimeoutError is re-raised: it comes back at once, where
    the wait's own takes ``period_s`` (``fut.done()`` after the wait cannot tell them apart: a
    result that arrived as the wait ran out read as the task's error, and a shard was rebuilt
    for nothing, seen in CI)."""
    while True:
        start = time.monotonic()
        try:
            return fut.result(timeout=period_s)
        except TimeoutError:
            if fut.done() and time.monotonic() - start < 0.5 * period_s:
                raise
            check()


class WorkerWatch:
    """What a run on dask checks while it waits for results: its scheduler answers, and it
    has a worker; with none, it waits (saying so) for one to join, then fails the run."""

    def __init__(self, client, period_s: float = 1.0):
        self.client, self.period_s = client, period_s

    def check(self) -> None:
        if not workers_of(self.client):
            wait_for_dask_workers(self.client, 1, during_run=True)


def close_dask(client, cluster) -> None:
    """Close the client and the cluster it started (Client.close alone leaves workers alive)."""
    try:
        # bounded: with its scheduler gone a plain close waits out the reconnection (30-60 s)
        client.close(timeout=2 * CONNECT_TIMEOUT_S)
    except Exception:  # TimeoutError: nothing left to close cleanly; the error in flight says
        if client.status == "running":  # what went wrong
            raise
    finally:
        if cluster is not None:
            cluster.close()


def reraise_interrupt(exc: BaseException) -> None:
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
