"""What the physics needs of the arrays in a result file, checked on reading (before any kernel).

Every reader of the small kinds (revs, selected, dem_biaxial) goes through
:func:`femdem_cli.io.h5.open_result`, which calls :func:`check_declared_sizes` on every file
(before a byte of data is read) and :func:`check_file` on the small kinds once their checksums
have been verified. A value a kernel cannot use is a one-line :class:`InputError` (exit 2) that
names the file, the dataset (or ``group@attribute``) and what is wrong, e.g.
``revs.h5: /revs/CN-A/radius: must be > 0 (entry 3 is 0)``.

The rules (docs/cli.md, "Input data"):

* shapes: per REV of n disks ``radius (n)``, ``position, velocity (n,2)``, ``spin (n)``,
  ``cell (2,2)``, pairs ``pair_i, pair_j, pair_ft (m)``, Gear derivatives ``acc, jerk (n,2)``,
  ``wacc, wjerk (n)``, stages ``position (n,2), cell (2,2)``; per DEM test every curve ``(k)``
  with one k, ``stress (k,2,2)``, k >= 1;
* every float finite and below :data:`MAX_ABS` in magnitude (a square or a product of three
  such numbers still fits a float64, so no energy or force overflows to inf);
* radii > 0, and a diameter below the cell's smallest height (a disk wider than its periodic
  cell would touch its own image); the cell invertible with det > 0; reduced positions in
  [-1, 2] (the kernels keep them in [0, 1); one cell of margin each side);
* pair indices integers in [0, n), never a disk paired with itself;
* material attributes kn > 0, kt >= 0 (the config allows kt_over_kn = 0), friction >= 0,
  0 <= damping < 1, density > 0, pressure > 0; the REV's stress (2,2) finite.

:func:`check_fem` is the same for fem_biaxial files, for their reader to call.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from femdem_cli.errors import InputError
from femdem_cli.io.schema import TMP  # a group being written: not read, not checked

MAX_ABS = 1e100
# a dataset may declare at most this many times the bytes it really occupies in the file,
# plus SLACK (ours are stored uncompressed, so a whole dataset occupies what it declares; the
# factor leaves room for a compressed one written by other tools)
DECLARED_RATIO = 64
SLACK = 2**20
POSITION_RANGE = (-1.0, 2.0)


def _bad(path, name: str, what: str) -> InputError:
    return InputError(f"{path}: {name}: {what}")


# ------------------------------------------------------------------ sizes, before any reading
def declared_bytes(ds: h5py.Dataset) -> int:
    count = int(np.prod(ds.shape, dtype=object)) if ds.shape else 1
    return count * ds.dtype.itemsize


def check_declared_sizes(f: h5py.File, path: Path | str) -> None:
    """Refuse a dataset that declares far more data than the file holds (a crafted 76 kB file
    whose radius declares 1e13 entries would otherwise be allocated: gigabytes, then "out of
    memory"). Reads metadata only."""
    try:
        file_size = os.path.getsize(path)
    except OSError:
        file_size = 0

    def visit(name, obj):
        if not isinstance(obj, h5py.Dataset):
            return
        want = declared_bytes(obj)
        if want <= SLACK:
            return
        stored = obj.id.get_storage_size()
        if want > DECLARED_RATIO * min(stored, file_size) + SLACK:
            raise _bad(path, obj.name, f"declares {want:.3g} bytes ({obj.shape} of "
                                       f"{obj.dtype}) but the file stores {stored:.3g} bytes of "
                                       f"it ({file_size} bytes in all): damaged or crafted file")

    f.visititems(visit)


# ------------------------------------------------------------------ value checks
def _array(ds, path, name, *, kind="f", shape=None, dtype_name="float"):
    a = np.asarray(ds[()] if isinstance(ds, h5py.Dataset) else ds)
    if a.dtype.kind not in (("f", "i", "u") if kind == "f" else ("i", "u")):
        raise _bad(path, name, f"holds {a.dtype} values, expected {dtype_name} numbers")
    if shape is not None:
        ok = a.ndim == len(shape) and all(w is None or w == s for w, s in zip(shape, a.shape))
        if not ok:
            want = "(" + ", ".join("any" if w is None else str(w) for w in shape) + ")"
            raise _bad(path, name, f"has shape {a.shape}, expected {want}")
    if kind == "f":
        _finite(a, path, name)
    return a


def _first(mask: np.ndarray) -> str:
    idx = np.argwhere(mask)[0]
    return ",".join(map(str, idx)) if len(idx) else ""


def _finite(a: np.ndarray, path, name) -> None:
    a = np.asarray(a, dtype=np.float64)
    bad = ~np.isfinite(a)
    if bad.any():
        value = a[tuple(np.argwhere(bad)[0])]
        raise _bad(path, name, f"must be finite (entry {_first(bad)} is {value})")
    big = np.abs(a) > MAX_ABS
    if big.any():
        raise _bad(path, name, f"must be below {MAX_ABS:g} in magnitude (entry {_first(big)} is "
                               f"{a[tuple(np.argwhere(big)[0])]:g})")


def _positive(a, path, name, strict=True) -> None:
    bad = (a <= 0) if strict else (a < 0)
    if np.any(bad):
        sign = "> 0" if strict else ">= 0"
        val = np.asarray(a)[tuple(np.argwhere(np.atleast_1d(bad))[0])] if np.ndim(a) else a
        where = f"entry {_first(np.atleast_1d(bad))} is " if np.ndim(a) else ""
        raise _bad(path, name, f"must be {sign} ({where}{float(val):g})")


def _cell(a, path, name) -> float:
    det = float(a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0])
    if not det > 0:
        raise _bad(path, name, f"must be an invertible cell with det > 0 (det is {det:g})")
    # the cell's heights: det over the length of each of its column vectors
    return det / max(float(np.hypot(*a[:, 0])), float(np.hypot(*a[:, 1])))


MATERIAL = {"kn": (True, None), "kt": (False, None), "friction": (False, None),
            "damping": (False, 1.0), "density": (True, None), "pressure": (True, None)}


def check_rev(g: h5py.Group, path) -> None:
    """One REV group of a revs.h5 / selected.h5."""
    def ds(k):
        return g[k] if k in g and isinstance(g[k], h5py.Dataset) else None

    if ds("radius") is None:
        return  # read_rev names what is missing
    n_name = f"{g.name}/radius"
    r = _array(g["radius"], path, n_name, shape=(None,))
    n = len(r)
    if n == 0:
        raise _bad(path, n_name, "holds no disk")
    _positive(r, path, n_name)
    height = None
    if ds("cell") is not None:
        name = f"{g.name}/cell"
        height = _cell(_array(g["cell"], path, name, shape=(2, 2)), path, name)
        if 2 * float(r.max()) >= height:
            raise _bad(path, n_name, f"a diameter ({2 * float(r.max()):g}) must be below the "
                                     f"cell's smallest height ({height:g})")
    for k, shape in (("position", (n, 2)), ("velocity", (n, 2)), ("spin", (n,)),
                     ("acc", (n, 2)), ("jerk", (n, 2)), ("wacc", (n,)), ("wjerk", (n,))):
        if ds(k) is not None:
            a = _array(g[k], path, f"{g.name}/{k}", shape=shape)
            if k == "position":
                _in_range(a, path, f"{g.name}/{k}")
    pair = {k: g[k] for k in ("pair_i", "pair_j", "pair_ft") if ds(k) is not None}
    if pair:
        m = len(pair.get("pair_i", pair.get("pair_j", pair.get("pair_ft"))))
        idx = {}
        for k in ("pair_i", "pair_j"):
            if k in pair:
                a = _array(pair[k], path, f"{g.name}/{k}", kind="i", shape=(m,),
                           dtype_name="integer")
                out = (a < 0) | (a >= n)
                if out.any():
                    raise _bad(path, f"{g.name}/{k}", f"must index a disk in [0, {n}) (entry "
                                                      f"{_first(out)} is {a[out][0]})")
                idx[k] = a
        if len(idx) == 2:
            same = idx["pair_i"] == idx["pair_j"]
            if same.any():
                raise _bad(path, f"{g.name}/pair_j", f"pairs a disk with itself (entry "
                                                     f"{_first(same)})")
        if "pair_ft" in pair:
            _array(pair["pair_ft"], path, f"{g.name}/pair_ft", shape=(m,))
    if "stages" in g:
        for stage in g["stages"]:
            sg = g["stages"][stage]
            if "position" in sg:
                _in_range(_array(sg["position"], path, f"{sg.name}/position", shape=(n, 2)),
                          path, f"{sg.name}/position")
            if "cell" in sg:
                _cell(_array(sg["cell"], path, f"{sg.name}/cell", shape=(2, 2)), path,
                      f"{sg.name}/cell")
    _material(g, path)


def _in_range(a, path, name) -> None:
    lo, hi = POSITION_RANGE
    bad = (a < lo) | (a > hi)
    if bad.any():
        raise _bad(path, name, f"reduced coordinates must lie in [{lo:g}, {hi:g}] (entry "
                               f"{_first(bad)} is {a[bad][0]:g})")


def _material(g: h5py.Group, path) -> None:
    for k, (strict, upper) in MATERIAL.items():
        if k not in g.attrs:
            continue
        name = f"{g.name}@{k}"
        v = np.asarray(g.attrs[k])
        if v.dtype.kind not in "fiu" or v.size != 1:
            raise _bad(path, name, f"must be one number (it is {v!r})")
        v = float(v.reshape(()))
        _finite(np.asarray(v), path, name)
        _positive(v, path, name, strict=strict)
        if upper is not None and v >= upper:
            raise _bad(path, name, f"must be below {upper:g} ({v:g})")
    if "stress" in g.attrs:
        _array(g.attrs["stress"], path, f"{g.name}@stress", shape=(2, 2))


DEM_CURVES = ("axial_strain", "q_over_p", "volumetric_strain", "pf", "cn", "sliding_fraction",
              "kinetic_energy")


def check_dem_run(g: h5py.Group, path) -> None:
    """One test of a dem_biaxial.h5 (``/runs/<label>``)."""
    k = None
    for name in DEM_CURVES:
        if name in g:
            a = _array(g[name], path, f"{g[name].name}", shape=(None,) if k is None else (k,))
            k = len(a) if k is None else k
    if k == 0:
        raise _bad(path, f"{g.name}/axial_strain", "holds no sample")
    if "stress" in g:
        _array(g["stress"], path, f"{g.name}/stress", shape=(k, 2, 2))


def _table(f, name, path, columns) -> None:
    if name not in f or not isinstance(f[name], h5py.Dataset):
        return
    t = f[name][()]
    if t.dtype.names is None or t.ndim != 1:
        raise _bad(path, f"/{name}", f"is not a table (dtype {t.dtype}, shape {t.shape})")
    for c in columns:
        if c in t.dtype.names:
            _finite(t[c], path, f"/{name} column {c}")


def check_file(f: h5py.File, path, kind: str) -> None:
    """Every array of a small result file that a command uses (see the module docstring)."""
    if kind in ("revs", "selected"):
        if "revs" in f:
            for name in f["revs"]:
                if not name.startswith(TMP) and isinstance(f["revs"][name], h5py.Group):
                    check_rev(f["revs"][name], path)
        _table(f, "summary", path, ("pf", "cn", "rs"))
        _table(f, "table3", path, ("pf", "cn", "rs"))
    elif kind == "dem_biaxial":
        if "runs" in f:
            for name in f["runs"]:
                if not name.startswith(TMP) and isinstance(f["runs"][name], h5py.Group):
                    check_dem_run(f["runs"][name], path)


FEM_STEPS_FINITE = ("axial_strain", "q_over_p", "volumetric_strain", "top_force")


def check_fem(f: h5py.File, path) -> None:
    """For the fem_biaxial reader (``io/fem_file.read_fem``) to call on an open file: the
    mesh's nodes (nn,2) finite, its elements (ne,8) integer node indices in [0, nn), and the
    steps' strain, stress and force columns finite with one length. (Declared sizes are
    already checked by ``open_result``.)"""
    if "mesh" in f:
        m = f["mesh"]
        nn = None
        if "nodes" in m:
            nn = len(_array(m["nodes"], path, "/mesh/nodes", shape=(None, 2)))
        if "elements" in m:
            e = _array(m["elements"], path, "/mesh/elements", kind="i", shape=(None, 8),
                       dtype_name="integer")
            if nn is not None and e.size and (e.min() < 0 or e.max() >= nn):
                raise _bad(path, "/mesh/elements", f"must index nodes in [0, {nn})")
    if "steps" in f:
        k = None
        for name in FEM_STEPS_FINITE:
            if name in f["steps"]:
                a = _array(f["steps"][name], path, f"/steps/{name}",
                           shape=(None,) if k is None else (k,))
                k = len(a)
