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

from femdem_cli.errors import InputError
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


def open_dask(address: str | None, cluster: dict | None, workers: int):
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
