"""Signals: SIGTERM stops a run like Ctrl-C, the first signal alone stops it, no signal cuts a
write in half, and a compiled loop stops at once.

:func:`install` makes SIGTERM (what ``kill``, SLURM and CI send) raise :class:`Terminated`, a
KeyboardInterrupt, so runners record what finished and say ``interrupted`` for both. Only the
first SIGINT or SIGTERM raises: the ones after it (a storm of Ctrl-C, a SIGTERM after a
Ctrl-C) are absorbed while the process stops, so none can land in the clean-up that records
what finished (a second KeyboardInterrupt there left the file ``running``, a ``.tmp`` behind
and a traceback). The CLI installs this before its own imports (``cli.py``), so a signal in
the start-up second is one line too, and :func:`absorb` once the command has ended, so one
during the exit is no traceback. A process that never called :func:`install` (a library
user, a test) keeps Python's behaviour: every SIGINT raises.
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

from femdem_cli.errors import Terminated

_STOP = (signal.SIGINT, signal.SIGTERM)
_watcher: list = []  # the socket pair of the running watcher (once per process)
_flag: list = []     # the STOP array, made on first use (numpy is not imported before)
# the first SIGINT/SIGTERM the watcher saw, kept until STOP exists; the lock makes "no STOP
# yet, keep it here" and "make STOP from it" exclusive (the watcher never imports numpy: in
# the start-up second the main thread may be half-way through importing it, and the
# watcher's import got the half-made module: "module 'numpy' has no attribute 'zeros'")
_seen = [0]
_seen_lock = threading.Lock()
# [installed, the signal stopping this process (0: none), raising (False: absorb all),
#  a command has ended since the last install (so the next install starts a new record)]
_state = [False, 0, True, True]


def __getattr__(name: str):
    # STOP: the signal number of the first SIGINT/SIGTERM since install(), else 0; read by
    # every DEM step. Made here on first use: the CLI installs its handlers before numpy loads.
    if name == "STOP":
        return _stop_flag()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _stop_flag():
    if not _flag:
        import numpy as np

        with _seen_lock:
            if not _flag:
                _flag.append(np.full(1, _seen[0], np.int64))
    return _flag[0]


def _raise(signum: int) -> None:
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _on_stop(signum, frame):
    """The first SIGINT/SIGTERM raises in the main thread; the rest are absorbed."""
    if _state[1]:
        return
    _state[1] = signum
    if _state[2]:
        _raise(signum)


def install() -> None:
    """SIGINT raises KeyboardInterrupt and SIGTERM Terminated in the main thread, the first of
    them only, and both stop the compiled loops (a no-op outside the main thread).

    A signal recorded since the last install, with no command ended in between (the CLI
    installs at import and again when its command starts), is kept and raised now: its
    exception may have been lost where Python cannot raise (a weakref callback in the
    start-up second: printed to ``sys.unraisablehook`` and dropped), and resetting the record
    would let the run go on and end with exit 0."""
    if threading.current_thread() is not threading.main_thread():
        return
    pending = 0 if _state[3] else _state[1]
    _state[:] = [True, pending, True, False]
    for s in _STOP:
        if signal.getsignal(s) is not signal.SIG_IGN:  # a pool worker leaves SIGINT
            signal.signal(s, _on_stop)
    if not pending:
        with _seen_lock:
            _seen[0] = 0
            if _flag:
                _flag[0][0] = 0
    _watch()
    if pending:
        _raise(pending)


def ended() -> None:
    """The command has ended: the next :func:`install` starts a new record (an in-process
    caller, a test, runs several commands)."""
    _state[3] = True


def absorb() -> None:
    """From now on every SIGINT/SIGTERM is only recorded (:func:`stopped_by`): the command has
    ended and the process is on its way out."""
    _state[2] = False


def leave() -> None:
    """The process is leaving: SIGINT/SIGTERM are ignored from now on. (Python's finalization
    resets the handlers it installed to the default action, which kills: a signal in the last
    milliseconds would turn an exit 130 into death by the signal. It leaves ignored ones.)"""
    if threading.current_thread() is threading.main_thread():
        for s in _STOP:
            signal.signal(s, signal.SIG_IGN)
    # CPython records a KeyboardInterrupt that ended any code run from a string (dataclasses,
    # namedtuple: a signal in an import) and, under ``python -m``, exits by SIGINT whatever
    # the exit code (Py_RunMain's unhandled_keyboard_interrupt); a string run resets it
    exec("None", {})


def stopped_by() -> int:
    """The signal that stopped this process since :func:`install` (0: none)."""
    return _state[1]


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
                if signum not in _STOP:
                    continue
                with _seen_lock:
                    if not _seen[0]:
                        _seen[0] = signum
                    if _flag and _flag[0][0] == 0:
                        _flag[0][0] = signum

    threading.Thread(target=run, daemon=True, name="femdem-signal-watch").start()


def raise_stopped() -> None:
    """Raise what the signal that set :data:`STOP` raises in the main thread (a compiled loop
    returned ``engine.STOPPED``; its REV is half-way and must not be recorded)."""
    _raise(signal.SIGTERM if _stop_flag()[0] == signal.SIGTERM else signal.SIGINT)


def check() -> None:
    """Raise the stop in a loop that goes on after its signal: the first SIGINT/SIGTERM's
    exception can be lost where Python cannot raise (a ``__del__`` or weakref callback that
    the handler ran inside: printed to ``sys.unraisablehook`` and dropped), and the signals
    after it are absorbed, so a run of a continuum law (no DEM kernel to see :data:`STOP`)
    went on to its end. A loop calls this once an iteration; the DEM kernels' ``STOPPED``
    is the same check. Nothing before :func:`install` (the watcher sets the flag)."""
    if _stop_flag()[0]:
        raise_stopped()


@contextlib.contextmanager
def deferred():
    """Hold SIGINT/SIGTERM until the block is done, then act on the last one received (after
    :func:`install`: on the first, unless a signal already stops the process).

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
        if _state[0]:
            _on_stop(got[0], None)
        else:
            _raise(got[-1])
