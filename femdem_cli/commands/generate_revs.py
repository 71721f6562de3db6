"""``femdem generate-revs CONFIG``: the REV population."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import (OutStrOpt, OverwriteOpt, QuietOpt, ResumeOpt, SeedOpt,
                                        SetOpt, VerboseOpt, WorkersOpt, MaxMemoryOpt, app, guarded,
                                        preflight,
                                        overrides,
                                        resolve_out)
from femdem_cli.config.base import load_config
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.progress import Reporter


@app.command("generate-revs")
@guarded
def generate_revs(config: Path = typer.Argument(..., help="generate-revs YAML config"),
                  out: Optional[str] = OutStrOpt, overwrite: bool = OverwriteOpt,
                  resume: bool = ResumeOpt,
                  set_: Optional[List[str]] = SetOpt, seed: Optional[int] = SeedOpt,
                  workers: Optional[int] = WorkersOpt,
                  max_memory: Optional[str] = MaxMemoryOpt, quiet: bool = QuietOpt,
                  verbose: bool = VerboseOpt):
    """Generate REVs: grid, frictionless shaking, isotropic compaction, servo hold at P.

    Each REV is written to the file as it finishes; after a kill or Ctrl-C, --resume continues.
    """
    from femdem_cli.experiments.generate import run_generate, summary_line

    cfg = load_config(config, GenerateConfig, overrides(set_, seed, workers))
    out = resolve_out(out, "results/revs.h5", inputs=[config])
    rep = Reporter(quiet, verbose)
    preflight(cfg, max_memory)
    stats = run_generate(cfg, out, overwrite=overwrite, resume=resume, reporter=rep)
    rep.summary(summary_line(out, stats))
