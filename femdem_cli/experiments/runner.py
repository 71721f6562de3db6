"""A map and a reduce for the commands whose result is a set of independent items.

The shape (OpenQuake's ``baselib.parallel.Starmap``: a function applied over a list of tasks
on a backend, each result folded into an accumulator as it arrives)::

    BatchFile.open  ->  todo = items the file lacks  ->  starmap(work, todo, executor, reduce)
    (lock, --resume,                                      reduce = write one result into the
     --overwrite,                                         file, signals held back, flushed)
     inputs hashed)  ->  finish (summaries rebuilt from the file)  ->  RunFailed if items failed

:func:`starmap` is the map: ``work`` over named tasks on the executor's backend (serial,
threads, process, dask: ``parallel/pmap.pmap``), each result handed to ``reduce(name, result)`` in
this process as it finishes. :func:`run_batch` adds the file around it, through
:class:`~femdem_cli.io.batch.BatchFile` (its docstring has the file rules: provenance, input
hashes, statuses, signals, disk space, ``.part``); :class:`BatchRun` is what a command gives it.

Who uses it:

* ``generate-revs``: one item per REV (``"000"``, ``"001"``, ... -> ``(k, seed, count,
  cfg)``), work :func:`~femdem_cli.experiments.generate.generate_one`, written to ``revs/`` or
  ``failures/``; summary statistics in the file's attributes; a complete file is read back
  (``recall``) rather than summarised again; failed REVs fail the run.
* ``dem-biaxial``: one item per REV label, work
  :func:`~femdem_cli.experiments.dem_biaxial.biaxial_one`, written to ``runs/`` or
  ``failures/``; ranking and summary in the config's label order; any test not ``ok`` fails
  the run.

Not through it: ``sweep`` is a plain loop over its runs (each a whole experiment with its own
executor and progress bar, run one after another, the reference first) writing into a
:class:`~femdem_cli.io.batch.BatchFile` (``experiments/sweep.py``); ``fem-biaxial``'s load
steps are not independent (each starts from the last), so it continues a checkpoint through
``io/outputs.Destination`` and ``io/fem_file.FemWriter`` instead.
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
from femdem_cli.parallel.pmap import pmap
from femdem_cli.progress import SILENT, Reporter

SERIAL = ExecutorConfig(kind="serial", workers=1)  # items one after another, in this process


def starmap(work: Callable[[Any], Any], tasks: Mapping[str, Any], executor: ExecutorConfig,
            reduce: Callable[[str, Any], None], *, reporter: Reporter = SILENT,
            title: str = "", info: Callable[[Any], str] | None = None) -> None:
    """Apply ``work`` to every task on ``executor``'s backend; ``reduce(name, result)`` runs
    here as each finishes (in finishing order). ``work`` must be picklable for process/dask.
    A progress task ``title`` when given (``info``: its text for a finished result)."""
    names = list(tasks)
    ex = executor
    pmap(work, [tasks[n] for n in names], ex.kind, ex.workers, reporter if title else SILENT,
         title, ex.address, ex.cluster, info=info, on_result=lambda i, r: reduce(names[i], r))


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
    title: str                              # progress task
    executor: ExecutorConfig = field(default_factory=lambda: SERIAL)
    info: Callable[[Any], str] | None = None      # progress text of a finished item's result
    noun: str = "items done"                # "resuming X: 3 of 6 <noun>"
    inputs: Mapping | tuple = ()            # files the run reads ({role: path}; never its
                                            # destination); hashed, a resume checks them
    seed: int | None = None                 # provenance
    attrs: Mapping[str, Any] = field(default_factory=dict)   # attributes of a fresh file
    recall: Callable[[h5py.File], Any] | None = None  # a complete file's result; None: summarise
    failure: Callable[[h5py.File, Any], str | None] | None = None  # RunFailed message, or None


def run_batch(spec: BatchRun, out: Path | str, *, overwrite: bool = False,
              resume: bool = False, reporter: Reporter = SILENT) -> Any:
    """Run ``spec`` into ``out``; returns what ``summarise`` (or ``recall``) returns. Raises
    RunFailed, with the file complete and in place, when ``spec.failure`` says so."""
    with BatchFile.open(out, spec.kind, spec.cfg, seed=spec.seed, overwrite=overwrite,
                        resume=resume, inputs=spec.inputs, groups=spec.groups) as b:
        if not b.dest.resuming:
            for k, v in spec.attrs.items():
                b.f.attrs[k] = v
        if b.complete and spec.recall is not None:
            result = spec.recall(b.f)
        else:
            if not b.complete:
                starmap(spec.work, b.todo(spec.items, spec.noun, reporter), spec.executor,
                        lambda name, r: b.write(lambda f: spec.write(f, name, r)),
                        reporter=reporter, title=spec.title, info=spec.info)
            result = b.finish(spec.summarise)
        message = spec.failure(b.f, result) if spec.failure is not None else None
    if message:
        raise RunFailed(message)
    return result
