"""Figures and tables from result files only (plots never rerun physics).

:func:`plot_files` reads each file's root attribute ``kind`` and hands the file to the plotter
registered for it in :data:`PLOTTERS`. A plotter is ``fn(path, **options) -> [(name, item)]``
where an item is a matplotlib Figure (saved as ``<stem>_<name>.<fmt>``) or a text table (written
as ``<stem>_<name>``, the name carrying its extension); it ignores options it does not know.
Adding a kind is one module and one line in :data:`PLOTTERS`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from matplotlib.figure import Figure

from femdem_cli.errors import InputError
from femdem_cli.io.h5 import KINDS, open_result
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


def plot_files(paths, out_dir, fmt: str = "png", **options) -> list[Path]:
    """Draw every figure and table of each file into ``out_dir``; returns the files written.

    Every input is checked before anything is drawn, so a bad file in the list costs nothing.
    ``options`` go to the plotters (e.g. ``revs=["003"]``: the REVs of a revs.h5 to picture).
    """
    if fmt not in style.FORMATS:
        raise InputError(f"unknown figure format {fmt!r} (choose from {', '.join(style.FORMATS)})")
    paths = [Path(p) for p in paths]
    kinds = [kind_of(p) for p in paths]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for path, kind in zip(paths, kinds):
        for name, item in PLOTTERS[kind](path, **options):
            if isinstance(item, Figure):
                target = out_dir / f"{path.stem}_{name}.{fmt}"
                item.savefig(target, format=fmt, dpi=style.DPI)
            else:
                target = out_dir / f"{path.stem}_{name}"
                target.write_text(item)
            written.append(target)
    return written
