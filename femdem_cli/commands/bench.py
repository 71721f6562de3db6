"""``femdem bench``: performance figures (SPEC section 13) to stdout and a JSON file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from femdem_cli.commands.common import OutOpt, QuietOpt, app, guarded, resolve_out
from femdem_cli.progress import Reporter


@app.command("bench")
@guarded
def bench(out: Optional[Path] = OutOpt, quick: bool = typer.Option(False, "--quick", help="toy sizes, one repeat"),
          quiet: bool = QuietOpt):
    """Measure DEM step time, batched throughput, FE iteration time and a DEM biaxial test."""
    from femdem_cli.experiments.bench import run_bench

    # a quick run never replaces the full figures
    out = resolve_out(out, "results/bench_quick.json" if quick else "results/bench.json")
    rep = Reporter(quiet)
    res = run_bench(out, quick=quick, reporter=rep)
    rep.summary(json.dumps({k: v for k, v in res.items() if k != "machine"}, indent=2))
    rep.summary(f"written {out}")
