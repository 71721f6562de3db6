"""Runner of ``femdem demo``: each stage of the pipeline on the toy config, results in one folder.

The demo replaces its own previous output (a folder it marked), never another folder.
"""

from __future__ import annotations

from pathlib import Path

from femdem_cli.config.demo import DemoConfig
from femdem_cli.errors import InputError, RunFailed
from femdem_cli.progress import Reporter


MARKER = ".femdem-demo"
# figures the demo names at the end (the README shows them)
MAIN_FIGURES = ("dem_biaxial_strength", "compare_fig6", "compare_schemes", "compare_fig9-12",
                "sweep_pareto", "sweep_failures", "revs_histograms")


def _on_demo_revs(fc, selected: Path, ranking: Path | None):
    """A FEM×DEM config reading the demo's own REVs and ranking."""
    if fc.material.kind != "dem":
        return fc
    return fc.model_copy(update={"revs": selected, "ranking": ranking})


def _base_on_demo_revs(sw, selected: Path, ranking: Path | None) -> dict:
    if not isinstance(sw.base, dict):
        raise InputError("sweep.base: the demo's sweep gives its base inline (a mapping)")
    base = dict(sw.base)
    base["revs"] = str(selected)
    if sw.experiment == "fem-biaxial" and ranking is not None:
        base["ranking"] = str(ranking)
    return base


def _recorded(fn, rep: Reporter) -> None:
    """Run a stage; a run that stops with a recorded status is part of the demo's story (its
    file says why and is plotted), not the end of the demo."""
    try:
        fn()
    except RunFailed as exc:
        rep.warn(f"{exc}")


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
    ranking = result.get("dem_biaxial")
    for key in ("fem_homogeneous", "fem_explicit", "fem_imperfection"):
        fc = getattr(cfg, key)
        if fc is None:
            continue
        from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

        fc = _on_demo_revs(fc, selected, ranking)
        fe = out / f"fem_{fc.name}.h5"
        rep.log(f"[bold]fem-biaxial[/] {fc.name} -> {fe}")
        _recorded(lambda: run_fem_biaxial(fc, fe, overwrite=True, reporter=rep), rep)
        result[key] = fe
        files.append(fe)
    if cfg.sweep is not None:
        from femdem_cli.experiments.sweep import run_sweep

        sw = cfg.sweep.model_copy(update={"base": _base_on_demo_revs(cfg.sweep, selected, ranking)})
        target = out / "sweep.h5"
        rep.log(f"[bold]sweep[/] {sw.name} -> {target}")
        _recorded(lambda: run_sweep(sw, target, overwrite=True, reporter=rep), rep)
        result["sweep"] = target
        files.append(target)
    rep.log(f"[bold]plot[/] -> {out / 'figures'}")
    from femdem_cli.plots import plot_files

    figs = plot_files(files, out / "figures", warn=rep.warn)
    main = [f for f in figs if f.stem.startswith(MAIN_FIGURES)]
    rep.summary(f"figures: {len(figs)} files in {out / 'figures'}; the main ones:\n"
                + "\n".join(f"  {f}" for f in main))
    result["figures"] = figs
    return result
