"""One runner shape for every command that writes a result as its work finishes.

The shape::

    check outputs  -> todo  -> executor  -> write as items finish  -> finish / status
    (Destination:    (items    (pmap: serial,  (each under deferred   (summaries rebuilt from
     lock, --resume,  the file  threads,       signals, flushed)       the file; RunFailed,
     --overwrite)     lacks)    process, dask)                         after the file is
                                                                       committed, when items
                                                                       failed)

:class:`BatchRun` describes what is a command's own: the items (named, in order, each a task
for a pure work function), how one result is written, how the file is summarised, and when the
run failed. :func:`run_batch` does the rest, through :class:`~femdem_cli.io.batch.BatchFile`
(its docstring has the file rules: provenance, statuses, signals, disk space, ``.part``).

How the four commands map onto it:

* ``generate-revs``: one item per REV (``"000"``, ``"001"``, ... -> ``(k, seed, count,
  cfg)``), work :func:`~femdem_cli.experiments.generate.generate_one`, written to ``revs/`` or
  ``failures/``; summary statistics in the file's attributes; a complete file is read back
  (``recall``) rather than summarised again; failed REVs fail the run.
* ``dem-biaxial``: one item per REV label, work
  :func:`~femdem_cli.experiments.dem_biaxial.biaxial_one`, written to ``runs/`` or
  ``failures/``; ranking and summary in the config's label order; any test not ``ok`` fails
  the run. Its inputs (the REV file) are checked before the REVs are read, then again by the
  destination.
* ``sweep``: one item per run (its name -> the :class:`~femdem_cli.experiments.sweep.Run`),
  each itself a whole experiment writing its own file, so: ``executor = SERIAL`` (one run after
  another, in this process, the reference first; each run parallelises inside itself with its
  own executor), ``title = None`` (each run draws its own progress bar; rich shows one at a
  time), ``on_item_start`` to log which run starts, ``on_item_done`` to log its cost and error
  and drop its file, ``on_open`` for the ``<stem>.runs/`` folder, ``on_closed`` to move that
  folder beside an overwritten result and print the table; the run fails only when the
  reference did not finish (``failure``).
* ``fem-biaxial``: the same shape with one item whose partial results are its load steps:
  check outputs is the same :class:`~femdem_cli.io.outputs.Destination` (lock, ``--resume``,
  ``--overwrite`` writing ``.part``); todo is "the steps after the last checkpoint" (a resume
  restores it, a completed file returns at once); the executor is the law's, inside each step
  (Gauss points over workers); every converged step is written (``FemWriter.append``, the
  checkpoint with it); finish writes the status and totals, then the XDMF side files, then
  commit; RunFailed when the status is not ``completed``. Steps are not independent items (each
  starts from the last), so it does not go through :func:`run_batch`: there is no todo list to
  split, only a checkpoint to continue.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import h5py
from pydantic import BaseModel

from femdem_cli.config.common import ExecutorConfig
from femdem_cli.errors import RunFailed
from femdem_cli.io.batch import BatchFile
from femdem_cli.parallel import pmap
from femdem_cli.progress import SILENT, Reporter

SERIAL = ExecutorConfig(kind="serial", workers=1)  # items one after another, in this process


@dataclass
class BatchRun:
    """What a batch command is made of; :func:`run_batch` runs it."""

    kind: str                               # the result file's kind (``io.h5``)
    cfg: BaseModel                          # stored as provenance; a resume must match it
    items: Mapping[str, Any]                # item name -> task of ``work``, in run order
    work: Callable[[Any], Any]              # task -> result; picklable for process/dask
    write: Callable[[h5py.File, str, Any], None]  # store one item's result under its name
    summarise: Callable[[h5py.File], Any]   # summaries + ``status`` from the file; returned
    groups: tuple[str, ...]                 # groups items are stored in (done = their union)
    executor: ExecutorConfig = field(default_factory=lambda: SERIAL)
    title: str | None = None                # progress task; None: none (items draw their own)
    info: Callable[[Any], str] | None = None      # progress text of a finished item's result
    noun: str = "items done"                # "resuming X: 3 of 6 <noun>"
    inputs: Mapping | tuple = ()            # files the run reads ({role: path}; never its
                                            # destination); hashed, a resume checks them
    seed: int | None = None                 # provenance
    attrs: Mapping[str, Any] = field(default_factory=dict)   # attributes of a fresh file
    recall: Callable[[h5py.File], Any] | None = None  # a complete file's result; None: summarise
    failure: Callable[[h5py.File, Any], str | None] | None = None  # RunFailed message, or None
    on_open: Callable[[BatchFile], None] | None = None         # after the file is opened
    on_item_start: Callable[[str], None] | None = None   # before an item (SERIAL executor only)
    on_item_done: Callable[[str, Any], None] | None = None     # after its result is written
    on_closed: Callable[[BatchFile, Any], None] | None = None  # file committed, before RunFailed


def run_batch(spec: BatchRun, out: Path | str, *, overwrite: bool = False,
              resume: bool = False, reporter: Reporter = SILENT) -> Any:
    """Run ``spec`` into ``out``; returns what ``summarise`` (or ``recall``) returns. Raises
    RunFailed, with the file complete and in place, when ``spec.failure`` says so."""
    out = Path(out)
    ex = spec.executor
    if spec.on_item_start is not None and ex.kind != "serial":
        raise ValueError("on_item_start needs the serial executor (items start in this process)")
    with BatchFile.open(out, spec.kind, spec.cfg, seed=spec.seed, overwrite=overwrite,
                        resume=resume, inputs=spec.inputs, groups=spec.groups) as b:
        if not b.dest.resuming:
            for k, v in spec.attrs.items():
                b.f.attrs[k] = v
        if spec.on_open is not None:
            spec.on_open(b)
        if b.complete and spec.recall is not None:
            result = spec.recall(b.f)
        else:
            if not b.complete:
                _run_items(spec, b, reporter)
            result = b.finish(spec.summarise)
        message = spec.failure(b.f, result) if spec.failure is not None else None
    if spec.on_closed is not None:
        spec.on_closed(b, result)
    if message:
        raise RunFailed(message)
    return result


def _run_items(spec: BatchRun, b: BatchFile, reporter: Reporter) -> None:
    done = set().union(*(b.done(g) for g in spec.groups))
    names = [n for n in spec.items if n not in done]
    if done:
        reporter.log(f"resuming {b.dest.work}: {len(done)} of {len(spec.items)} {spec.noun}")
    tasks: list = [spec.items[n] for n in names]
    work = spec.work
    if spec.on_item_start is not None:  # serial: the wrapper runs here, so it may be a closure
        tasks, work = list(zip(names, tasks)), _started(spec.on_item_start, spec.work)

    def on_result(i: int, r: Any) -> None:
        b.write(lambda f: spec.write(f, names[i], r))
        if spec.on_item_done is not None:
            spec.on_item_done(names[i], r)

    ex = spec.executor
    pmap(work, tasks, ex.kind, ex.workers, reporter if spec.title else SILENT,
         spec.title or "", ex.address, ex.cluster, info=spec.info, on_result=on_result)


def _started(hook: Callable[[str], None], work: Callable[[Any], Any]) -> Callable:
    def run(named: tuple[str, Any]) -> Any:
        hook(named[0])
        return work(named[1])
    return run
