"""``femdem show-config CONFIG``: the resolved config, defaults and --set overrides applied."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from femdem_cli.commands.common import SetOpt, app, guarded
from femdem_cli.config.base import dump_config, load_config, read_yaml
from femdem_cli.config.kinds import model_for
from femdem_cli.errors import InputError


@app.command("show-config")
@guarded
def show_config(config: Path = typer.Argument(..., help="any femdem YAML config"),
                set_: Optional[List[str]] = SetOpt,
                kind: Optional[str] = typer.Option(None, help="generate-revs | dem-biaxial | fem-biaxial | demo (guessed when omitted)")):
    """Print the resolved config (validated, defaults filled in)."""
    data, _ = read_yaml(config)
    model = model_for(kind, data)
    if model is None:
        raise InputError(f"{config}: cannot tell which experiment this config is for; pass --kind")
    typer.echo(dump_config(load_config(config, model, list(set_ or []))), nl=False)
