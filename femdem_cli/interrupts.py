"""Signals: SIGTERM stops a run like Ctrl-C, no signal cuts a write in half, and a compiled
loop stops at once.

:func:`install` makes SIGTERM (what ``kill``, SLURM and CI send) raise :class:`Terminated`, a
KeyboardInterrupt, so runners record what finished and say ``interrupted`` for both.
:func:`deferred` holds SIGINT and SIGTERM back while an item is being written to a result file
and delivers them after it, so an interrupted file never holds half an item.

Compiled loops: Python runs a signal handler only between bytecodes, so a numba time loop (up
to ``MAX_STEPS_PER_CALL`` steps, minutes) would hold a Ctrl-C until it ends. :func:`install`
therefore also starts a watcher thread woken by ``signal.set_wakeup_fd`` (CPython's C-level
handler writes the signal number to it at once, whatever the main thread is doing); it sets
:data:`STOP`, which every DEM step reads (``KernelState.stop``): the kernel returns
``engine.STOPPED`` within a step, the main thread's own handler then raises as usual, and a
kernel in a worker thread raises through :func:`raise_stopped`. The kernels release the GIL,
so the watcher runs while they do. Decision: a flag read by the unchanged loop rather than
loops cut into resumable chunks: the trajectory cannot depend on where a chunk ends (nothing
is carried across calls, no neighbour rebuild at a chunk edge), and it stops the prange
batches and worker threads too. A process pool's workers need no flag: the parent ends them.
"""

from __future__ import annotations

import contextlib
import signal
import socket
import threading

import numpy as np

from femdem_cli.errors import Terminated

_STOP = (signal.SIGINT, signal.SIGTERM)
# the signal number of the first SIGINT/SIGTERM since install(), else 0; read by every DEM step
STOP = np.zeros(1, np.int64)
_watcher: list = []  # the socket pair of the running watcher (once per process)


def _raise_terminated(signum, frame):
    raise Terminated()


def install() -> None:
    """SIGTERM raises Terminated in the main thread, and SIGINT/SIGTERM stop the compiled
    loops (a no-op outside the main thread)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)
        STOP[0] = 0
        _watch()


def _watch() -> None:
    if _watcher:
        return
    r, w = socket.socketpair()
    w.setblocking(False)  # set_wakeup_fd's requirement: the C handler must never block
    try:
        signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
    except ValueError:  # pragma: no cover - not the main thread of the main interpreter
        r.close()
        w.close()
        return
    _watcher.extend((r, w))

    def run() -> None:
        while True:
            try:
                data = r.recv(64)
            except OSError:  # pragma: no cover - closed at interpreter exit
                return
            if not data:
                return
            for signum in data:
                if signum in _STOP and STOP[0] == 0:
                    STOP[0] = signum

    threading.Thread(target=run, daemon=True, name="femdem-signal-watch").start()


def raise_stopped() -> None:
    """Raise what the signal that set :data:`STOP` raises in the main thread (a compiled loop
    returned ``engine.STOPPED``; its REV is half-way and must not be recorded)."""
    if STOP[0] == signal.SIGTERM:
        raise Terminated()
    raise KeyboardInterrupt()


@contextlib.contextmanager
def deferred():
    """Hold SIGINT/SIGTERM until the block is done, then act on the last one received.

    A signal this process ignores (a pool worker's SIGINT) stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    old = {s: h for s in _STOP if (h := signal.getsignal(s)) is not signal.SIG_IGN}
    for s in old:
        signal.signal(s, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if got:
        if got[-1] == signal.SIGTERM:
            raise Terminated()
        raise KeyboardInterrupt()
