"""Executors: bitwise the same answer for every backend and worker count, no worker left alive
after close, residency, and the SLURM job script a config would submit."""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.coupling.executors import deal, make_executor, slurm_job_script
from femdem_cli.dem.rev import PointParams
from femdem_cli.io.revs_file import load_revs

from .stand_ins import descendants

FAST = PointParams(IN=1e-3, LE=1, min_iterations=300, max_iterations=20000)
LABELS = ["PF-A", "PF-B", "CN-A", "CN-B", "RS-A"]


def test_points_are_dealt_to_the_shards():
    for n, parts in ((5, 2), (8, 3), (2, 5), (200, 16)):
        d = deal(n, parts)
        assert sorted(np.concatenate(d).tolist()) == list(range(n))     # each point once
        assert len(d) == min(n, parts) and all(len(p) > 0 for p in d)
        assert all((p % len(d) == k).all() for k, p in enumerate(d))   # point i to i mod k
    # a band in one contiguous half of the points costs each of two shards half of it
    cost = np.r_[np.ones(100), 6 * np.ones(100)]
    assert [cost[p].sum() for p in deal(200, 2)] == [350.0, 350.0]


@pytest.fixture(scope="module")
def revs(selected):
    loaded = load_revs(selected, LABELS)
    return [st for _, st, _, _ in loaded], loaded[0][2]


def exercise(ex, n):
    """A step's worth of calls: evaluate twice, commit, evaluate, perturb, operators, states."""
    rng = np.random.default_rng(3)
    h = 1e-3 * rng.standard_normal((n, 2, 2))
    h = 0.5 * (h + np.swapaxes(h, 1, 2))
    out = [ex.evaluate(0.5 * h), ex.evaluate(h)]
    ex.commit()
    out.append(ex.evaluate(h))
    out.append(ex.perturb(np.stack([0.1 * h, -0.1 * h], axis=1)))
    out.append({"op": ex.operator("committed", True), "op_t": ex.operator("trial", False)})
    out.append({"s": np.concatenate([st.s for st in ex.states()])})
    return out


def test_every_backend_gives_the_same_bits(revs):
    states, mat = revs
    n = len(states)
    runs = {}
    before = set(descendants())
    for kind, workers in (("serial", 1), ("threads", 2), ("process", 2), ("process", 3),
                          ("dask", 2)):
        ex = make_executor(kind, states, mat, FAST, workers)
        try:
            runs[(kind, workers)] = exercise(ex, n)
        finally:
            ex.close()
        left = set(descendants()) - before
        assert not left, f"{kind}: {len(left)} worker processes alive after close"
    ref = runs[("serial", 1)]
    for key, got in runs.items():
        for a, b in zip(ref, got):
            for k in a:
                assert np.array_equal(a[k], b[k]), (key, k)


def test_non_resident_workers_give_the_same_bits(revs):
    from femdem_cli.experiments.bench_coupled import ShippingExecutor

    states, mat = revs
    a = make_executor("process", states, mat, FAST, 2)
    b = ShippingExecutor(states, mat, FAST, 2)   # the bench's stateless variant
    try:
        ra, rb = exercise(a, len(states)), exercise(b, len(states))
    finally:
        a.close()
        b.close()
    for x, y in zip(ra, rb):
        for k in x:
            assert np.array_equal(x[k], y[k]), k


def test_a_worker_exception_is_raised_in_the_driver(revs):
    from femdem_cli.coupling.executors import WorkerError

    states, mat = revs
    ex = make_executor("process", states, mat, FAST, 2)
    try:
        with pytest.raises(WorkerError, match="Traceback"):
            ex.evaluate(np.full((len(states), 2, 2), "x"))  # not numbers: fails in the shard
    finally:
        ex.close()
    assert not descendants()


def test_slurm_job_script_from_the_executor_block():
    script = slurm_job_script({"kind": "slurm", "cores": 4, "memory": "8GB", "queue": "compute",
                               "walltime": "02:00:00", "account": "geomech"})
    assert "#SBATCH -p compute" in script
    assert "#SBATCH -t 02:00:00" in script
    assert "#SBATCH -A geomech" in script
    assert "--nthreads" in script or "--nworkers" in script


def test_dask_scheduler_address_is_used_and_left_running(revs):
    """executor.address: the run uses an existing scheduler and leaves its cluster alone."""
    from dask.distributed import Client, LocalCluster

    states, mat = revs
    ref_ex = make_executor("serial", states, mat, FAST)
    try:
        ref = exercise(ref_ex, len(states))
    finally:
        ref_ex.close()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
        ex = make_executor("dask", states, mat, FAST, 2, address=cluster.scheduler_address)
        try:
            got = exercise(ex, len(states))
        finally:
            ex.close()
        with Client(cluster.scheduler_address) as c:
            assert len(c.scheduler_info()["workers"]) == 2      # still there after our close
    for a, b in zip(ref, got):
        for k in a:
            assert np.array_equal(a[k], b[k]), k
