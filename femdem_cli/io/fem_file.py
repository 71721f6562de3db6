"""fem_<name>.h5 (kind ``fem_biaxial``, SPEC §11): always a complete file, whatever kills it.

Layout::

    /mesh/nodes (nn,2)  /mesh/elements (ne,8)  /mesh/gauss_points (ng,2)  /mesh/element_rev (ne) str
    /steps/{axial_strain, q_over_p, volumetric_strain, top_force, iterations, step_size, ED, EF,
            wall_time, dem_steps, step_cuts, material_time, fe_time, io_time,
            dem_not_equilibrium, kinetic_ratio, macro_steps, sign_flip_share,
            EF_instant_rms, dem_steps_per_call, one_step_call_share}     (k,)
    /steps/{lazy_share, lazy_error_max, lazy_error_mean, lazy_checks, lazy_operators,
            shard_imbalance}      (k,) only in runs with fem.explicit.lazy (coupling/lazy.py)
    /fields/{displacement (k,nn,2), gp_stress (k,ng,2,2), gp_dev_strain (k,ng),
             gp_cn (k,ng), gp_localisation (k,ng),
             with fem.regularisation on: gp_sg_v (k,ng,2,2), gp_sg_tau (k,ng,2,2,2),
             gp_sg_misfit (k,ng)}
    /checkpoint/...   everything needed to continue after the last row

Every dataset carries the CRC-32 of its bytes and every reader (plot, --resume, sweep) checks
what it reads, so a damaged file is an exit 2 naming it and the dataset, not other numbers. Row 0
is the initial state. ``kinetic_ratio`` and ``macro_steps`` are the explicit scheme's (kinetic
energy over platen work at the row's end, macro steps since the last row; 0 in implicit runs,
which are static). ``EF`` is the out-of-balance ratio ‖R_f‖/‖R_c‖: of the converged Newton
iterate in implicit rows, of the residual averaged over the row's macro steps in explicit ones
(``fem/explicit.py``: an instantaneous residual would report each REV's stress fluctuation as
imbalance). The jitter columns are the explicit scheme's too (``explicit._RowTally.jitter``;
0 in implicit rows, absent from files written before them): the share of Gauss points whose
strain increment reverses between macro steps, the RMS of the instantaneous out-of-balance
ratio, the REV calls' mean DEM steps and their share at one step.

Decision: the rows and the latest checkpoint are kept in memory and the whole file is written
under a temporary name, flushed to disk and renamed over the old one (SPEC §7: temp file +
rename) at most every ``fem.checkpoint_every`` seconds (default 60; 0: after every row) and at
the end, both schemes. A SIGKILL at any instant, in the middle of a write included, therefore
leaves the previous complete file — rows and checkpoint of one and the same state — and a
reader never sees a half-written one; it loses at most ``checkpoint_every`` seconds of work,
which ``--resume`` redoes to the same bits. Writing less often is what keeps the cost bounded:
a write rewrites every row and every REV state (35 kB per REV: 28 MB for the 800 of a 10 × 20
mesh), so writing after every step cost rows × states. The implicit scheme takes the
checkpoint of every converged step in memory (a Ctrl-C or a stop keeps every step); the
explicit one only when it writes (its rows are cheap, a checkpoint is not).
``wall_time``, ``material_time`` (DEM), ``fe_time`` and ``io_time`` split the cost; ``io_time``
of row k is the write that followed it (0 for a row kept in memory), known only once written,
so it reaches the file with the next write (the final write's own time is in no row).

Root attributes ``status`` (running, completed, min_step_reached, unstable, interrupted, error:
``femdem_cli/status.py``) and ``status_cause`` say how it ended; a file that says ``running``
while no live run holds its lock (``io/locks.py``) was left by a killed run and is reported as
``interrupted``. The XDMF sidecar (fem_<name>.xdmf + fem_<name>.xdmf.h5, ``io/xdmf.py``) lets
ParaView show the mesh and fields.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from femdem_cli.errors import InputError
from femdem_cli import interrupts
from femdem_cli.io.h5 import (checked, create_in_memory, dataset, open_result, reading, save,
                              write_provenance)
from femdem_cli.io.locks import describe, holder
from femdem_cli.io.validate import check_fem

KIND = "fem_biaxial"
STEP_KEYS = ("axial_strain", "q_over_p", "volumetric_strain", "top_force", "iterations",
             "step_size", "ED", "EF", "wall_time", "dem_steps", "step_cuts", "material_time",
             "fe_time", "io_time", "dem_not_equilibrium", "kinetic_ratio", "macro_steps",
             "sign_flip_share", "EF_instant_rms", "dem_steps_per_call", "one_step_call_share")
# the lazy REVs' row figures (``coupling/lazy.LazyLaw.row_scalars``): written only by a run
# that has them, so every other file keeps its layout
LAZY_KEYS = ("lazy_share", "lazy_error_max", "lazy_error_mean", "lazy_checks",
             "lazy_operators", "shard_imbalance")
FIELD_KEYS = ("displacement", "gp_stress", "gp_dev_strain", "gp_cn", "gp_localisation")
# written only when a run gives them (the second gradient's: fem/second_gradient.gauss_fields)
OPTIONAL_FIELD_KEYS = ("gp_sg_v", "gp_sg_tau", "gp_sg_misfit")
MESH_KEYS = ("nodes", "elements", "gauss_points")
_STR = h5py.string_dtype("utf-8")


class FemWriter:
    """The run's rows and latest checkpoint in memory, written out whole at each checkpoint
    the runner asks for and at the end."""

    def __init__(self, path: Path, config_text: str, *, nodes: np.ndarray, elements: np.ndarray,
                 gauss_points: np.ndarray, element_rev: np.ndarray, seed: int | None = None):
        self.path = Path(path)
        self.config_text, self.seed = config_text, seed
        self.mesh = {"nodes": np.asarray(nodes), "elements": np.asarray(elements),
                     "gauss_points": np.asarray(gauss_points)}
        self.element_rev = np.asarray(element_rev, dtype=object)
        self.rows: dict[str, list] = {k: [] for k in STEP_KEYS + FIELD_KEYS}
        self.checkpoint: dict = {}
        self.attrs: dict = {"status": "running", "status_cause": ""}
        self.provenance: dict | None = None
        self.ck_rows = 0        # rows the checkpoint in memory belongs to

    @classmethod
    def resume(cls, path: Path) -> tuple["FemWriter", dict]:
        """Reload a file's rows and checkpoint to continue it (the rows written after the
        checkpoint, if any, are not kept: there are none, both are written together)."""
        res = read_fem(path)
        self = cls(path, str(res.attrs.get("config", "")), nodes=res.mesh["nodes"],
                   elements=res.mesh["elements"], gauss_points=res.mesh["gauss_points"],
                   element_rev=res.mesh["element_rev"])
        self.provenance = {k: v for k, v in res.attrs.items()
                           if k not in ("status", "status_cause")}
        for k in STEP_KEYS:
            self.rows[k] = list(res.steps.get(k, np.zeros(res.n_steps)))
        for k in LAZY_KEYS:
            if k in res.steps:
                self.rows[k] = list(res.steps[k])
        for k in FIELD_KEYS:
            self.rows[k] = list(res.fields[k])
        for k in OPTIONAL_FIELD_KEYS:
            if k in res.fields:
                self.rows[k] = list(res.fields[k])
        ck = read_checkpoint(path)
        self.checkpoint, self.ck_rows = ck, self.n_rows
        return self, ck

    @property
    def n_rows(self) -> int:
        return len(self.rows["axial_strain"])

    def append(self, scalars: dict, fields: dict, checkpoint: dict | None,
               write: bool = True) -> float:
        """Add one row and the checkpoint of the same state; write the file when ``write``.
        Returns the seconds the write took (the row's io_time; 0 when nothing was written).
        Without a checkpoint the row is only kept in memory (the explicit scheme takes one
        only when it writes); the next write takes it along. A checkpoint kept without a
        write is copied: the file may be written from it much later."""
        for k in STEP_KEYS:
            self.rows[k].append(float(scalars.get(k, 0.0)))
        for k in LAZY_KEYS:
            if k in scalars or k in self.rows:
                # row 0 (before any call) has none: NaN
                self.rows.setdefault(k, [np.nan] * (self.n_rows - 1)).append(
                    float(scalars.get(k, np.nan)))
        for k in FIELD_KEYS:
            self.rows[k].append(np.asarray(fields[k], dtype=float))
        for k in OPTIONAL_FIELD_KEYS:
            if k in fields:
                self.rows.setdefault(k, []).append(np.asarray(fields[k], dtype=float))
        if checkpoint is None:
            return 0.0
        if not write:
            self.checkpoint = {k: np.array(v, copy=True) for k, v in checkpoint.items()}
            self.ck_rows = self.n_rows
            return 0.0
        self.checkpoint, self.ck_rows = checkpoint, self.n_rows
        t0 = time.perf_counter()
        self.write()
        dt = time.perf_counter() - t0
        self.rows["io_time"][-1] = dt
        return dt

    def finish(self, status: str, cause: str = "", *, to_checkpoint: bool = False,
               **attrs) -> None:
        """Write the final file. ``to_checkpoint``: only the rows the last checkpoint belongs
        to (a run interrupted between checkpoints: what it did since is redone on --resume)."""
        self.attrs.update(attrs)
        self.attrs["status"], self.attrs["status_cause"] = status, cause
        self.write(self.ck_rows if to_checkpoint else None)

    def write(self, upto: int | None = None) -> None:
        """The whole file under a temporary name, every dataset with its CRC-32 (``io/h5.py``),
        flushed to disk, then renamed over the old one. Built in memory first, so a full
        disk is a :class:`~femdem_cli.io.disk.DiskFull` and leaves no temporary file (the old
        file stays); no signal cuts the write and the rename apart."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        f = create_in_memory(tmp)
        try:
            if self.provenance is None:
                write_provenance(f, KIND, self.config_text, self.seed)
                self.provenance = dict(f.attrs)
            else:
                for k, v in self.provenance.items():
                    f.attrs[k] = v
            for k, v in self.attrs.items():
                f.attrs[k] = v
            g = f.create_group("mesh")
            for k, v in self.mesh.items():
                dataset(g, k, v)
            g.create_dataset("element_rev", data=self.element_rev, dtype=_STR)
            lazy = tuple(k for k in LAZY_KEYS if k in self.rows)
            optional = tuple(k for k in OPTIONAL_FIELD_KEYS if k in self.rows)
            for grp, keys in (("steps", STEP_KEYS + lazy), ("fields", FIELD_KEYS + optional)):
                g = f.create_group(grp)
                for k in keys:
                    a = np.asarray(self.rows[k][:upto], dtype=float)
                    dataset(g, k, a, maxshape=(None,) + a.shape[1:], chunks=True)
            g = f.create_group("checkpoint")
            for k, v in self.checkpoint.items():
                dataset(g, k, np.asarray(v))
        except BaseException:
            f.close()
            raise
        with interrupts.deferred():
            save(f, tmp)
            os.replace(tmp, self.path)


@dataclass
class FemResult:
    path: Path
    status: str
    cause: str
    attrs: dict
    mesh: dict
    steps: dict
    fields: dict

    @property
    def n_steps(self) -> int:
        return len(self.steps["axial_strain"])


def read_fem(path: Path | str, fields: bool = True) -> FemResult:
    """Read a fem_biaxial file; InputError (one line) if it is missing, foreign or truncated.

    A file that says ``running`` is reported as such only while its run is alive; otherwise
    its status reads ``interrupted`` and the cause says that ``--resume`` continues it.
    """
    path = Path(path)
    with open_result(path, KIND) as f, reading(path, "it"):
        check_fem(f, path)
        try:
            mesh = {k: checked(f["mesh"][k], path) for k in MESH_KEYS}
            mesh["element_rev"] = np.array([s.decode() if isinstance(s, bytes) else s
                                            for s in f["mesh/element_rev"][()]], dtype=object)
            steps = {k: checked(f["steps"][k], path) for k in f["steps"]}
            flds = {k: checked(f["fields"][k], path) for k in f["fields"]} if fields else {}
        except (KeyError, OSError) as exc:
            raise InputError(f"{path}: truncated fem_biaxial file, missing {exc}")
        lengths = {len(v) for v in steps.values()} | {len(v) for v in flds.values()}
        if "axial_strain" not in steps or len(lengths) != 1:
            raise InputError(f"{path}: truncated fem_biaxial file (steps and fields disagree)")
        attrs = dict(f.attrs)
    status, cause = str(attrs.get("status")), str(attrs.get("status_cause", ""))
    if status == "running":
        live = holder(path) or holder(_final_of(path))
        if live:
            cause = f"being written by {describe(live)}"
        else:
            status = "interrupted"
            cause = (f"its run stopped without closing it (killed?) after "
                     f"{len(steps['axial_strain']) - 1} steps; --resume continues it")
    return FemResult(path, status, cause, attrs, mesh, steps, flds)


def _final_of(path: Path) -> Path:
    """The result a partial file will become (its lock is taken on that name)."""
    return path.with_name(path.name[:-5]) if path.name.endswith(".part") else path


def read_checkpoint(path: Path | str) -> dict:
    with open_result(path, KIND) as f, reading(path, "its checkpoint"):
        if "checkpoint" not in f or not len(f["checkpoint"]):
            raise InputError(f"{path}: has no checkpoint to resume from")
        out = {}
        f["checkpoint"].visititems(
            lambda k, v: out.__setitem__(k, checked(v, path)) if isinstance(v, h5py.Dataset) else None)
        return out

