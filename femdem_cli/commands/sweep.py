"""``femdem sweep CONFIG``: a base experiment over overrides, cost against error (SPEC §10)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import (OutStrOpt, OverwriteOpt, QuietOpt, ResumeOpt, VerboseOpt,
                                        WorkersOpt, MaxMemoryOpt, app, guarded, preflight,
                                        resolve_out)
from femdem_cli.config.base import load_config
from femdem_cli.config.sweep import SweepConfig
from femdem_cli.progress import Reporter


@app.command("sweep")
@guarded
def sweep(
    config: Path = typer.Argument(..., help="sweep YAML config (a base experiment and overrides)."),
    out: Optional[str] = OutStrOpt,
    overwrite: bool = OverwriteOpt,
    resume: bool = ResumeOpt,
    sets: Optional[List[str]] = typer.Option(
        None, "--set", help="Override a key of the sweep config: dotted.key=value (YAML value). "
                            "set.KEY=V and grid.KEY=[..] set one key of every run's overrides or "
                            "of the grid (e.g. set.loading.max_axial_strain=0.012). Repeatable."),
    workers: Optional[int] = WorkersOpt,
    max_memory: Optional[str] = MaxMemoryOpt,
    quiet: bool = QuietOpt,
    verbose: bool = VerboseOpt,
) -> None:
    """Run every run of a sweep; writes sweep.h5 (costs, errors, Pareto front) and each run's
    own result in <stem>.runs/. A run that fails is recorded with its cause and the sweep goes
    on; --resume skips the runs already recorded."""
    from femdem_cli.experiments.sweep import plan, run_sweep

    cfg = load_config(config, SweepConfig, list(sets or []))
    base = [Path(config).parent / cfg.base] if isinstance(cfg.base, str) else []
    path = resolve_out(out, Path("results") / f"sweep_{cfg.name}.h5", inputs=[config] + base)
    for run in plan(cfg, config, workers)[0]:  # every run's config, before anything runs
        preflight(run.config, max_memory)
    run_sweep(cfg, path, config_path=config, overwrite=overwrite, resume=resume,
              workers=workers, reporter=Reporter(quiet=quiet, verbose=verbose))
