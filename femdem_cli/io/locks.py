"""One writer per result file: a lock file ``NAME.lock`` beside it that names the run holding it.

The lock is an ``flock`` on ``NAME.lock`` (the kernel drops it when its process dies, however it
dies, so a lock left by a killed run is recognised as stale without guessing) and the file's
text says who holds it: PID, host, start time and command line, for the message a second run
or a reader prints. Where the filesystem has no ``flock`` the PID is checked instead (alive on
this host, same process start time, so a recycled PID is not mistaken for the run).

    lock = OutputLock.acquire(path)   # InputError (exit 2) naming the live holder
    ...
    lock.release()
    holder(path)                      # who writes ``path`` now, or None
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from femdem_cli.errors import InputError


def lock_path(path: Path | str) -> Path:
    p = Path(os.path.abspath(path))
    return p.with_name(p.name + ".lock")


def _start_time(pid: int) -> str | None:
    # field 22 of /proc/PID/stat: start time in clock ticks since boot (None off Linux)
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _me() -> dict:
    return {"pid": os.getpid(), "host": socket.gethostname(), "start": _start_time(os.getpid()),
            "since": time.strftime("%Y-%m-%d %H:%M:%S"), "command": " ".join(sys.argv)}


def _read(fd: int) -> dict:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 65536).decode() or "{}")
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}


def _pid_alive(info: dict) -> bool:
    """Whether the run a lock names still runs (for filesystems without flock)."""
    if info.get("host") != socket.gethostname():
        return True  # cannot tell from here: assume it runs, the message says where
    pid = info.get("pid")
    if not isinstance(pid, int):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, another user's
    start = _start_time(pid)
    return start is None or info.get("start") in (None, start)


def describe(info: dict) -> str:
    return (f"run PID {info.get('pid', '?')} on {info.get('host', '?')} since "
            f"{info.get('since', '?')} ({info.get('command', '?')})")


def holder(path: Path | str) -> dict | None:
    """The live run that holds ``path``'s lock, or None (no lock, or a stale one)."""
    lp = lock_path(path)
    try:
        fd = os.open(lp, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        info = _read(fd)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return info or {"pid": "?"}
        except OSError:  # no flock here: judge by the PID
            return info if info and _pid_alive(info) else None
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


# the locks this process holds: what the CLI releases on its way out whatever stopped it (a
# signal between taking a lock and the caller's ``try`` would otherwise leave NAME.lock)
_HELD: dict[int, "OutputLock"] = {}


def release_all() -> None:
    """Release every lock this process still holds (the CLI, once its command has ended)."""
    for lock in list(_HELD.values()):
        lock.release()


class OutputLock:
    """The lock of one result file, held by this process until :meth:`release`."""

    def __init__(self, path: Path, fd: int, stale: dict | None):
        self.path = path
        self._fd: int | None = fd
        self.stale = stale  # what a dead run left in the lock file, if anything
        _HELD[id(self)] = self

    @classmethod
    def acquire(cls, path: Path | str) -> "OutputLock":
        """Take the lock of ``path``; InputError (exit 2) when another live run holds it or the
        folder is not writable. Signals wait until the lock is taken and registered."""
        from femdem_cli import interrupts

        with interrupts.deferred():
            return cls._acquire(path)

    @classmethod
    def _acquire(cls, path: Path | str) -> "OutputLock":
        lp = lock_path(path)
        for _ in range(10):  # retries only when a holder removed the file under us
            try:
                fd = os.open(lp, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except PermissionError:
                raise InputError(f"{path}: cannot write in {lp.parent} (permission denied)")
            except OSError as exc:
                raise InputError(f"{path}: cannot create {lp.name}: {exc.strerror or exc}")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                info = _read(fd)
                os.close(fd)
                raise InputError(f"{path}: is being written by {describe(info)}; wait for it "
                                 f"to finish or stop it")
            except OSError as exc:
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                    os.close(fd)
                    raise
                info = _read(fd)  # no flock on this filesystem: judge by the PID
                if info and info.get("pid") != os.getpid() and _pid_alive(info):
                    os.close(fd)
                    raise InputError(f"{path}: is being written by {describe(info)}; wait "
                                     f"for it to finish or stop it (or delete {lp} if it is "
                                     f"dead)")
            try:
                same = os.fstat(fd).st_ino == os.stat(lp).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the previous holder unlinked it between our open and flock
                os.close(fd)
                continue
            old = _read(fd)
            try:
                os.ftruncate(fd, 0)
                os.lseek(fd, 0, os.SEEK_SET)
                os.write(fd, json.dumps(_me()).encode())
                os.fsync(fd)
            except OSError as exc:  # a full disk: before any work, so a bad destination
                cls(lp, fd, None).release()
                from femdem_cli.io.disk import NoRoom, is_full

                raise (NoRoom if is_full(exc) else InputError)(
                    f"{path}: cannot write its lock {lp.name}: {exc.strerror or exc}") from None
            return cls(lp, fd, old or None)
        raise InputError(f"{path}: could not take its lock {lp} (contended)")

    def release(self) -> None:
        _HELD.pop(id(self), None)
        if self._fd is None:
            return
        try:
            if os.fstat(self._fd).st_ino == os.stat(self.path).st_ino:
                os.unlink(self.path)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> "OutputLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()
