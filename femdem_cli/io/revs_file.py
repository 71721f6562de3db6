"""revs.h5 and selected.h5: REV groups, the summary table and Table III.

Layout (schema femdem/1): ``/revs/<name>/`` with datasets ``radius (n)``, ``position (n,2)``
(reduced coordinates), ``cell (2,2)``, ``velocity (n,2)``, ``spin (n)``, the neighbour pairs
``pair_i, pair_j, pair_ft`` (tangential-force history), optional ``stages/<stage>/{position,
cell}``; attributes ``pf, cn, rs, stress (2,2), rattlers, friction, kn, kt, damping, density,
pressure, seed_index, equilibrium_reached`` and the preparation counts. ``/summary`` is a table
of ``id, pf, cn, rs, equilibrium``. selected.h5 adds ``/table3`` and names its groups by label.
revs.h5 also has ``/failures/<id>`` (attribute ``error``) for each REV whose preparation failed.

A revs.h5 is written REV by REV as each finishes (root ``status`` ``running``); ``/summary`` is
written last, from the groups in name order, so a resumed file equals an uninterrupted one.
Each group is written under a temporary name and renamed when complete (:data:`TMP`), so a group
with a final name is a whole REV.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from femdem_cli.dem.state import DemParams, RevState
from femdem_cli.errors import InputError
from femdem_cli.io.h5 import dataset, open_result, reading
from femdem_cli.io.schema import TMP, attr_text

INCOMPLETE = ("running", "interrupted", "error")  # statuses of a file still to be finished

REV_ATTRS = ("pf", "cn", "rs", "rattlers", "friction", "kn", "kt", "damping", "density",
             "pressure")

SUMMARY_DTYPE = np.dtype([("id", "S32"), ("pf", "f8"), ("cn", "f8"), ("rs", "f8"),
                          ("equilibrium", "?")])


def write_rev(parent: h5py.Group, name: str, state: RevState, attrs: dict,
              stages: dict | None = None) -> h5py.Group:
    tmp = TMP + name
    if tmp in parent:
        del parent[tmp]
    g = parent.create_group(tmp)
    for k, arr in state.to_arrays().items():
        dataset(g, k, arr)
    for k, val in attrs.items():
        g.attrs[k] = val
    for stage, (pos, cell) in (stages or {}).items():
        sg = g.create_group(f"stages/{stage}")
        dataset(sg, "position", pos)
        dataset(sg, "cell", cell)
    parent.move(tmp, name)
    return parent[name]


def drop_unfinished(parent: h5py.Group) -> None:
    """Remove groups a killed run left half written."""
    for name in [n for n in parent if n.startswith(TMP)]:
        del parent[name]


def read_rev(g: h5py.Group) -> RevState:
    try:
        return RevState.from_arrays({k: g[k][()] for k in g.keys() if isinstance(g[k], h5py.Dataset)})
    except KeyError as exc:
        raise InputError(f"{g.file.filename}: REV group {g.name} is incomplete (missing {exc})")


def material_of(g: h5py.Group) -> DemParams:
    a = g.attrs
    need = ("kn", "kt", "friction", "damping", "density", "pressure")
    missing = [k for k in need if k not in a]
    if missing:
        raise InputError(f"{g.file.filename}: REV group {g.name} lacks attribute "
                         f"{', '.join(missing)}")
    return DemParams(**{k: float(a[k]) for k in need})


def write_summary(f: h5py.File, rows: list[tuple]) -> None:
    dataset(f, "summary", np.array(rows, dtype=SUMMARY_DTYPE))


def _status(f: h5py.File) -> str:
    return attr_text(f.attrs.get("status", ""))


def read_summary(f: h5py.File) -> np.ndarray:
    if "summary" not in f:
        if _status(f) in INCOMPLETE:  # written at the end: a killed or running population
            raise InputError(f"{f.filename}: is unfinished (status {_status(f)}), so it has no "
                             "/summary yet; continue it with `femdem generate-revs ... --resume`")
        raise InputError(f"{f.filename}: has no /summary table (truncated file?)")
    return f["summary"][()]


def rev_names(f: h5py.File) -> list[str]:
    if "revs" not in f:
        raise InputError(f"{f.filename}: has no /revs group (truncated file?)")
    return [n for n in f["revs"].keys() if not n.startswith(TMP)]


def check_complete(f: h5py.File) -> None:
    """Refuse a population still being written or left unfinished (select, tests need it whole)."""
    status = _status(f)
    if status in INCOMPLETE:
        raise InputError(f"{f.filename}: is unfinished (status {status}); continue it with "
                         "`femdem generate-revs ... --resume` first")


def load_revs(path: Path | str, labels: list[str] | None = None) -> list[tuple[str, RevState, DemParams, dict]]:
    """Read the named REVs (all when labels is None) from a revs.h5 or selected.h5 file.

    Returns (name, state, material, attrs) per REV; an unknown label is an InputError naming it.
    """
    with open_result(path, ("revs", "selected")) as f, reading(path, "its REVs"):
        check_complete(f)
        names = rev_names(f)
        wanted = names if labels is None else list(labels)
        missing = [lab for lab in wanted if lab not in names]
        if missing:
            raise InputError(f"{path}: no REV labelled {', '.join(missing)} "
                             f"(the file has {', '.join(names)})")
        out = []
        for name in wanted:
            g = f["revs"][name]
            out.append((name, read_rev(g), material_of(g), dict(g.attrs)))
        return out
