"""Figures and tables from result files only (plots never rerun physics).

:func:`plot_files` reads each file's root attribute ``kind`` and hands the file to the plotter
registered for it in :data:`PLOTTERS`. A plotter is ``fn(path, **options) -> [(name, item)]``
where an item is a matplotlib Figure (saved as ``<stem>_<name>.<fmt>``) or a text table (written
as ``<stem>_<name>``, the name carrying its extension); it ignores options it does not know.
Adding a kind is one module and one line in :data:`PLOTTERS`.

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
from femdem_cli.io.h5 import KINDS, open_result, reading
from femdem_cli.plots import style
from femdem_cli.plots.dem_biaxial import plot_dem_biaxial
from femdem_cli.plots.fem_biaxial import plot_fem_biaxial
from femdem_cli.plots.revs import plot_revs

PLOTTERS: dict[str, Callable] = {
    "revs": plot_revs,
    "selected": plot_revs,
    "dem_biaxial": plot_dem_biaxial,
    "fem_biaxial": plot_fem_biaxial,
}


def kind_of(path: Path) -> str:
    with open_result(path, KINDS) as f:  # missing, truncated, foreign: one-line InputError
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
    ``options`` go to the plotters (e.g. ``revs=["003"]``: the REVs of a revs.h5 to picture).
    """
    if fmt not in style.FORMATS:
        raise InputError(f"unknown figure format {fmt!r} (choose from {', '.join(style.FORMATS)})")
    paths = [Path(p) for p in paths]
    kinds = dict(zip(paths, [kind_of(p) for p in paths]))  # every input checked first
    paths = _unique(paths)
    kinds = [kinds[p] for p in paths]
    out_dir = Path(out_dir)
    _out_folder(out_dir)
    written = []
    for path, kind, stem in zip(paths, kinds, stems(paths)):
        with reading(path, "its results"):
            items = PLOTTERS[kind](path, **options)
        for name, item in items:
            target = out_dir / (f"{stem}_{name}.{fmt}" if isinstance(item, Figure) else f"{stem}_{name}")
            _save(target, item, fmt)
            written.append(target)
    return written
