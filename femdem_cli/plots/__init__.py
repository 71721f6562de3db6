"""Figures and tables from result files only (plots never rerun physics); the numbers the
tables report are measured by :mod:`femdem_cli.analysis`, plots/ only draws and lays them out.

:func:`plot_files` reads each file's root attribute ``kind`` and hands the file to the plotter
registered for it in :data:`PLOTTERS`. A plotter is ``fn(path, **options) -> [(name, item)]``
where an item is a matplotlib Figure (saved as ``<stem>_<name>.<fmt>``) or a text table (written
as ``<stem>_<name>``, the name carrying its extension); it ignores options it does not know.
Adding a kind is one module and one line in :data:`PLOTTERS` (and one in :data:`CHECKS` where
only reading the file finds what is wrong with it).

Given several files, :func:`femdem_cli.plots.compare.compare_items` then draws the figures and
tables across them, after every per-file one, named without a stem: ``compare_fig6_<label>``
(FEM×DEM against pure DEM), ``compare_fig7_homogeneous``, ``compare_fig8_patterns`` (the
strong/weak layouts), ``compare_fig9-12_<stem>`` (an
inhomogeneous run with its homogeneous counterparts and its maps), ``compare_table6.md/.csv``
and ``compare_schemes_<stem>`` / ``compare_schemes.md/.csv`` (one specimen run with both
schemes), ``compare_meshes_<stem>`` / ``compare_meshes.md/.csv`` (one FEM×DEM specimen on
several meshes), ``compare_revsets_<stem>`` / ``compare_revsets.md/.csv`` (REVs drawn from sets
of different sizes) and ``compare_regularisation_<stem>`` / ``compare_regularisation.md/.csv``
(one specimen on several meshes with and without ``fem.regularisation: second_gradient``: the
ε_d profile across the band per mesh and the band's width against the element size,
:mod:`.regularisation`); see :mod:`.compare` for when each is drawn. A fem_biaxial file of a
second-gradient run also gets ``<stem>_regularisation`` (v, |τ| and |v − ∇u| on the mesh,
:mod:`.second_gradient`). A sweep.h5 gives ``<stem>_pareto``, ``_failures``,
``_curves`` and ``_table.md/.csv`` (:mod:`.sweep`).

``<stem>`` is the file's stem, lengthened by its parent folders where two inputs share a stem
(``a/x.h5 b/x.h5`` give ``a_x_*`` and ``b_x_*``), so no input's figures replace another's. Each
figure is written under a temporary name and renamed, so an interrupted plot leaves whole files.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

from matplotlib.figure import Figure

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import open_result, reading
from femdem_cli.io.dem_biaxial_file import read_runs
from femdem_cli.io.fem_file import read_fem
from femdem_cli.io.schema import RESULT_KINDS
from femdem_cli.io.sweep_file import read_sweep
from femdem_cli.plots import style
from femdem_cli.plots.compare import compare_items
from femdem_cli.plots.dem_biaxial import plot_dem_biaxial
from femdem_cli.plots.fem_biaxial import plot_fem_biaxial
from femdem_cli.plots.revs import plot_revs
from femdem_cli.plots.sweep import plot_sweep

SIDECAR = ".xdmf.h5"
PLOTTERS: dict[str, Callable] = {
    "revs": plot_revs,
    "selected": plot_revs,
    "dem_biaxial": plot_dem_biaxial,
    "fem_biaxial": plot_fem_biaxial,
    "sweep": plot_sweep,
}
# reads that find what the kind alone does not (a sweep without its summary yet, a truncated
# run) before anything is drawn; each raises a one-line InputError naming the file
CHECKS: dict[str, Callable] = {
    "dem_biaxial": read_runs,
    "fem_biaxial": lambda path: read_fem(path, fields=False),
    "sweep": read_sweep,
}


def kind_of(path: Path) -> str:
    with open_result(path, RESULT_KINDS) as f:  # missing, truncated, foreign: one-line InputError
        kind = str(f.attrs["kind"])
    if kind not in PLOTTERS:
        raise InputError(f"{path}: no figures for a {kind!r} file yet "
                         f"(plot knows {', '.join(sorted(PLOTTERS))})")
    return kind


def stems(paths: list[Path]) -> list[str]:
    """A distinct name per input: the stem, with as many parent folders as it takes."""
    full = [Path(os.path.abspath(p)).with_suffix("").parts for p in paths]
    for depth in range(1, max(len(f) for f in full) + 1):
        names = ["_".join(f[-depth:]).lstrip("_/") or "root" for f in full]
        if len(set(names)) == len(names):
            return names
    return [f"{i}_{p.stem}" for i, p in enumerate(paths)]  # pragma: no cover - same paths


def _unique(paths: list[Path]) -> list[Path]:
    """The inputs, each file once (the same file named twice is drawn once)."""
    out: list[Path] = []
    for p in paths:
        if not any(os.path.samefile(p, q) for q in out):
            out.append(p)
    return out


def _out_folder(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: is a file; --out of plot names a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{out_dir}: cannot create the folder: {exc.strerror or exc}")
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise InputError(f"{out_dir}: cannot write in it (permission denied)")


def _save(target: Path, item, fmt: str) -> None:
    tmp = target.with_name(target.name + ".part")
    if isinstance(item, Figure):
        item.savefig(tmp, format=fmt, dpi=style.DPI)
    else:
        tmp.write_text(item)
    os.replace(tmp, target)


def plot_files(paths, out_dir, fmt: str = "png", **options) -> list[Path]:
    """Draw every figure and table of each file into ``out_dir``; returns the files written.

    Every input is checked before anything is drawn, so a bad file in the list costs nothing.
    ``options`` go to the plotters (e.g. ``revs=["003"]``: the REVs of a revs.h5 to picture;
    ``warn``: told each pair of inputs not compared because their REVs differ).
    """
    if fmt not in style.FORMATS:
        raise InputError(f"unknown figure format {fmt!r} (choose from {', '.join(style.FORMATS)})")
    given = [Path(p) for p in paths]
    # an XDMF's data file (fem_x.xdmf.h5) sits beside its result: `plot results/*.h5` skips it
    paths = [p for p in given if not p.name.endswith(SIDECAR)] or given
    kinds = dict(zip(paths, [kind_of(p) for p in paths]))  # every input checked first
    paths = _unique(paths)
    kinds = [kinds[p] for p in paths]
    for path, kind in zip(paths, kinds):
        if kind in CHECKS:
            CHECKS[kind](path)
    out_dir = Path(out_dir)
    _out_folder(out_dir)
    names = stems(paths)
    written = []

    def save(items, prefix: str) -> None:
        for name, item in items:
            target = out_dir / (f"{prefix}{name}.{fmt}" if isinstance(item, Figure)
                                else f"{prefix}{name}")
            _save(target, item, fmt)
            written.append(target)

    for path, kind, stem in zip(paths, kinds, names):
        with reading(path, "its results"):
            save(PLOTTERS[kind](path, **options), f"{stem}_")
    if len(paths) > 1:
        save(compare_items(list(zip(paths, kinds, names)), **options), "")
    return written
