"""``femdem plot FILE...``: figures and tables of result files, by each file's kind, and the
comparisons across them when several are given (``compare_*``, :mod:`femdem_cli.plots.compare`)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import app, guarded, resolve_out


@app.command("plot")
@guarded
def plot(files: List[Path] = typer.Argument(
             ..., metavar="FILE",
             help="Result files (revs, selected, dem_biaxial, fem_biaxial, sweep)."),
         out: Optional[Path] = typer.Option(None, "--out", "-o",
                                            help="Output folder (default: results/figures)."),
         fmt: str = typer.Option("png", "--format", "-f", help="png, pdf or svg."),
         rev: Optional[List[str]] = typer.Option(
             None, "--rev", help="REV to picture: an id of a revs.h5 or a label of a selected.h5, "
                               "in every file given (repeatable; default: the first REV of a "
                               "revs.h5, all six of a selected.h5)."),
         strain: Optional[List[float]] = typer.Option(
             None, "--strain", help="fem_biaxial maps at the step nearest to this axial strain "
                                  "(repeatable; default: the last step)."),
         step: Optional[List[int]] = typer.Option(
             None, "--step", help="fem_biaxial maps at this step (repeatable; negative counts "
                                "from the end)."),
         deformation_scale: float = typer.Option(
             1.0, "--deformation-scale", help="Magnify the displacement of the mesh maps.")):
    """Draw the figures and tables of result files into DIR; given several, also the comparisons
    across them (FEM×DEM against DEM, homogeneous runs together, inhomogeneous runs with their
    homogeneous counterparts, Table VI, one specimen run with two schemes, on several meshes
    or with its REVs drawn from sets of different sizes)."""
    from femdem_cli.plots import plot_files  # matplotlib only when plotting
    from femdem_cli.progress import Reporter

    # a pair of files not compared (their REVs differ: analysis/rev_source.py) is a warning
    written = plot_files(files, resolve_out(out, "results/figures"), fmt=fmt, revs=rev or None,
                         strains=strain or None, steps=step or None,
                         deformation_scale=deformation_scale, warn=Reporter().warn)
    for p in written:
        typer.echo(str(p))
