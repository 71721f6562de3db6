"""``femdem demo``: the whole pipeline on the built-in toy config, in minutes."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import OutOpt, QuietOpt, SetOpt, VerboseOpt, app, guarded
from femdem_cli.config.base import load_config
from femdem_cli.config.demo import DemoConfig
from femdem_cli.progress import Reporter


def builtin_demo_config() -> Path:
    return Path(str(resources.files("femdem_cli") / "data" / "demo.yaml"))


@app.command("demo")
@guarded
def demo(config: Optional[Path] = typer.Argument(None, help="demo config (default: the built-in one)"),
         out: Optional[Path] = OutOpt, set_: Optional[List[str]] = SetOpt,
         quiet: bool = QuietOpt, verbose: bool = VerboseOpt):
    """Run generate-revs -> select -> dem-biaxial -> FEM×DEM (homogeneous, one weak element) ->
    a small sweep -> plot, at toy size; prints where the figures are."""
    from femdem_cli.experiments.demo import run_demo

    cfg = load_config(config or builtin_demo_config(), DemoConfig, list(set_ or []))
    if out is not None:
        cfg.out = str(out)
    run_demo(cfg, Reporter(quiet, verbose))
