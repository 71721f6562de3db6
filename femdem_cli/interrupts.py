"""Signals: SIGTERM stops a run like Ctrl-C, and no signal cuts a write in half.

:func:`install` makes SIGTERM (what ``kill``, SLURM and CI send) raise :class:`Terminated`, a
KeyboardInterrupt, so runners record what finished and say ``interrupted`` for both.
:func:`deferred` holds SIGINT and SIGTERM back while an item is being written to a result file
and delivers them after it, so an interrupted file never holds half an item.
"""

from __future__ import annotations

import contextlib
import signal
import threading

from femdem_cli.errors import Terminated

_STOP = (signal.SIGINT, signal.SIGTERM)


def _raise_terminated(signum, frame):
    raise Terminated()


def install() -> None:
    """SIGTERM raises Terminated in the main thread (a no-op elsewhere)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)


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
