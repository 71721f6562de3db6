"""A result file's writer lock: ``<file>.lock`` holds the writing run's PID, host and start.

The lock is an ``flock`` on that file, held for the run's life: the kernel drops it when the
process dies however it dies, so a lock left by a killed run is recognised as stale with no
guessing from PIDs (which are reused). The PID in the file is only there to name the live run.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from pathlib import Path

from femdem_cli.errors import InputError


def lock_path(path: Path | str) -> Path:
    path = Path(path)
    return path.with_name(path.name + ".lock")


def holder(path: Path | str) -> dict | None:
    """The live run writing ``path`` ({pid, host, started}), or None when no live run does."""
    lp = lock_path(path)
    try:
        fd = os.open(lp, os.O_RDWR)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                return json.loads(os.pread(fd, 4096, 0).decode() or "{}") or {"pid": "?"}
            except (ValueError, OSError):
                return {"pid": "?"}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class RunLock:
    """Hold the writer lock of ``path`` for a ``with`` block; refuse (InputError, exit 2) when
    another live run holds it."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        self.fd: int | None = None

    def acquire(self) -> "RunLock":
        lp = lock_path(self.path)
        lp.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            info = holder(self.path) or {}
            os.close(fd)
            raise InputError(f"{self.path}: is being written by another run (pid "
                             f"{info.get('pid', '?')} on {info.get('host', '?')}, started "
                             f"{info.get('started', '?')}); not touching it")
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                  "started": time.strftime("%Y-%m-%dT%H:%M:%S")}).encode(), 0)
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(lock_path(self.path))
        except OSError:
            pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> "RunLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
