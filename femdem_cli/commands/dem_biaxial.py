"""``femdem dem-biaxial CONFIG``: pure DEM biaxial tests of selected REVs."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import (OutStrOpt, OverwriteOpt, QuietOpt, ResumeOpt, SetOpt,
                                        VerboseOpt, WorkersOpt, MaxMemoryOpt, app, guarded,
                                        preflight, overrides,
                                        resolve_out)
from femdem_cli.config.base import load_config
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.progress import Reporter


@app.command("dem-biaxial")
@guarded
def dem_biaxial(config: Path = typer.Argument(..., help="dem-biaxial YAML config"),
                revs: Optional[Path] = typer.Option(None, "--revs", help="REV file (overrides `revs:`)"),
                out: Optional[str] = OutStrOpt, overwrite: bool = OverwriteOpt,
                resume: bool = ResumeOpt,
                set_: Optional[List[str]] = SetOpt, workers: Optional[int] = WorkersOpt,
                max_memory: Optional[str] = MaxMemoryOpt, quiet: bool = QuietOpt,
                verbose: bool = VerboseOpt):
    """Biaxial compression of each REV: lateral stress servo-held, up to max_axial_strain.

    Each test is written to the file as it finishes; after a kill or Ctrl-C, --resume continues.
    """
    from femdem_cli.experiments.dem_biaxial import run_dem_biaxial, summary_markdown

    cfg = load_config(config, DemBiaxialConfig, overrides(set_, None, workers))
    out = resolve_out(out, "results/dem_biaxial.h5", inputs=[config, revs])
    rep = Reporter(quiet, verbose)
    preflight(cfg, max_memory, revs)
    runs = run_dem_biaxial(cfg, out, revs=revs, overwrite=overwrite, resume=resume, reporter=rep)
    rep.summary(f"{out}\n" + summary_markdown(runs))
