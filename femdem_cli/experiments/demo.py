"""Runner of ``femdem demo``: each stage of the pipeline on the toy config, results in one folder.

The demo replaces its own previous output (a folder it marked), never another folder.
"""

from __future__ import annotations

from pathlib import Path

from femdem_cli.config.demo import DemoConfig
from femdem_cli.errors import InputError
from femdem_cli.progress import Reporter


MARKER = ".femdem-demo"


def run_demo(cfg: DemoConfig, rep: Reporter) -> dict:
    from femdem_cli.experiments.generate import run_generate, summary_line
    from femdem_cli.experiments.select import run_select, table3_markdown

    out = Path(cfg.out)
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise InputError(f"{out}: exists and is not a demo folder; the demo only replaces its "
                         f"own output (choose another --out)")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("written by femdem demo; the demo replaces this folder's results\n")
    revs, selected = out / "revs.h5", out / "selected.h5"
    rep.log(f"[bold]generate-revs[/] -> {revs}")
    stats = run_generate(cfg.generate, revs, overwrite=True, reporter=rep)
    rep.summary(summary_line(revs, stats))
    rep.log(f"[bold]select[/] -> {selected}")
    rows = run_select(revs, selected, overwrite=True)
    rep.summary("Table III (demo)\n" + table3_markdown(rows))
    result = {"revs": revs, "selected": selected, "table3": rows}
    if cfg.dem_biaxial is not None:
        from femdem_cli.experiments.dem_biaxial import run_dem_biaxial, summary_markdown

        bx = out / "dem_biaxial.h5"
        rep.log(f"[bold]dem-biaxial[/] -> {bx}")
        runs = run_dem_biaxial(cfg.dem_biaxial, bx, revs=selected, overwrite=True, reporter=rep)
        rep.summary("DEM biaxial (demo)\n" + summary_markdown(runs))
        result["dem_biaxial"] = bx
        files = [revs, selected, bx]
    else:
        files = [revs, selected]
    if cfg.fem_biaxial is not None:
        from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

        fe = out / f"fem_{cfg.fem_biaxial.name}.h5"
        rep.log(f"[bold]fem-biaxial (FE half alone)[/] -> {fe}")
        run_fem_biaxial(cfg.fem_biaxial, fe, overwrite=True, reporter=rep)
        result["fem_biaxial"] = fe
        files.append(fe)
    rep.log(f"[bold]plot[/] -> {out / 'figures'}")
    from femdem_cli.plots import plot_files

    figs = plot_files(files, out / "figures")
    rep.summary(f"figures: {len(figs)} files in {out / 'figures'}")
    result["figures"] = figs
    return result
