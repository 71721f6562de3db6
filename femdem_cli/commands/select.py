"""``femdem select REVS``: the six labelled REVs of Table III."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from femdem_cli.commands.common import (MaxMemoryOpt, OutStrOpt, OverwriteOpt, QuietOpt, app,
                                        guarded, resolve_out)
from femdem_cli.progress import Reporter


@app.command("select")
@guarded
def select(revs: Path = typer.Argument(..., help="revs.h5 from generate-revs"),
           out: Optional[str] = OutStrOpt, overwrite: bool = OverwriteOpt,
           max_memory: Optional[str] = MaxMemoryOpt, quiet: bool = QuietOpt):
    """Select PF-A/B, CN-A/B, RS-A/B (Table III); writes selected.h5 and the table as MD/CSV."""
    from femdem_cli.config.limits import check_select
    from femdem_cli.experiments.select import run_select, table3_markdown

    out = resolve_out(out, str(Path(revs).with_name("selected.h5")))
    check_select(revs, max_memory)
    rows = run_select(revs, out, overwrite=overwrite)
    rep = Reporter(quiet)
    rep.summary(f"{out}: Table III\n" + table3_markdown(rows))
