"""No exit 3 on bad input or a failed cluster, and no silent wait (issue 29, items 3 and 4).

Before: a malformed ``executor.address`` (``lol://x``, ``tcp://[::1``, ``inproc://x``,
``ucx://...``) was exit 3 or silently ignored; an address where something listens that is not
a dask scheduler hung for more than 300 s with no output; ``cluster: {kind: slurm}`` without
sbatch waited 300 s and printed 79 lines of tracebacks; a scheduler killed mid-run ended in
exit 3 (``KeyError: 'workers'``) or 1 by a race; losing every worker was 300 s of silence,
then exit 2; ``generate-revs --set n_particles=2000000000`` was killed by the kernel (137).

Every server these tests start listens on 127.0.0.1 only, and every wait is bounded.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import pytest

from tests.faults.conftest import GEN, SMOKE, sets
from tests.faults.helpers import ROOT, femdem, one_line, read_until, run

DASK = [sys.executable, "-m", "dask"]
GEN_DASK = ["generate-revs", SMOKE / "revs.yaml", *sets(GEN)]


def dask_set(address: str, workers: int = 2) -> list[str]:
    return sets(["executor.kind=dask", f"executor.address={address}",
                 f"executor.workers={workers}"])


# ---- item 3: a malformed address is a config error ------------------------------------------

@pytest.mark.parametrize("address,why", [
    ("lol://x", "the scheme 'lol' is not one of tcp://, tls://, ucx://"),
    ("tcp://[::1", "is not a scheduler address (Invalid IPv6 URL)"),
    ("inproc://x", "inproc:// is a scheduler inside one process"),
    ("tcp://127.0.0.1", "is not host:port"),
    ("tcp://10.0.0.1:99999", "Port out of range"),
    ("tcp://10.0.0.1:8786/path", "is not host:port"),
])
@pytest.mark.parametrize("command", ["generate-revs", "fem-biaxial"])
def test_a_malformed_address_is_exit_2_naming_the_key(cli, tmp_path, command, address, why):
    config = SMOKE / ("revs.yaml" if command == "generate-revs" else "fe_elastic.yaml")
    r = cli(command, config, "--out", tmp_path / "r.h5", *dask_set(address))
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert line.startswith(f"error: --set executor.address={address!r}: executor.address:")
    assert why in line
    assert not list(tmp_path.iterdir())


def test_ucx_without_its_transport_is_exit_2_naming_the_key(cli, tmp_path):
    import importlib.util

    if importlib.util.find_spec("ucp") is not None:
        pytest.skip("ucx-py is installed here: ucx:// is a transport this machine has")
    r = cli(*GEN_DASK, "--out", tmp_path / "r.h5", *dask_set("ucx://127.0.0.1:13337"))
    assert r.exit_code == 2
    assert "executor.address: 'ucx://127.0.0.1:13337' needs dask's UCX transport" in \
        one_line(r.output)


# ---- item 4: what listens must be a scheduler; slurm needs sbatch ---------------------------

class Listener:
    """A TCP server on 127.0.0.1 that is not a dask scheduler: ``silent`` accepts and says
    nothing, ``http`` answers as a web server does, ``close`` hangs up at once."""

    def __init__(self, mode: str):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.mode, self.open = mode, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.open.append(c)
            if self.mode == "http":
                c.settimeout(10)
                try:
                    c.recv(100)
                    c.sendall(b"HTTP/1.0 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                except OSError:
                    pass
                c.close()
            elif self.mode == "close":
                c.close()

    def close(self):
        self.sock.close()
        for c in self.open:
            c.close()


@pytest.mark.parametrize("mode", ["silent", "http", "close"])
def test_an_address_that_is_not_a_scheduler_fails_at_once(tmp_path, mode):
    server = Listener(mode)
    try:
        t0 = time.monotonic()
        r = run(*GEN_DASK, "--out", tmp_path / "r.h5",
                *dask_set(f"tcp://127.0.0.1:{server.port}"), timeout=60)
        took = time.monotonic() - t0
    finally:
        server.close()
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert line.startswith(f"error: executor.address: what listens at tcp://127.0.0.1:"
                           f"{server.port} is not a dask scheduler")
    assert took < 30   # dask's handshake within 5 s, and the start-up
    assert not (tmp_path / "r.h5").exists()


def test_slurm_without_sbatch_fails_at_once_naming_it(tmp_path):
    pytest.importorskip("dask_jobqueue")
    bin_dir = tmp_path / "bin"   # a PATH with nothing on it
    bin_dir.mkdir()
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "femdem_cli.cli", *map(str, GEN_DASK),
                        "--out", str(tmp_path / "r.h5"), "--set", "executor.kind=dask",
                        "--set", "executor.cluster={kind: slurm, cores: 1, memory: 1GB}"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120,
                       env={**os.environ, "PATH": str(bin_dir),
                            "PYTHONPATH": str(ROOT)})
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert line.startswith("error: executor.cluster.kind: slurm submits its workers with "
                           "sbatch, which is not on PATH")
    assert time.monotonic() - t0 < 30


# ---- items 3 and 4: a cluster that fails under a run ----------------------------------------

@pytest.fixture
def cluster(tmp_path):
    """A scheduler on 127.0.0.1 and two workers, each a process group of its own; yields
    (address, scheduler, workers)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1",
               DASK_LOGGING__DISTRIBUTED="error")
    file = tmp_path / "scheduler.json"

    def start(args, log):
        return subprocess.Popen(args, cwd=ROOT, env=env, stdout=(tmp_path / log).open("w"),
                                stderr=subprocess.STDOUT, start_new_session=True)

    procs = [start(DASK + ["scheduler", "--host", "127.0.0.1", "--port", "0",
                           "--no-dashboard", "--scheduler-file", str(file)], "scheduler.log")]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() or not file.read_text().strip():
            assert procs[0].poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        workers = [start(DASK + ["worker", address, "--nthreads", "1", "--nworkers", "1",
                                 "--no-dashboard", "--host", "127.0.0.1"], f"w{k}.log")
                   for k in range(2)]
        procs += workers
        yield address, procs[0], workers
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


def _fem(revs) -> list:
    # about 8 steps (the shipped 0.4 %: 4), before the smoke REVs' peak
    return ["fem-biaxial", SMOKE / "fem_homogeneous.yaml", "--revs", revs,
            *sets(["loading.max_axial_strain=0.006"])]


def attrs(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        return dict(f.attrs)


def _case(command, smoke_files):
    """(arguments, the progress text after which to strike)."""
    if command == "generate-revs":
        return GEN_DASK, "1/6 ("
    return _fem(smoke_files[1]), "step 2 "


def _said(err: str) -> list[str]:
    """stderr without the progress lines."""
    return [ln for ln in err.splitlines()
            if ln.strip() and not ln.startswith(("fem-biaxial", "generate-revs"))]


@pytest.mark.parametrize("command", ["generate-revs", "fem-biaxial"])
def test_a_scheduler_killed_mid_run_is_exit_1_and_resumable(tmp_path, smoke_files, cluster,
                                                             command):
    address, scheduler, _ = cluster
    args, marker = _case(command, smoke_files)
    out = tmp_path / "r.h5"
    p = femdem(*args, "--out", out, *dask_set(address))
    read_until(p, marker, 1, timeout=300)
    os.killpg(scheduler.pid, signal.SIGKILL)
    t0 = time.monotonic()
    _, err = p.communicate(timeout=120)
    assert p.returncode == 1, err
    assert time.monotonic() - t0 < 20    # not the client's 30 s of reconnection
    lines = _said(err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"run failed: dask: the scheduler at {address} stopped answering")
    a = attrs(out)
    assert a["status"] == "error" and "stopped answering" in a["status_cause"]
    r = run(*args, "--out", out, "--resume", "-q", timeout=600)   # on the config's executor
    assert r.returncode == 0, r.stderr
    assert attrs(out)["status"] == "completed"


@pytest.mark.parametrize("command", ["generate-revs", "fem-biaxial"])
def test_losing_every_worker_says_what_it_waits_for_then_exit_1(tmp_path, smoke_files, cluster,
                                                                 command, monkeypatch):
    address, _, workers = cluster
    args, marker = _case(command, smoke_files)
    out = tmp_path / "r.h5"
    monkeypatch.setenv("FEMDEM_DASK_WAIT", "4")
    p = femdem(*args, "--out", out, *dask_set(address))
    read_until(p, marker, 1, timeout=300)
    for w in workers:
        os.killpg(w.pid, signal.SIGKILL)
    t0 = time.monotonic()
    _, err = p.communicate(timeout=120)
    assert p.returncode == 1, err
    assert time.monotonic() - t0 < 30
    said = _said(err)
    assert len(said) == 2, err   # what it waits for, then why it stopped
    assert said[0].startswith(f"dask: every worker of {address} left; waiting for one to "
                              "join: 4 s left"), err
    assert said[-1].startswith(f"run failed: dask: every worker of {address} left and 0 of "
                               "the 1 needed joined within 4 s"), err
    assert "Traceback" not in err
    a = attrs(out)
    assert a["status"] == "error" and "every worker" in a["status_cause"]


def test_a_result_lost_with_its_workers_before_it_is_fetched_is_not_waited_for(cluster,
                                                                              monkeypatch):
    """A task finishes, then every worker dies before its result is fetched: the scheduler
    would compute it again on a worker that never comes, and a bare ``result()`` waited for
    ever (1 CI run in 3). The race made certain: the kill falls between the two."""
    import operator

    from dask.distributed import Client, wait

    from femdem_cli.parallel.dask_client import ClusterLost, _quiet_all_exit, quiet_logs
    from femdem_cli.parallel.pmap import _as_completed

    address, _, workers = cluster
    monkeypatch.setenv("FEMDEM_DASK_WAIT", "2")
    quiet_logs()
    client = _quiet_all_exit(Client(address))
    try:
        client.wait_for_workers(2, timeout=60)
        fut = client.submit(operator.add, 1, 2, pure=False)
        wait([fut], timeout=60)
        assert fut.status == "finished"
        for w in workers:
            os.killpg(w.pid, signal.SIGKILL)
        got: list = []

        def fetch():
            try:
                got.append(list(_as_completed(client, {fut: 0})))
            except ClusterLost as exc:
                got.append(exc)

        t = threading.Thread(target=fetch, daemon=True)
        t.start()
        t.join(timeout=60)
        assert not t.is_alive(), "still waiting for a result whose workers are gone"
        # the result may have reached us before the kill took effect: then it is the right one
        assert isinstance(got[0], ClusterLost) or got[0] == [(fut, 3)], got
    finally:
        client.close(timeout=10)


def test_a_watched_wait_tells_the_tasks_own_timeout_from_its_own():
    """watched_result: a result that arrives just as a wait runs out is waited for again (it
    was read as the task's TimeoutError, and a shard rebuilt for nothing: a CI failure,
    recoveries 2 for 1); a TimeoutError the task itself raised comes back at once and is
    raised, not polled for ever."""
    from femdem_cli.parallel.dask_client import watched_result

    class Late:              # done the moment its first wait times out
        calls = 0

        def done(self):
            return self.calls > 0

        def result(self, timeout):
            self.calls += 1
            if self.calls == 1:
                time.sleep(timeout)
                raise TimeoutError
            return 42

    class Own:               # the task raised TimeoutError itself
        def done(self):
            return True

        def result(self, timeout):
            raise TimeoutError("the task's own")

    checks: list = []
    assert watched_result(Late(), lambda: checks.append(1), 0.2) == 42 and checks == [1]
    with pytest.raises(TimeoutError, match="the task's own"):
        watched_result(Own(), lambda: checks.append(2), 0.2)
    assert checks == [1]


# ---- item 4: memory by the input, for every command that allocates by it --------------------

@pytest.mark.parametrize("case", ["generate-revs", "dem-biaxial-samples", "dem-biaxial-revs",
                                  "select"])
def test_a_run_beyond_the_memory_estimate_is_refused_with_it(cli, tmp_path, smoke_files, case):
    revs, selected = smoke_files
    out = tmp_path / "r.h5"
    args, driver = {
        "generate-revs": (["generate-revs", SMOKE / "revs.yaml", "--set",
                           "n_particles=2000000000"],
                          "n_particles=2000000000: 1 REV(s) of 2000000000 grains at a time"),
        "dem-biaxial-samples": (["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", selected,
                                 "--set", "sample_every=1e-300"],
                                "sample_every=1e-300: 1e+298 samples per test"),
        "dem-biaxial-revs": (["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", selected,
                              "--max-memory", "150M", "--set", "executor.kind=process",
                              "--set", "executor.workers=2"],
                             "executor.kind=process, executor.workers=2: the interpreter, its "
                             "DEM kernels and 2 worker process(es)"),
        "select": (["select", revs, "--max-memory", "1M"], f"{revs}: its REVs and summary"),
    }[case]
    r = cli(*args, "--out", out)
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert line.startswith(f"error: {driver}") and "by the memory estimate, more than" in line
    assert not out.exists()


def test_the_memory_estimates_let_the_shipped_smoke_runs_through(cli, tmp_path, smoke_files):
    """The same commands at their smoke sizes run under the default limit."""
    from femdem_cli.config import limits
    from femdem_cli.config.base import load_config
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.config.revs import GenerateConfig

    gen = load_config(SMOKE / "revs.yaml", GenerateConfig)
    bx = load_config(SMOKE / "dem_biaxial.yaml", DemBiaxialConfig)
    assert sum(limits.generate_memory_terms(gen).values()) < 300 * 2**20
    grains = limits.file_grains(smoke_files[1], bx.labels)
    assert grains == 40
    assert sum(limits.dem_biaxial_memory_terms(bx, grains).values()) < 300 * 2**20
    assert limits.select_memory_bytes(smoke_files[0]) < 200 * 2**20
