"""Bytes onto the disk: a full disk is one line naming the file, and nothing half-written stays.

HDF5 that meets a full disk in the middle of a write leaves its file handle broken: the close
fails too, and h5py's clean-up of the broken objects can crash the interpreter at exit (a
segfault, thousands of traceback lines, seen on a 400 kB tmpfs). So a file written whole (a
fem_biaxial checkpoint, the XDMF data, select's result) is built in memory (HDF5's ``core``
driver, no backing store: the same bytes as a file written to disk) and written by
:func:`write_bytes`, where a full disk is a plain ``OSError`` and the partial file is removed.

:class:`DiskFull` is the one exception for it (an ``OSError``: exit 1 while a run is under
way; ``io/outputs.Destination`` makes it exit 2 before one starts, and adds what was kept).
"""

from __future__ import annotations

import errno
import os
import re
from pathlib import Path

from femdem_cli.errors import InputError

# a full disk, a full quota, a file larger than the filesystem takes
FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
# least free space a command starts with: a result's metadata, its lock, a first item
MIN_FREE = 4 * 2**20
_HDF5_ERRNO = re.compile(r"errno = (\d+)")  # how HDF5 says which system call failed


# set when HDF5 failed a write to a file still open (a batch file on a disk that filled
# between the free-space check and the write): HDF5 then crashes at interpreter exit, so the
# CLI leaves with os._exit once it has said what happened (cli.main)
HDF5_BROKEN: list[Path] = []


class NoRoom(InputError):
    """A destination refused before its run starts for want of space (exit 2). A run that
    starts another inside it (a sweep's) turns it into a :class:`DiskFull`."""


class DiskFull(OSError):
    """The disk cannot hold what is being written. ``kept``: what the run kept and what to do
    (said by the writer's destination, ``io/outputs.Destination.release``), the end of the
    one line. ``hit``: a write failed (False: stopped before one, the file still writable)."""

    def __init__(self, message: str, kept: str = "", hit: bool = True):
        super().__init__(errno.ENOSPC, message)
        self.message, self.kept, self.hit = message, kept, hit

    def __str__(self) -> str:
        return f"{self.message}; {self.kept}" if self.kept else self.message


def is_full(exc: BaseException | None) -> bool:
    """Whether ``exc`` (or an exception it was raised from or while handling) is a full disk:
    an OSError of :data:`FULL`, or h5py's RuntimeError whose HDF5 message says errno 28."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, DiskFull) or (isinstance(exc, OSError) and exc.errno in FULL):
            return True
        m = _HDF5_ERRNO.search(str(exc)) if isinstance(exc, (RuntimeError, OSError)) else None
        if m and int(m.group(1)) in FULL:
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def free_bytes(folder: Path | str) -> int | None:
    """Bytes an unprivileged writer may still use in ``folder`` (None: cannot tell)."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def mib(n: float) -> str:
    return f"{n / 2**20:.1f} MiB"


def full(path: Path | str, size: int | None = None) -> DiskFull:
    """The DiskFull of writing ``path`` (``size`` bytes, when known)."""
    path = Path(path)
    free = free_bytes(path.parent)
    what = f" for {mib(size)}" if size is not None else ""
    left = f", {mib(free)} free" if free is not None else ""
    return DiskFull(f"{path}: no space left on its disk{what}{left}")


def unlink(path: Path | str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
    except OSError:
        pass  # a folder gone read-only: the error in flight says what went wrong


def write_bytes(path: Path | str, data: bytes) -> None:
    """``data`` as the file ``path``, flushed to the disk; on any failure (an interrupt
    included) no file is left. A full disk raises :class:`DiskFull` naming ``path``."""
    path = Path(path)
    try:
        with open(path, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException as exc:
        unlink(path)
        if is_full(exc):
            raise full(path, len(data)) from None
        raise
