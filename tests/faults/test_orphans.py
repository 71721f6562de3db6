"""Worker processes die with their parent, a SIGKILLed parent included, for every executor."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from tests.faults.helpers import ROOT, alive, children, env, wait_until

# A parent that starts a pool of sleeping workers, says how many it has, and waits to be killed.
PARENT = textwrap.dedent("""
    import sys, time
    from femdem_cli.parallel.pmap import pmap
    print("ready", flush=True)
    pmap(time.sleep, [600] * 4, sys.argv[1], 2)  # time.sleep: picklable, and never ends
""")


@pytest.mark.parametrize("kind", ["process", "dask"])
def test_workers_die_when_the_parent_is_sigkilled(kind):
    p = subprocess.Popen([sys.executable, "-c", PARENT, kind], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                         env=env(), cwd=ROOT, start_new_session=True)
    kids: list[int] = []
    try:
        assert p.stdout.readline().strip() == "ready"
        # the workers exist (two pool workers; dask also has nannies)
        assert wait_until(lambda: len(children(p.pid)) >= 2, 60), children(p.pid)
        wait_until(lambda: False, 2 if kind == "process" else 4)  # let the pool settle
        kids = children(p.pid)
        assert p.poll() is None, p.stderr  # the pool is up and busy, not broken
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        assert wait_until(lambda: not any(alive(k) for k in kids), 15), \
            [k for k in kids if alive(k)]
    finally:
        if p.poll() is None:
            p.kill()
        for k in kids:  # a failed test leaves no sleeping orphans behind
            try:
                os.kill(k, signal.SIGKILL)
            except OSError:
                pass


AFTER = textwrap.dedent("""
    import os, sys
    from femdem_cli.parallel.pmap import pmap
    from tests.faults.helpers import children, alive, numba_threads, wait_until
    def workers():  # multiprocessing's resource tracker lives as long as we do, by design
        return [c for c in children(os.getpid()) if alive(c)
                and b"resource_tracker" not in open(f"/proc/{c}/cmdline", "rb").read()]
    threads = pmap(numba_threads, range(4), sys.argv[1], 2)
    # the pool and the cluster are gone once pmap returns (Client.close alone leaves them)
    gone = wait_until(lambda: not workers(), 20)
    print(sorted(set(threads)), gone, flush=True)
""")


@pytest.mark.parametrize("kind", ["process", "dask"])
def test_workers_use_one_numba_thread_and_end_with_the_map(kind):
    r = subprocess.run([sys.executable, "-c", AFTER, kind], capture_output=True, text=True,
                       env=env(), cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[-2] == "[1] True", r.stdout
