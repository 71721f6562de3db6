"""sweep.h5 (kind ``sweep``, SPEC §11): one row per run of a sweep, each run's curves.

Layout::

    /runs/<name>/            one finished run (written as it finishes, by name)
        axial_strain (k,)  q_over_p (k,)      its global response (empty when it failed early)
        attrs: index, overrides (YAML text of {dotted.key: value}), status, cause, finished,
               wall_time, dem_steps (particle-steps), iterations, step_cuts, peak_q,
               reached_strain, result (its own result file, relative to sweep.h5's folder)
    /summary                 table in run order (:data:`SUMMARY_DTYPE`), rebuilt at the end
    root attrs: provenance, experiment (dem-biaxial | fem-biaxial), reference (run name),
                keys (YAML list of the swept dotted keys), status, status_cause

``summary`` columns are SPEC §11's (error_* NaN for a failed run, 0 for the reference;
``pareto`` over dem_steps and error_rms) plus ``peak_q``, ``reached_strain`` (the largest axial
strain of the run's curve) and ``common_strain`` (the upper end of the range the errors cover).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import yaml

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import dataset, open_result, reading
from femdem_cli.io.schema import TMP, attributes
from femdem_cli.status import spelled

KIND = "sweep"
TEXT = 256  # bytes kept of a name or a cause in the summary table (the run group has it whole)
SUMMARY_DTYPE = np.dtype([
    ("name", f"S{TEXT}"), ("status", "S32"), ("cause", f"S{TEXT}"), ("reference", "?"),
    ("wall_time", "f8"), ("dem_steps", "f8"), ("iterations", "i8"), ("step_cuts", "i8"),
    ("error_rms", "f8"), ("error_peak", "f8"), ("pareto", "?"), ("peak_q", "f8"),
    ("reached_strain", "f8"), ("common_strain", "f8")])
RUN_ATTRS = ("index", "overrides", "status", "cause", "finished", "wall_time", "dem_steps",
             "iterations", "step_cuts", "peak_q", "reached_strain", "result")


def _clip(text: str) -> bytes:
    return str(text).encode("utf-8")[:TEXT].decode("utf-8", "ignore").encode("utf-8")


def write_run(f: h5py.File, name: str, record: dict) -> None:
    """Store one finished run (``record``: :data:`RUN_ATTRS` plus the two curves) whole: it is
    written under a temporary name and renamed, so a kill leaves it entirely or not at all."""
    runs = f.require_group("runs")
    tmp = TMP + name
    if tmp in runs:
        del runs[tmp]
    g = runs.create_group(tmp)
    for k in ("axial_strain", "q_over_p"):
        dataset(g, k, np.asarray(record.get(k, ()), dtype=np.float64))
    for k in RUN_ATTRS:
        g.attrs[k] = record[k]
    if name in runs:  # a resumed sweep reran it
        del runs[name]
    runs.move(tmp, name)


def read_run(g: h5py.Group) -> dict:
    rec = attributes(g.attrs)
    rec["status"] = spelled(rec.get("status", ""))  # "ok" in sweeps of older versions
    rec["overrides"] = yaml.safe_load(rec.get("overrides") or "{}") or {}
    rec["axial_strain"] = g["axial_strain"][()]
    rec["q_over_p"] = g["q_over_p"][()]
    return rec


def finished_runs(f: h5py.File) -> dict[str, dict]:
    """Every whole run group of an open sweep file, by name."""
    if "runs" not in f:
        return {}
    return {n: read_run(f["runs"][n]) for n in f["runs"] if not n.startswith(TMP)}


def write_summary(f: h5py.File, rows: list[dict]) -> None:
    table = np.zeros(len(rows), dtype=SUMMARY_DTYPE)
    for i, r in enumerate(rows):
        for k in SUMMARY_DTYPE.names:
            table[k][i] = _clip(r[k]) if SUMMARY_DTYPE[k].kind == "S" else r[k]
    if "summary" in f:
        del f["summary"]
    dataset(f, "summary", table)


def _decode(row: np.void) -> dict:
    return {k: (row[k].decode("utf-8") if SUMMARY_DTYPE[k].kind == "S" else row[k].item())
            for k in SUMMARY_DTYPE.names}


def read_sweep(path: Path | str) -> dict:
    """A sweep file: ``attrs`` (root), ``summary`` (list of row dicts, run order) and ``runs``
    ({name: run record with its overrides parsed and its curves}). InputError (one line) when
    the file is missing, foreign or has no summary yet."""
    with open_result(path, KIND) as f, reading(path, "its runs"):
        if "summary" not in f:
            status = f.attrs.get("status", "")
            raise InputError(f"{path}: has no /summary yet (status {status}); an interrupted "
                             "sweep continues with `femdem sweep ... --resume`")
        summary = [_decode(r) for r in f["summary"][()]]
        runs = finished_runs(f)
        attrs = attributes(f.attrs)
    attrs["keys"] = yaml.safe_load(str(attrs.get("keys") or "[]")) or []
    return {"path": Path(path), "attrs": attrs, "summary": summary, "runs": runs}
