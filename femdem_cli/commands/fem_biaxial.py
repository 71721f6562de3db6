"""``femdem fem-biaxial CONFIG``: one finite-element biaxial test (verification law or FEM×DEM)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import (OutStrOpt, OverwriteOpt, QuietOpt, SetOpt, VerboseOpt,
                                        WorkersOpt, MaxMemoryOpt, app, guarded, preflight,
                                        overrides,
                                        resolve_out)
from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.progress import Reporter


@app.command("fem-biaxial")
@guarded
def fem_biaxial(
    config: Path = typer.Argument(..., help="fem-biaxial YAML config."),
    out: Optional[str] = OutStrOpt,
    overwrite: bool = OverwriteOpt,
    resume: bool = typer.Option(False, "--resume", help="Continue an interrupted run from its checkpoint."),
    revs: Optional[Path] = typer.Option(None, "--revs", help="selected.h5 with the REVs (overrides revs)."),
    sets: Optional[List[str]] = SetOpt,
    workers: Optional[int] = WorkersOpt,
    max_memory: Optional[str] = MaxMemoryOpt,
    quiet: bool = QuietOpt,
    verbose: bool = VerboseOpt,
) -> None:
    """Biaxial compression of a meshed specimen; writes fem_<name>.h5 (default under results/)."""
    import femdem_cli.dem  # noqa: F401  (numba's CPU features, before fem/ declares its kernels)
    from femdem_cli.experiments.fem_biaxial import default_out, run_fem_biaxial

    sets = list(sets or []) + ([f"revs={revs}"] if revs is not None else [])
    cfg = load_config(config, FemBiaxialConfig, overrides(sets, workers=workers))
    path = resolve_out(out, default_out(cfg), inputs=[config, revs, cfg.revs, cfg.ranking])
    preflight(cfg, max_memory)
    run_fem_biaxial(cfg, path, overwrite=overwrite, resume=resume,
                    reporter=Reporter(quiet=quiet, verbose=verbose))
