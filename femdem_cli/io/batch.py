"""A result file written item by item as a batch runs, so a kill loses only the items in flight.

Used by ``generate-revs`` (one REV per item) and ``dem-biaxial`` (one test per item), both
through ``experiments/runner.run_batch``, and by ``sweep`` (one run per item, a plain loop)::

    with BatchFile.open(out, "revs", cfg, overwrite=..., resume=..., inputs={...}) as b:
        if not b.complete:
            for name, task in b.todo(items, "REVs done", reporter).items():   # or starmap
                r = work(task)
                b.write(lambda f: write_item(f, name, r))
        stats = b.finish(summarise)                # from the file, in name order
    # outside: RunFailed when items failed (the file says which)

* Fresh: the file is created with provenance and ``status = running``; each item is written
  (signals held back, :func:`femdem_cli.interrupts.deferred`) and flushed as it finishes.
* ``--resume``: the same file is reopened; its config must ask for the same numbers (the
  executor and other keys that change none may differ: ``config/resume.py``) and its input
  files must hold what they held when it started (``io/inputs.py``); items already there are
  skipped. The final file holds what an uninterrupted run writes (items are stored by name,
  summaries rebuilt from the file).
* SIGINT / SIGTERM: ``status = interrupted``, the file is closed valid, and
  :class:`~femdem_cli.errors.Interrupted` says how many items it keeps.
* Any other exception: ``status = error`` and its cause, then it propagates.
* Replacing an existing result (``--overwrite``) writes ``NAME.part`` and renames it over the
  old file only once complete (:class:`~femdem_cli.io.outputs.Destination`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Mapping

import h5py
from pydantic import BaseModel

from femdem_cli import interrupts
from femdem_cli.config.base import dump_config
from femdem_cli.config.resume import refusal
from femdem_cli.errors import InputError, Interrupted
from femdem_cli.io import inputs as input_files
from femdem_cli.io.disk import (HDF5_BROKEN, MIN_FREE, DiskFull, NoRoom, free_bytes, full,
                                is_full, mib)
from femdem_cli.io.h5 import create, open_result, write_provenance
from femdem_cli.io.outputs import Destination
from femdem_cli.io.schema import TMP
from femdem_cli.status import Status, is_unfinished, write as write_status

def _size(p: Path) -> int:
    try:
        return os.path.getsize(p)
    except OSError:
        return 0


class BatchFile:
    def __init__(self, dest: Destination, f: h5py.File, groups: tuple[str, ...]):
        self.dest = dest
        self.f = f
        self.groups = groups
        self.complete = dest.resuming and not is_unfinished(f.attrs.get("status", ""))
        self.resumed_with = sum(len(self.done(g)) for g in groups) if dest.resuming else 0
        self._last_growth = 0  # bytes the largest item so far added to the file

    @classmethod
    def open(cls, out: Path | str, kind: str, cfg: BaseModel, *, seed: int | None = None,
             overwrite: bool = False, resume: bool = False, inputs=(),
             groups: tuple[str, ...] = ()) -> "BatchFile":
        """``inputs``: the files the run reads, {role: path} (a sequence: each its own role)."""
        roles = dict(inputs) if isinstance(inputs, Mapping) else {str(p): p for p in inputs}
        f = None
        dest = Destination.open(out, inputs=list(roles.values()), overwrite=overwrite,
                                resume=resume, kind=kind)
        try:
            found = input_files.digests(roles)
            if dest.resuming:
                try:
                    f = open_result(dest.work, kind, mode="a")
                except InputError as exc:  # e.g. killed in the middle of writing to disk
                    raise InputError(f"{exc}; it cannot be resumed: pass --overwrite to start "
                                     "again") from None
                why = refusal(str(f.attrs.get("config", "")), cfg, dest.work,
                              inputs_by_content=input_files.stored(f.attrs) is not None)
                if why is not None:
                    f.close()
                    raise InputError(why)
                try:
                    input_files.check(f.attrs, found, dest.work)
                except InputError:
                    f.close()
                    raise
                if is_unfinished(f.attrs.get("status", "")):
                    write_status(f.attrs, Status.RUNNING)
            else:
                f = create(dest.work)
                write_provenance(f, kind, dump_config(cfg), seed, status=Status.RUNNING)
                input_files.record(f.attrs, found)
            for g in groups:
                if g not in f:
                    f.create_group(g)
            f.flush()
        except BaseException as exc:
            full_disk = is_full(exc)
            if full_disk:
                HDF5_BROKEN.append(dest.work)
            try:
                if f is not None:
                    f.close()   # (a file HDF5 failed to write may fail to close: the
            except Exception:      # error in flight says why)
                pass
            dest.release()
            if full_disk:  # before any work: a destination that cannot take the file
                raise NoRoom(f"{out}: no space left on its disk to start the file") from None
            raise
        return cls(dest, f, groups)

    def done(self, group: str) -> set[str]:
        return {n for n in self.f[group] if not n.startswith(TMP)}

    def todo(self, items: dict, noun: str, reporter) -> dict:
        """The items (name -> task, in the given order) the file does not hold yet; says how
        many it holds when it holds some (a resume)."""
        done = set().union(*(self.done(g) for g in self.groups))
        if done:
            reporter.log(f"resuming {self.dest.work}: {len(done)} of {len(items)} {noun}")
        return {n: t for n, t in items.items() if n not in done}

    def _room(self) -> None:
        """Stop cleanly before an item that the disk may not hold: HDF5 hitting a full disk in
        the middle of a write can leave the whole file unreadable (and crash at exit)."""
        free = free_bytes(self.dest.work.parent)
        if free is None:
            return
        need = 2 * self._last_growth + MIN_FREE
        if free < need:
            kept = sum(len(self.done(g)) for g in self.groups)
            raise DiskFull(f"{self.dest.work}: {mib(free)} left on its disk, about {mib(need)} "
                           "needed for the next item",
                           kept=f"stopped with {kept} finished item(s) kept: free some space "
                                "and rerun with --resume", hit=False)

    def _writing(self):
        """h5py's failures of a write as an OSError naming the file (a full disk: DiskFull)."""
        return _h5_writing(self.dest.work)

    def write(self, fn: Callable[[h5py.File], None]) -> None:
        """Write one finished item (no signal can cut it in half) and flush it to disk."""
        self._room()
        before = _size(self.dest.work)
        with interrupts.deferred(), self._writing():
            fn(self.f)
            self.f.flush()
        self._last_growth = max(self._last_growth, _size(self.dest.work) - before)

    def finish(self, fn: Callable[[h5py.File], Any]) -> Any:
        """Write the summaries and the final status (``fn`` sets ``status``); returns what
        ``fn`` returns."""
        with interrupts.deferred(), self._writing():
            out = fn(self.f)
            self.f.flush()
        self.complete = True
        return out

    def _mark(self, status: Status, cause: str) -> None:
        try:
            with interrupts.deferred():
                write_status(self.f.attrs, status, cause)
                self.f.flush()
        except Exception:  # the disk may be what failed; the exception in flight says why
            pass

    def __enter__(self) -> "BatchFile":
        return self

    def _close(self) -> None:
        """Close the file whatever state a failed write left HDF5 in (the error in flight, if
        any, says what failed)."""
        try:
            if self.f.id.valid:
                self.f.close()
        except Exception:
            pass

    def __exit__(self, et, exc, tb) -> bool:
        try:
            if exc is None:
                with self._writing():
                    self.f.close()
                if self.complete:
                    self.dest.commit()
                return False
            if isinstance(exc, KeyboardInterrupt):
                self._mark(Status.INTERRUPTED, "stopped by a signal")
                kept = sum(len(self.done(g)) for g in self.groups)
                self._close()
                raise Interrupted.of(exc, f"{self.dest.work} keeps {kept} finished item(s); "
                                          "the same command with --resume continues") from None
            stopped_in_time = isinstance(exc, DiskFull) and not exc.hit
            if stopped_in_time or not is_full(exc):  # a full disk would fail this write too
                why = exc.message if stopped_in_time else " ".join(str(exc).split())
                self._mark(Status.ERROR, f"{type(exc).__name__}: {why}")
            return False
        finally:
            self._close()
            self.dest.release()


class _h5_writing:
    """h5py's failed write (a RuntimeError or OSError from HDF5) as an OSError naming
    ``path``; a full disk as a DiskFull."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        return self

    def __exit__(self, et, exc, tb) -> bool:
        if exc is None or isinstance(exc, (DiskFull, KeyboardInterrupt)):
            return False
        if isinstance(exc, (RuntimeError, OSError)):
            HDF5_BROKEN.append(self.path)
        if is_full(exc):
            raise full(self.path) from None
        if isinstance(exc, RuntimeError):  # h5py's word for a failed write (I/O error)
            first = str(exc).splitlines()[0] if str(exc) else "HDF5 error"
            raise OSError(f"{self.path}: writing failed: {first}") from None
        return False
