"""dem_biaxial.h5: one group per REV tested.

Layout (schema femdem/1, kind ``dem_biaxial``): ``/runs/<label>/`` with datasets
``axial_strain, q_over_p, volumetric_strain (k)``, ``stress (k,2,2)``, ``pf, cn,
sliding_fraction, kinetic_energy (k)``; attributes ``peak_q, strain_at_peak, residual_q,
wall_time, dem_steps, lateral_error_max, lateral_error_mean, shear_error_max,
shear_error_mean, status, cause, rank`` (strong/weak) and the REV's ``rev_pf, rev_cn, rev_rs``. ``/summary`` is a table of label, peak, strain at
peak, residual, rank; root attributes ``strong`` and ``weak`` name the extremes by peak.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import dataset, open_result, reading
from femdem_cli.io.schema import TMP, attributes
from femdem_cli.status import spelled

CURVES = ("axial_strain", "q_over_p", "volumetric_strain", "pf", "cn", "sliding_fraction",
          "kinetic_energy")
RUN_ATTRS = ("peak_q", "strain_at_peak", "residual_q", "wall_time", "dem_steps",
             "lateral_error_max", "lateral_error_mean", "shear_error_max", "shear_error_mean",
             "status", "cause", "rank",
             "rev_pf", "rev_cn", "rev_rs")
SUMMARY_DTYPE = np.dtype([("label", "S32"), ("peak_q", "f8"), ("strain_at_peak", "f8"),
                          ("residual_q", "f8"), ("rank", "S8")])


def write_run(parent: h5py.Group, label: str, curves: dict, attrs: dict) -> None:
    tmp = TMP + label
    if tmp in parent:
        del parent[tmp]
    g = parent.create_group(tmp)
    for k in CURVES:
        dataset(g, k, np.asarray(curves[k], dtype=np.float64))
    dataset(g, "stress", np.asarray(curves["stress"], dtype=np.float64))
    for k, v in attrs.items():
        g.attrs[k] = v
    parent.move(tmp, label)


def write_summary(f: h5py.File, runs: list[dict]) -> None:
    rows = [(r["label"].encode(), r["peak_q"], r["strain_at_peak"], r["residual_q"],
             r.get("rank", "").encode()) for r in runs]
    dataset(f, "summary", np.array(rows, dtype=SUMMARY_DTYPE))


def read_runs(path: Path | str) -> list[dict]:
    """Every run of a dem_biaxial.h5: its curves and attributes, in file order."""
    with open_result(path, "dem_biaxial") as f, reading(path, "its runs"):
        if "runs" not in f:
            raise InputError(f"{path}: has no /runs group (truncated file?)")
        out = []
        for label in f["runs"]:
            if label.startswith(TMP):
                continue
            g = f["runs"][label]
            try:
                run = {k: g[k][()] for k in CURVES + ("stress",)}
            except KeyError as exc:
                raise InputError(f"{path}: run {label} is incomplete (missing {exc})")
            run.update(attributes(g.attrs))
            run["label"] = label
            run["status"] = spelled(run.get("status", ""))  # "ok" in files of older versions
            out.append(run)
        return out


def read_ranking(path: Path | str) -> dict:
    """{'strong': label, 'weak': label} from a dem_biaxial.h5."""
    with open_result(path, "dem_biaxial") as f, reading(path, "its ranking"):
        strong, weak = str(f.attrs.get("strong", "")), str(f.attrs.get("weak", ""))
        if not strong or not weak:
            raise InputError(f"{path}: has no strong/weak ranking (no successful run?)")
        return {"strong": strong, "weak": weak}
