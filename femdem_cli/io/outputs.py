"""Where a command writes: checked before any work, locked while written, replaced only whole.

Every command that writes a result goes through :class:`Destination` (a result written whole
at the end through :func:`atomic_result`; a destination checked before the work, locked only
when the writing starts, through :func:`check_writable`)::

    dest = Destination.open(out, inputs=[revs], overwrite=overwrite, resume=resume)
    try:
        with h5py.File(dest.work, "a" if dest.resuming else "w") as f:
            ...                                 # write, flush as items finish
        dest.side(out.with_suffix(".xdmf"))     # -> a temporary name to write a side file to
        dest.commit()                           # the new result (and side files) take the place
    finally:                                    #   of the old ones, all at once at the end
        dest.release()

Rules (checked in :meth:`Destination.open`, each a one-line :class:`InputError`, exit 2):

* the destination is not an existing folder, no parent of it is a file, its folder can be
  created and written (tried, not guessed: the lock file is the first thing written there);
* it is none of the command's inputs (``select X --out X`` would replace the population);
* it is a regular file or nothing yet: never a symbolic link, a device, a FIFO or a socket;
  an existing file is replaced (or continued) only when it is a femdem result of the same
  kind (:func:`check_replaceable`), never a config or a foreign file;
* no other live run writes it (the lock names that run; a dead run's lock is stale, reused);
* an existing result is replaced only with ``overwrite`` and continued only with ``resume``.

Where the new result is written (:attr:`Destination.work`): straight into ``path`` when there
was no result there (so a reader sees the progress, status ``running``); beside it, as
``NAME.part``, when it replaces one, so the old complete result stays until :meth:`commit`. A
killed replacement leaves ``NAME.part``; ``resume`` continues it.

A full disk (``io/disk.py``): a disk with less than ``MIN_FREE`` free, or one that cannot take
the lock, is refused before any work (exit 2). One that fills during the run is a
:class:`~femdem_cli.io.disk.DiskFull` (exit 1, one line naming the file); :meth:`release`
removes what the run wrote beside the old result (a replacement and its side files: the old
result stays whole and the space is given back) and says what was kept (a fresh result keeps
what was finished, and ``--resume`` continues it).

A trailing ``/`` on ``--out`` means a folder (:func:`resolve_out`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
from pathlib import Path

from femdem_cli.errors import InputError
from femdem_cli.io.disk import MIN_FREE, DiskFull, NoRoom, free_bytes, is_full, mib
from femdem_cli.io.inputs import file_type
from femdem_cli.io.locks import OutputLock, describe, holder
from femdem_cli.io.schema import SCHEMA, identity

PART = ".part"


def resolve_out(out: str | Path | None, default: str | Path) -> Path:
    """``--out`` as a file path: None gives ``default``; a trailing ``/`` names a folder that
    gets ``default``'s file name."""
    if out is None:
        return Path(default)
    text = os.fspath(out)
    if text.endswith(("/", os.sep)):
        return Path(text) / Path(default).name
    return Path(text)


def part_of(path: Path) -> Path:
    return path.with_name(path.name + PART)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def check_not_input(path: Path, inputs=()) -> None:
    """Refuse a destination that is one of the command's inputs (configs included)."""
    for inp in inputs:
        if inp is not None and Path(inp).exists() and _same_file(Path(path), Path(inp)):
            raise InputError(f"{path}: is also an input of this command ({inp}); write the "
                             "result to another file")


def check_path(path: Path, inputs=()) -> None:
    """The checks that need no lock: kind of path, parents, inputs. Creates the folder."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder; name a file, or end the path with / to write "
                         "the default file name inside it")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{path}: {parent} is a file, not a folder")
            break
    check_not_input(path, inputs)
    if os.path.islink(path):
        raise InputError(f"{path}: is a symbolic link (to {os.readlink(path)}); --out names "
                         "the result file itself, never a link to elsewhere")
    if path.exists() and not path.is_file():
        raise InputError(f"{path}: is {file_type(path)}, not a result file; --out writes only "
                         "regular files")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{path}: cannot create the folder {path.parent}: "
                         f"{exc.strerror or exc}")
    free = free_bytes(path.parent)
    if free is not None and free < MIN_FREE:
        raise NoRoom(f"{path}: only {mib(free)} left on its disk (at least "
                     f"{MIN_FREE / 2**20:.0f} MiB needed to start)")


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def check_replaceable(path: Path, kind: str | None = None) -> None:
    """Refuse to replace (``--overwrite``) an existing file that is not a femdem result of
    ``kind`` (any kind when None): a config, a foreign file, another command's result. An HDF5
    file whose attributes cannot be read is taken as a damaged result (a writer killed in the
    middle) and may be replaced."""
    path = Path(path)
    hint = "move it away or choose another --out"
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(HDF5_SIGNATURE))
    except OSError as exc:
        raise InputError(f"{path}: cannot read it to check that it is a result "
                         f"({exc.strerror or exc}); {hint}") from None
    if head != HDF5_SIGNATURE:
        raise InputError(f"{path}: is not a femdem result (not an HDF5 file); --overwrite "
                         f"replaces only a result of this command: {hint}")
    import h5py  # here, not at the top: the CLI starts without h5py (0.17 s)

    try:
        with h5py.File(path, "r") as f:
            schema, found = identity(f)
    except (OSError, KeyError, ValueError, TypeError):
        return  # a damaged result of ours (a killed writer): replacing it is the fix
    if schema != SCHEMA:
        raise InputError(f"{path}: is an HDF5 file but not a femdem result (schema "
                         f"{schema!r}); --overwrite replaces only a result of this command: "
                         f"{hint}")
    if kind is not None and found != kind:
        raise InputError(f"{path}: is a {found!r} result, not a {kind!r} one; --overwrite "
                         f"replaces only a result of the same kind: {hint}")


def check_writable(path: Path, overwrite: bool, inputs=(), kind: str | None = None) -> None:
    """Refuse a destination before any work is done: an existing result without
    ``overwrite``, a folder, a path under a file, one of the inputs, a file a live run writes.

    Writers that stay open while they work take the lock themselves with
    :class:`Destination`; this is the check without the lock.
    """
    path = Path(path)
    check_path(path, inputs)
    live = holder(path)
    if live is not None:
        raise InputError(f"{path}: is being written by {describe(live)}; wait for it to "
                         "finish or stop it")
    if path.exists() and not overwrite:
        raise InputError(f"{path}: already exists; pass --overwrite to replace it")
    if path.exists():
        check_replaceable(path, kind)
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise InputError(f"{path}: cannot write in {path.parent} (permission denied)")


class Destination:
    """One result file being written (see the module docstring)."""

    def __init__(self, path: Path, work: Path, resuming: bool, lock: OutputLock):
        self.path = path
        self.work = work
        self.resuming = resuming
        self.lock = lock
        self._sides: list[tuple[Path, Path]] = []
        self._owned: list[Path] = []

    @classmethod
    def open(cls, path: Path | str, *, inputs=(), overwrite: bool = False,
             resume: bool = False, resumable: bool = True,
             kind: str | None = None) -> "Destination":
        """Check ``path`` and take its lock; decide where to write.

        ``resumable``: the result is written item by item and may be continued; otherwise (a
        whole-file result) it is always written as ``NAME.part`` and the partial file is
        discarded on failure. ``kind``: the result kind an existing file must be to be
        replaced or continued (:func:`check_replaceable`; None: any femdem result).
        """
        path = Path(path)
        check_path(path, inputs)
        lock = OutputLock.acquire(path)
        try:
            part = part_of(path)
            exists = path.exists()
            if exists and not (overwrite or resume):
                hint = " or --resume to continue it" if resumable else ""
                if resumable and part.exists():
                    hint += f" (an unfinished replacement is in {part.name})"
                raise InputError(f"{path}: already exists; pass --overwrite to replace it{hint}")
            if exists:
                check_replaceable(path, kind)
            if resume and resumable and part.exists():
                return cls(path, part, True, lock)
            if resume and resumable and exists:
                return cls(path, path, True, lock)
            if exists or not resumable:
                _unlink(part)  # a left-over replacement of a dead run (we hold the lock)
                return cls(path, part, False, lock)
            return cls(path, path, False, lock)
        except BaseException:
            lock.release()
            raise

    def side(self, final: Path | str) -> Path:
        """A temporary name for a side file (table, XDMF, figure) that :meth:`commit` moves to
        ``final``, so side files are replaced together with the result."""
        final = Path(final)
        tmp = part_of(final)
        self._sides.append((tmp, final))
        return tmp

    def own(self, folder: Path | str) -> None:
        """A folder the new result refers to (a sweep's runs): removed with it by
        :meth:`discard` when the disk runs out during a replacement."""
        self._owned.append(Path(folder))

    def commit(self) -> None:
        """Move the new result and its side files into place (the result last: once it is
        there, everything is)."""
        for tmp, final in self._sides:
            if tmp.exists():
                _fsync(tmp)
                os.replace(tmp, final)
        self._sides.clear()
        if self.work != self.path:
            _fsync(self.work)
            os.replace(self.work, self.path)
            self.work = self.path

    def discard(self) -> None:
        """Remove what this run wrote beside the old result (whole-file results on failure)."""
        for tmp, _ in self._sides:
            _unlink(tmp)
        if self.work != self.path:
            _unlink(self.work)
            for folder in self._owned:
                shutil.rmtree(folder, ignore_errors=True)

    def release(self) -> None:
        """Give the lock back. Called from a ``finally`` (or ``__exit__``) while an exception
        ends the run, it cleans up after it: the side files not yet in place are removed
        (they are rebuilt from the result), and on a full disk a replacement is removed too
        and the :class:`DiskFull` says what was kept."""
        exc = sys.exc_info()[1]
        try:
            if exc is not None:
                for tmp, _ in self._sides:
                    _unlink(tmp)
                if is_full(exc):
                    self._out_of_space(exc)
        finally:
            self.lock.release()

    def _out_of_space(self, exc: BaseException) -> None:
        replacing = self.work != self.path
        if replacing:
            self.discard()
            kept = (f"the unfinished replacement is removed: {self.path} and its side files "
                    "are as they were; free some space and run again")
        elif self.path.exists():
            kept = (f"{self.path} keeps what was finished: free some space, then --resume "
                    "continues it")
        else:
            kept = "nothing was kept: free some space and run again"
        if isinstance(exc, DiskFull) and (replacing or not exc.kept):
            exc.kept = kept


@contextlib.contextmanager
def atomic_result(path: Path, kind: str, config_text: str = "", seed: int | None = None,
                  overwrite: bool = False, inputs=(), side_texts: dict | None = None):
    """Write a whole result file under a temporary name and rename it into place at the end,
    with its side files (``side_texts``: {path: text}, written at the end).

    An existing file is never touched until the new one is complete, so a crash or Ctrl-C
    loses nothing that was already there; a second run aimed at the same file is refused.
    """
    # here, not at the top: h5 needs h5py, which the CLI starts without (0.17 s)
    from femdem_cli.io.disk import write_bytes
    from femdem_cli.io.h5 import create_in_memory, save, write_provenance

    dest = Destination.open(path, inputs=inputs, overwrite=overwrite, resumable=False, kind=kind)
    try:
        f = create_in_memory(dest.work)  # on the disk only whole (io/disk.py)
        try:
            write_provenance(f, kind, config_text, seed)
            yield f
            save(f, dest.work)
            for side, text in (side_texts or {}).items():
                write_bytes(dest.side(side), text.encode())
            dest.commit()
        finally:
            if f.id.valid:
                f.close()
            dest.discard()
    finally:
        dest.release()


def _unlink(p: Path) -> None:
    try:
        p.unlink()
    except FileNotFoundError:
        pass


def _fsync(p: Path) -> None:
    # the rename must not reach the disk before the data does (a crash would leave an empty file)
    try:
        fd = os.open(p, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
