"""``femdem generate-revs CONFIG``: the REV population."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import (OutOpt, OverwriteOpt, QuietOpt, SeedOpt, SetOpt,
                                        VerboseOpt, WorkersOpt, app, guarded, overrides, resolve_out)
from femdem_cli.config.base import load_config
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.progress import Reporter


def print_generate_summary(rep: Reporter, out: Path, stats: dict) -> None:
    if stats.get("count", 0) == 0:
        rep.summary(f"{out}: no REV generated")
        return
    rep.summary(f"{out}: {stats['count']} REVs"
                f" | PF {stats['pf_mean']:.4f} ± {stats['pf_std']:.4f} (paper 0.8157 ± 0.004)"
                f" | CN {stats['cn_mean']:.3f} ± {stats['cn_std']:.3f} (paper 4.153 ± 0.015)"
                f" | RS in [{stats['rs_min']:.4f}, {stats['rs_max']:.4f}]"
                f" | not in equilibrium: {stats['not_in_equilibrium']}, failed: {stats['failed']}")


@app.command("generate-revs")
@guarded
def generate_revs(config: Path = typer.Argument(..., help="generate-revs YAML config"),
                  out: Optional[Path] = OutOpt, overwrite: bool = OverwriteOpt,
                  set_: Optional[List[str]] = SetOpt, seed: Optional[int] = SeedOpt,
                  workers: Optional[int] = WorkersOpt, quiet: bool = QuietOpt,
                  verbose: bool = VerboseOpt):
    """Generate REVs: grid, frictionless shaking, isotropic compaction, servo hold at P."""
    from femdem_cli.experiments.generate import run_generate

    cfg = load_config(config, GenerateConfig, overrides(set_, seed, workers))
    out = resolve_out(out, "results/revs.h5")
    rep = Reporter(quiet, verbose)
    stats = run_generate(cfg, out, overwrite=overwrite, reporter=rep)
    print_generate_summary(rep, out, stats)
