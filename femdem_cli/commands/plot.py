"""``femdem plot FILE...``: figures and tables of result files, by each file's kind."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import app, guarded, resolve_out


@app.command("plot")
@guarded
def plot(files: List[Path] = typer.Argument(
             ..., metavar="FILE", help="Result files (revs, selected, dem_biaxial, fem_biaxial)."),
         out: Optional[Path] = typer.Option(None, "--out", "-o",
                                            help="Output folder (default: results/figures)."),
         fmt: str = typer.Option("png", "--format", "-f", help="png, pdf or svg."),
         rev: Optional[List[str]] = typer.Option(
             None, "--rev", help="REV to picture: an id of a revs.h5 or a label of a selected.h5, "
                               "in every file given (repeatable; default: the first REV of a "
                               "revs.h5, all six of a selected.h5).")):
    """Draw the figures and tables of result files (REV, DEM biaxial and FE kinds) into DIR."""
    from femdem_cli.plots import plot_files  # matplotlib only when plotting

    written = plot_files(files, resolve_out(out, "results/figures"), fmt=fmt, revs=rev or None)
    for p in written:
        typer.echo(str(p))
