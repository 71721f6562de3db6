"""A Ctrl-C that lands while a REV is packed for numba raises KeyboardInterrupt, never SIGSEGV.

numba boxes the kernel state it returns (its arrays and the named tuple) by unpickling their
types in Python code and does not check that code for an error: a KeyboardInterrupt raised there
crashed the process (exit -11; before the fix this child crashed within a second, 6 runs of 6).
The child packs a REV over and over while a thread sends it SIGINT every 0.2-1.2 ms, and counts
the interrupts it catches.
"""

from __future__ import annotations

import os
import subprocess
import sys

CHILD = r"""
import os, signal, threading, time
import numpy as np
signal.signal(signal.SIGINT, signal.default_int_handler)
from femdem_cli.dem.state import DemParams, Packed, RevState
st = RevState.new(np.array([0.5, 0.5]), np.array([[0.25, 0.5], [0.74, 0.5]]), np.diag([2.0, 2.0]))
p = DemParams()
Packed(st, p)  # compiled or loaded before the signals start
done, go = threading.Event(), threading.Event()
rng = np.random.default_rng(0)

def pester():
    # not before the main thread is inside the try: on a loaded machine a signal once landed
    # during Thread.start, outside it
    go.wait()
    while not done.is_set():
        time.sleep(0.0002 + 0.001 * rng.random())
        os.kill(os.getpid(), signal.SIGINT)

threading.Thread(target=pester, daemon=True).start()
packs = caught = 0
end = time.monotonic() + 2.0
while True:
    try:
        go.set()
        while time.monotonic() < end:
            Packed(st, p)
            packs += 1
        done.set()
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a signal still in flight
        break
    except KeyboardInterrupt:
        caught += 1
print(packs, caught)
"""


def test_ctrl_c_while_packing_is_a_keyboard_interrupt():
    env = dict(os.environ, PYTHONFAULTHANDLER="1")
    r = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    packs, caught = map(int, r.stdout.split())
    # the signals did land (about 330 in 2 s), and packing went on between them
    assert caught > 100 and packs > 100
