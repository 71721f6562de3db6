"""Where the Gauss points' REVs live and run: one executor per run, created once, closed at the
run's end or on any error.

Every executor deals the n points out to its shards (one :class:`RevShard` each) like cards —
point i to shard i mod k — and offers the shard operations over all n points (arguments and
results in point order). Dealt, not cut into contiguous blocks: the Gauss points of a band
cost several times the others (their REVs strain faster, so each call takes more DEM steps),
and a band is a contiguous region of the mesh. On the paper-scale 5 × 10 runs to 8 %, the
upper half of the Gauss points did 84–87 % of the DEM work, so with two contiguous shards one
worker idled for 40 % of the run; dealt, the two shares differ by under 1.5 %. The one shard
of ``threads`` holds its points in the same dealt order, as numba's ``prange`` cuts its range
into one contiguous block per thread.

* ``serial``  – one shard in this process, one numba thread;
* ``threads`` – one shard in this process, numba ``prange`` over its REVs on ``workers``
  threads;
* ``process`` – one shard per spawned worker process (one numba thread each), resident: the
  driver sends strain increments and receives stresses (what residency saves is measured by
  ``femdem bench`` with a stateless variant, ``experiments/bench_coupled.ShippingExecutor``);
* ``dask``    – one shard per dask worker as a dask actor (resident too): an existing scheduler
  (``address``), a ``LocalCluster``, or a dask-jobqueue ``SLURMCluster`` from
  ``executor.cluster`` (``{kind: slurm, cores: .., memory: .., ...}``).

A shard's answer does not depend on where it runs or how the points are chunked, so every
backend and worker count gives bitwise the same numbers (tested).
"""

from __future__ import annotations

import multiprocessing as mp

import numpy as np

from femdem_cli.coupling.shard import RevShard
from femdem_cli.coupling.worker import serve
from femdem_cli.dem.rev import PointParams
from femdem_cli.dem.state import DemParams, RevState
from femdem_cli.parallel.dask_client import (ClusterLost, close_dask, open_dask,
                                             wait_for_dask_workers, watched_result, workers_of)

EXECUTOR_KINDS = ("serial", "threads", "process", "dask")  # executor.kind


def deal(n: int, parts: int) -> list[np.ndarray]:
    """Point indices (int64) of each of ``parts`` shards, point i to shard i mod parts (no empty
    shard: at most n of them)."""
    parts = max(1, min(parts, n))
    return [np.arange(k, n, parts, dtype=np.int64) for k in range(parts)]


def _scatter(parts: list[np.ndarray], index: list[np.ndarray], n: int) -> np.ndarray:
    """The shards' arrays (their points first) back in point order (n, ...)."""
    out = np.empty((n,) + parts[0].shape[1:], dtype=parts[0].dtype)
    for p, idx in zip(parts, index):
        out[idx] = p
    return out


class Executor:
    """Shard operations over all points; subclasses say how a call reaches each shard."""

    kind = "base"

    def __init__(self, states: list[RevState], material: DemParams, point: PointParams,
                 workers: int = 1):
        self.material, self.point = material, point
        self.parts = deal(len(states), workers)     # point indices of each shard
        self.n = len(states)
        self.grains = np.array([st.n for st in states], np.int64)

    # subclasses: _call(op, per_shard_args) -> list of results, one per shard, in order
    def _call(self, op: str, args: list[tuple]) -> list:
        raise NotImplementedError

    def _split(self, a: np.ndarray) -> list[tuple]:
        return [(a[idx],) for idx in self.parts]

    def pick(self, items: list) -> list[list]:
        """A list over the points (e.g. REV states) as one list per shard."""
        return [[items[i] for i in idx] for idx in self.parts]

    def gather(self, per_shard: list[list]) -> list:
        """One list per shard back to one list in point order."""
        out = [None] * self.n
        for part, idx in zip(per_shard, self.parts):
            for i, item in zip(idx, part):
                out[i] = item
        return out

    def _merge(self, results: list[dict]) -> dict:
        return {k: _scatter([r[k] for r in results], self.parts, self.n) for k in results[0]}

    def evaluate(self, hs: np.ndarray) -> dict:
        """hs (n, 2, 2) -> stress (n, 2, 2), status, steps, reached, cn (n,); trials kept."""
        return self._merge(self._call("evaluate", self._split(hs)))

    def commit(self) -> None:
        self._call("commit", [() for _ in self.parts])

    def advance(self, hs: np.ndarray, rebuild=False, measure: bool = False,
                active: np.ndarray | None = None) -> dict:
        """hs (n, 2, 2) -> stress (n, 2, 2), status, steps, cn (n,); the REVs advanced in place
        (explicit scheme: no trial, nothing to commit). ``rebuild``: bool or (n,) bool per
        point; ``active`` (n,) bool: the points this call strains (None: all)."""
        rb = np.broadcast_to(np.asarray(rebuild, dtype=bool), (self.n,))
        act = None if active is None else np.asarray(active, dtype=bool)
        return self._merge(self._call("advance", [
            (hs[idx], rb[idx], measure, None if act is None else act[idx])
            for idx in self.parts]))

    def perturb(self, hs: np.ndarray) -> dict:
        """hs (n, k, 2, 2) -> stress (n, k, 2, 2), status, steps (n, k); nothing kept."""
        return self._merge(self._call("perturb", self._split(hs)))

    def operator(self, which: str, condensed: bool, subset: np.ndarray | None = None
                 ) -> np.ndarray:
        """(n, 4, 4) contact-list operators; with ``subset`` (n,) bool only those points'."""
        if subset is None:
            args = [(which, condensed) for _ in self.parts]
        else:
            sub = np.asarray(subset, dtype=bool)
            args = [(which, condensed, sub[idx]) for idx in self.parts]
        return _scatter(self._call("operator", args), self.parts, self.n)

    def states(self) -> list[RevState]:
        return self.gather(self._call("states", [() for _ in self.parts]))

    def load(self, states: list[RevState]) -> None:
        self._call("load", [(part,) for part in self.pick(states)])

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LocalExecutor(Executor):
    """serial or threads: one shard in this process."""

    def __init__(self, states, material, point, threads: int = 0, shard_class=RevShard):
        super().__init__(states, material, point, 1)
        self.kind = "threads" if threads > 1 else "serial"
        # one shard holding its points dealt over the threads (prange's blocks, module doc)
        self.parts = [np.concatenate(deal(self.n, max(threads, 1)))]
        self.shard = shard_class(self.pick(states)[0], material, point, threads)

    def _call(self, op, args):
        return [getattr(self.shard, op)(*args[0])]


# ---- worker processes -----------------------------------------------------------------------

class WorkerError(RuntimeError):
    """An exception inside a worker (a bug): its traceback is the message."""


class ProcessExecutor(Executor):
    kind = "process"

    def __init__(self, states, material, point, workers: int = 2, shard_class=RevShard):
        super().__init__(states, material, point, workers)
        ctx = mp.get_context("spawn")
        self.conns, self.procs = [], []
        try:
            for _ in self.parts:
                parent, child = ctx.Pipe()
                p = ctx.Process(target=serve, args=(child,), daemon=True)
                p.start()
                child.close()
                self.conns.append(parent)
                self.procs.append(p)
            self._rpc("init", [(shard_class, part, material, point, 0)
                               for part in self.pick(states)])
        except BaseException:
            self.close()
            raise

    def _call(self, op, args):
        return self._rpc(op, args)

    def _rpc(self, op, args):
        for conn, a in zip(self.conns, args):
            try:
                conn.send((op, a))
            except OSError:
                raise WorkerError("a worker process died")
        out, errors = [], []
        for conn in self.conns:
            try:
                tag, val = conn.recv()
            except (EOFError, OSError):
                tag, val = "error", "a worker process died"
            (out if tag == "ok" else errors).append(val)
        if errors:
            raise WorkerError(errors[0])
        return out

    def close(self) -> None:
        for conn in self.conns:
            try:
                conn.send(("stop", ()))
            except (OSError, BrokenPipeError):
                pass
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)
        for conn in self.conns:
            conn.close()
        self.conns, self.procs = [], []


# ---- dask -----------------------------------------------------------------------------------

class DaskExecutor(Executor):
    """One shard per dask worker, each a dask actor pinned to its own worker: it waits for as
    many workers as it has shards (``FEMDEM_DASK_WAIT`` seconds, default 300: a SLURM job
    queues, workers started by hand join one by one) and pins shard k to the k-th of them; too
    few in time is a one-line InputError saying how many came.

    A worker lost mid-run (killed, its node gone) loses its shards' REVs; each is rebuilt on a
    surviving worker from the last committed states the driver holds — those of the last
    ``states()`` (the checkpoint asks for them) or ``load()``, else the initial ones — by
    replaying the shard's evaluations and commits (or, explicit scheme, its in-place advances)
    since, and the call is retried. A shard's
    answer is a pure function of its states and the strains it was given, so the run goes on
    bitwise unchanged. ``recoveries`` counts the shards rebuilt."""

    kind = "dask"
    STATEFUL = ("evaluate", "commit", "load", "advance")   # calls that change a shard's REVs

    def __init__(self, states, material, point, workers: int = 2, address: str | None = None,
                 cluster: dict | None = None, shard_class=RevShard):
        super().__init__(states, material, point, workers)
        self.shard_class = shard_class
        self.recoveries = 0
        # per shard: committed states known here, and the stateful calls made since
        self._base = self.pick(states)
        self._log: list[list[tuple]] = [[] for _ in self.parts]
        self.client, self.cluster = open_dask(address, cluster, len(self.parts))
        try:
            names = wait_for_dask_workers(self.client, len(self.parts))
            where = [names[k % len(names)] for k in range(len(self.parts))]
            futs = [self._submit(k, w) for k, w in enumerate(where)]
            self.actors, self.placement = [None] * len(futs), list(where)  # shard k's worker
            for k, f in enumerate(futs):
                try:
                    self.actors[k] = self._placed(f, where[k])
                except OSError:      # its worker left during the start: on a survivor
                    self._rebuild(k)
        except BaseException:
            self.close()
            raise

    def _submit(self, k: int, worker: str):
        return self.client.submit(self.shard_class, self._base[k], self.material, self.point, 0,
                                  actor=True, workers=[worker], allow_other_workers=False,
                                  pure=False)

    def _alive(self) -> set[str]:
        return set(workers_of(self.client))   # ClusterLost when the scheduler is gone

    def _lost(self, worker: str, settle_s: float = 10.0) -> bool:
        """Whether ``worker`` left the cluster (given the scheduler ``settle_s`` to notice)."""
        import time

        deadline = time.monotonic() + settle_s
        while worker in self._alive():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.1)
        return True

    def _rebuild(self, k: int) -> None:
        """Shard k again, on the surviving worker with the fewest shards, at the state it had;
        on another if that one leaves too before the shard stands (with none left: the wait
        of :func:`wait_for_dask_workers`, then ClusterLost)."""
        while True:
            alive = self._alive() or set(wait_for_dask_workers(self.client, 1, during_run=True))
            load = {w: sum(p == w for i, p in enumerate(self.placement) if i != k) for w in alive}
            worker = min(sorted(alive), key=load.get)
            try:
                actor = self._placed(self._submit(k, worker), worker)
                for op, args in self._log[k]:
                    self._result(getattr(actor, op)(*args), worker)
            except ClusterLost:
                raise
            except Exception:
                if not self._lost(worker):
                    raise                    # the shard failed, not its worker: a bug
                continue
            self.actors[k], self.placement[k] = actor, worker
            self.recoveries += 1
            return

    def _placed(self, fut, worker: str, poll_s: float = 1.0):
        """The actor of a shard submitted to ``worker``. A worker that leaves before it
        stands fails the wait (a task pinned to a worker the scheduler lost waits for it
        for ever: two workers SIGKILLed together, the second still listed when the first's
        shard was sent to it, hung a run)."""
        def check() -> None:
            if worker not in self._alive():   # ClusterLost when the scheduler is gone
                fut.cancel()
                raise OSError(f"dask: worker {worker} left before its shard stood") from None

        return watched_result(fut, check, poll_s)

    def _record(self, k: int, op: str, args: tuple, result) -> None:
        log = self._log[k]
        if op == "load":
            self._base[k], log[:] = list(args[0]), []
        elif op == "states":  # the committed states: what remains is the pending trial
            self._base[k] = list(result)
            del log[:max((i for i, e in enumerate(log) if e[0] in ("commit", "advance")),
                         default=-1) + 1]
        elif op == "evaluate":  # a later evaluation replaces the trial of an earlier one
            while log and log[-1][0] == "evaluate":
                log.pop()
            log.append((op, args))
        elif op in ("commit", "advance"):   # advance: the explicit scheme's in-place call
            log.append((op, args))

    def _result(self, fut, worker: str | None = None, poll_s: float = 1.0):
        """An actor call's result, the scheduler checked every ``poll_s`` meanwhile (a call
        to a worker that lost its scheduler waits for the client's 30 s reconnection), and
        ``worker``, the shard's, still in its list (a call in flight to a killed worker can
        wait out the 30 s connect timeout before it fails)."""
        def check() -> None:
            if self.client.status != "running":
                workers_of(self.client)   # ClusterLost
            if worker is not None and worker not in self._alive():
                raise OSError(f"dask: worker {worker} left during a call") from None

        return watched_result(fut, check, poll_s)

    def _call(self, op, args):
        if self.client.status != "running":   # the scheduler is gone: fail, never hang
            workers_of(self.client)
        futs = []
        for a, x in zip(self.actors, args):
            try:
                futs.append(getattr(a, op)(*x))
            except Exception as exc:   # an actor whose worker the scheduler already lost
                futs.append(exc)
        out = []
        for k, (f, x) in enumerate(zip(futs, args)):
            try:
                if isinstance(f, Exception):
                    raise f
                r = self._result(f, self.placement[k])
            except ClusterLost:
                raise
            except Exception:
                if self.client is None:
                    raise
                self._alive()                # a scheduler gone: ClusterLost (exit 1)
                if not self._lost(self.placement[k]):
                    raise                    # the shard failed, not its worker: a bug
                self._rebuild(k)
                r = getattr(self.actors[k], op)(*x).result()
            if op in self.STATEFUL or op == "states":
                self._record(k, op, x, r)
            out.append(r)
        return out

    def close(self) -> None:
        client, cluster = getattr(self, "client", None), getattr(self, "cluster", None)
        self.actors = []
        if client is not None:
            self.client = None
            close_dask(client, cluster)


def slurm_job_script(cluster: dict) -> str:
    """The batch script a ``SLURMCluster`` built from ``executor.cluster`` would submit
    (nothing is submitted): what a user checks before moving a run to a cluster."""
    from dask_jobqueue import SLURMCluster

    opts = {k: v for k, v in dict(cluster).items() if k != "kind"}
    c = SLURMCluster(**opts)
    try:
        return c.job_script()
    finally:
        c.close()


def make_executor(kind: str, states: list[RevState], material: DemParams, point: PointParams,
                  workers: int = 1, address: str | None = None, cluster: dict | None = None,
                  shard_class=RevShard) -> Executor:
    """The executor of ``kind``; ``shard_class`` (default :class:`RevShard`) is what each
    shard is (tests put an analytic stand-in for the REV there)."""
    if kind == "serial" or (kind == "process" and workers <= 1):
        return LocalExecutor(states, material, point, threads=0, shard_class=shard_class)
    if kind == "threads":
        return LocalExecutor(states, material, point, threads=workers, shard_class=shard_class)
    if kind == "process":
        return ProcessExecutor(states, material, point, workers, shard_class=shard_class)
    if kind == "dask":
        return DaskExecutor(states, material, point, workers, address, cluster, shard_class)
    raise ValueError(f"unknown executor kind {kind!r}; expected one of {EXECUTOR_KINDS}")
