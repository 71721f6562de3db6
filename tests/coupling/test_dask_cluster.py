"""The dask executor on a real cluster: a ``dask scheduler`` and ``dask worker`` processes started
on their own, the workers joining late (as a SLURM job's do): the executor waits for the workers
its config asks for and puts one shard on each; too few in time is one clear line; a worker
killed mid-run has its shard rebuilt elsewhere, bitwise."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from femdem_cli.coupling.executors import make_executor
from femdem_cli.errors import InputError
from femdem_cli.io.revs_file import load_revs

from .stand_ins import DiesOnce
from .test_executors import FAST, LABELS, exercise

ROOT = Path(__file__).resolve().parents[2]
DASK = [sys.executable, "-m", "dask"]   # `dask scheduler`, `dask worker` of this Python


def _start(args: list[str], log: Path) -> subprocess.Popen:
    # tests/ too: the test doubles' module is ``coupling.stand_ins`` to pytest's import
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests")]),
               NUMBA_NUM_THREADS="1",
               DASK_LOGGING__DISTRIBUTED="warning")
    return subprocess.Popen(args, cwd=ROOT, env=env, stdout=log.open("w"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)


@pytest.fixture
def scheduler(tmp_path):
    """A scheduler process of its own; yields (address, start_worker(name) -> Popen)."""
    file = tmp_path / "scheduler.json"
    procs = [_start(DASK + ["scheduler", "--host", "127.0.0.1",
                                "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                    tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() or not file.read_text().strip():
            assert procs[0].poll() is None and time.monotonic() < deadline, \
                (tmp_path / "scheduler.log").read_text()
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]

        def start_worker(name: str) -> subprocess.Popen:
            p = _start(DASK + ["worker", address, "--nthreads", "1",
                                   "--nworkers", "1", "--name", name, "--no-dashboard"],
                       tmp_path / f"{name}.log")
            procs.append(p)
            return p

        yield address, start_worker
    finally:
        _stop(procs[::-1])


@pytest.fixture(scope="module")
def revs(selected):
    loaded = load_revs(selected, LABELS)
    return [st for _, st, _, _ in loaded], loaded[0][2]


def _serial(states, mat, calls, *args):
    """``calls(executor, n, *args)`` on the serial executor: the answers every backend owes."""
    ex = make_executor("serial", states, mat, FAST)
    try:
        return calls(ex, len(states), *args)
    finally:
        ex.close()


def _same_answers(ref, got) -> None:
    for a, b in zip(ref, got, strict=True):
        for k in a:
            assert np.array_equal(a[k], b[k]), k


def test_workers_that_join_late_each_get_a_shard_and_the_bits_do_not_change(revs, scheduler):
    from threading import Timer

    states, mat = revs
    ref = _serial(states, mat, exercise)
    address, start_worker = scheduler
    start_worker("w0")
    late = Timer(4.0, start_worker, args=("w1",))     # joins while the executor waits
    late.start()
    t0 = time.monotonic()
    try:
        ex = make_executor("dask", states, mat, FAST, 2, address=address)
    finally:
        late.join()
    waited = time.monotonic() - t0
    try:
        # the first worker alone would have taken both shards (what the executor did before)
        assert waited > 3.0
        assert len(ex.placement) == 2 and len(set(ex.placement)) == 2, ex.placement
        got = exercise(ex, len(states))
    finally:
        ex.close()
    _same_answers(ref, got)


def test_too_few_workers_in_time_is_one_line_saying_how_many(revs, scheduler, monkeypatch):
    states, mat = revs
    address, start_worker = scheduler
    start_worker("only")
    from dask.distributed import Client

    with Client(address) as c:   # joined before the 3 s start (a loaded machine took longer)
        c.wait_for_workers(1, timeout=120)
    monkeypatch.setenv("FEMDEM_DASK_WAIT", "3")
    with pytest.raises(InputError) as e:
        make_executor("dask", states, mat, FAST, 2, address=address)
    msg = str(e.value)
    assert "\n" not in msg and "1 of the 2 workers" in msg and address in msg
    assert "FEMDEM_DASK_WAIT" in msg and "within 3 s" in msg
    with Client(address) as c:   # nothing of ours left on the worker
        assert list(c.run(lambda dask_worker: len(dask_worker.state.actors)).values()) == [0]


def test_the_wait_is_a_positive_number_of_seconds(monkeypatch):
    from femdem_cli.parallel.dask_client import DASK_WAIT_S, dask_wait_s

    monkeypatch.delenv("FEMDEM_DASK_WAIT", raising=False)
    assert dask_wait_s() == DASK_WAIT_S
    monkeypatch.setenv("FEMDEM_DASK_WAIT", "12.5")
    assert dask_wait_s() == 12.5
    for bad in ("0", "-3", "soon", "inf"):
        monkeypatch.setenv("FEMDEM_DASK_WAIT", bad)
        with pytest.raises(InputError, match="FEMDEM_DASK_WAIT"):
            dask_wait_s()


def _exercise_with_a_kill(ex, n, kill):
    """exercise()'s calls, with ``kill()`` between the first commit and the next evaluation,
    and states() (the checkpoint's call) before it, so the rebuilt shard starts from the
    driver's committed states and replays the evaluation since."""
    rng = np.random.default_rng(3)
    h = 1e-3 * rng.standard_normal((n, 2, 2))
    h = 0.5 * (h + np.swapaxes(h, 1, 2))
    out = [ex.evaluate(0.5 * h), ex.evaluate(h)]
    ex.commit()
    kill()
    out.append(ex.evaluate(h))
    out.append(ex.perturb(np.stack([0.1 * h, -0.1 * h], axis=1)))
    out.append({"op": ex.operator("committed", True), "op_t": ex.operator("trial", False)})
    out.append({"s": np.concatenate([st.s for st in ex.states()])})
    return out


def _killed_run(revs, scheduler, calls, before_kill=None):
    """``calls(executor, n, kill)`` on serial and on a dask executor of two shards over three
    workers, where ``kill()`` SIGKILLs shard 1's worker (after ``before_kill(executor)``).
    Returns (serial answers, dask answers, the dask executor, worker names, the victim)."""
    states, mat = revs
    ref = _serial(states, mat, calls, None)
    address, start_worker = scheduler
    procs = {f"w{i}": start_worker(f"w{i}") for i in range(3)}
    ex = make_executor("dask", states, mat, FAST, 2, address=address)
    try:
        from dask.distributed import Client

        with Client(address) as c:
            names = {a: w["name"] for a, w in c.scheduler_info(n_workers=-1)["workers"].items()}
        victim = names[ex.placement[1]]

        def kill():
            if before_kill is not None:
                before_kill(ex)
            os.killpg(procs[victim].pid, signal.SIGKILL)
            procs[victim].wait(timeout=20)

        got = calls(ex, len(states), kill)
    finally:
        ex.close()
    _same_answers(ref, got)
    return ex, names, victim


@pytest.mark.parametrize("checkpoint", [False, True])
def test_a_worker_killed_mid_run_loses_nothing(revs, scheduler, checkpoint):
    """Three workers, two shards: the worker of shard 1 is SIGKILLed after a commit; its
    shard is rebuilt on a survivor (from the initial states and the calls since, or from the
    committed states of a states() call) and every answer is bitwise the serial one."""
    calls = lambda ex, n, kill: (exercise(ex, n) if kill is None
                                 else _exercise_with_a_kill(ex, n, kill))
    ex, names, victim = _killed_run(revs, scheduler, calls,
                                    (lambda e: e.states()) if checkpoint else None)
    assert ex.recoveries == 1
    # on the spare worker (the one with the fewest shards), not doubled up on shard 0's
    assert names.get(ex.placement[1]) not in (None, victim, names[ex.placement[0]])


def _advances(ex, n, kill=None):
    """Explicit-scheme calls: REVs advanced in place (no trial, no commit), a kill between two
    of them; the stresses of every call and the final states."""
    rng = np.random.default_rng(5)
    out = []
    for k in range(6):
        h = 2e-4 * rng.standard_normal((n, 2, 2))
        h = 0.5 * (h + np.swapaxes(h, 1, 2))
        if k == 3 and kill is not None:
            kill()
        r = ex.advance(h, rebuild=k in (0, 4), measure=k == 5)
        out.append({"stress": r["stress"], "steps": r["steps"]})
    out.append({"s": np.concatenate([st.s for st in ex.states()])})
    return out


def test_a_worker_killed_between_explicit_advances_loses_nothing(revs, scheduler):
    """The explicit scheme's in-place advances are replayed on the rebuilt shard: the same
    bits as serial."""
    ex, _, _ = _killed_run(revs, scheduler, _advances)
    assert ex.recoveries == 1


def test_a_shard_sent_to_a_worker_that_died_too_goes_to_a_survivor(revs, scheduler):
    """Shard 1's worker and the spare die; the scheduler still lists the spare when shard 1
    is rebuilt, so it is sent there: the executor sees the spare leave and sends it to the
    survivor (it waited for ever on the dead spare: a run hung, both its workers killed);
    every answer is the serial one."""
    from concurrent.futures import ThreadPoolExecutor

    from dask.distributed import Client

    states, mat = revs
    ref = _serial(states, mat, _advances)
    address, start_worker = scheduler
    procs = {f"w{i}": start_worker(f"w{i}") for i in range(3)}
    ex = make_executor("dask", states, mat, FAST, 2, address=address)
    pool = ThreadPoolExecutor(1)
    try:
        with Client(address) as c:
            names = {a: w["name"] for a, w in c.scheduler_info(n_workers=-1)["workers"].items()}
        spare = next(a for a in names if a not in ex.placement)
        survivor, victim = ex.placement[0], names[ex.placement[1]]
        real_alive, real_submit, sent = ex._alive, ex._submit, []
        # the scheduler's late news: the spare listed until a shard has been sent to it
        ex._alive = lambda: real_alive() | ({spare} if not sent else set())
        ex._submit = lambda k, w: (sent.append(w), real_submit(k, w))[1]

        def kill():
            for name in (names[spare], victim):
                os.killpg(procs[name].pid, signal.SIGKILL)
                procs[name].wait(timeout=20)
            with Client(address) as c:   # the spare gone from the scheduler's list
                deadline = time.monotonic() + 30
                while spare in c.scheduler_info(n_workers=-1)["workers"]:
                    assert time.monotonic() < deadline
                    time.sleep(0.1)

        got = pool.submit(_advances, ex, len(states), kill).result(timeout=180)  # no hang
    finally:
        pool.shutdown(wait=False)
        ex.close()
    assert sent == [spare, survivor] and ex.placement == [survivor, survivor]
    assert ex.recoveries == 1
    _same_answers(ref, got)


def test_a_worker_that_dies_while_its_shard_is_made_is_replaced(revs, scheduler, tmp_path,
                                                                monkeypatch):
    """A worker lost while the executor starts (its shard not yet standing): the shard goes to
    a survivor and the answers are the serial ones (the start waited on it for ever)."""
    from concurrent.futures import ThreadPoolExecutor

    from femdem_cli.coupling.executors import DaskExecutor

    states, mat = revs
    ref = _serial(states, mat, exercise)
    monkeypatch.setenv("FEMDEM_TEST_DIE_ONCE", str(tmp_path / "died"))
    address, start_worker = scheduler
    for i in range(3):
        start_worker(f"w{i}")
    pool = ThreadPoolExecutor(1)
    try:
        ex = pool.submit(DaskExecutor, states, mat, FAST, 2, address,
                         shard_class=DiesOnce).result(timeout=120)   # no hang
    finally:
        pool.shutdown(wait=False)
    try:
        assert (tmp_path / "died").exists() and ex.recoveries == 1
        got = exercise(ex, len(states))
    finally:
        ex.close()
    _same_answers(ref, got)
