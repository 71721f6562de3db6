"""Figures of a dem_biaxial.h5: paper Fig. 5 (q/σ0 against ε_a by REV group), ε_v against ε_a,
and the table of peak, strain at peak, residual and rank.

Panels follow the paper's groups — PF (PF-A, PF-B), CN, RS — in that order, one per group that
has a run; labels outside the three groups share an extra "other" panel, drawn only when there
are some. Panels share their y axis so that groups compare at a glance. Each curve's stored peak
is marked with a dot (a scatter, so the labelled lines of an axes are exactly its REV curves).
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from femdem_cli.analysis.labels import ordered
from femdem_cli.io.dem_biaxial_file import read_ranking, read_runs
from femdem_cli.errors import InputError
from femdem_cli.plots import style, tables
from femdem_cli.status import is_completed



def grouped(runs: list[dict]) -> dict[str, list[dict]]:
    """Group name → its runs, in PF, CN, RS, other order; empty groups left out."""
    out = {g: [r for r in runs if r["label"] in members] for g, members in style.GROUPS.items()}
    out[style.OTHER] = [r for r in runs if style.group_of(r["label"]) == style.OTHER]
    for g in out:
        order = style.GROUPS.get(g, ())
        out[g].sort(key=lambda r: (order.index(r["label"]) if r["label"] in order else 99,
                                   r["label"]))
    return {g: rs for g, rs in out.items() if rs}


def _legend(run: dict) -> str:
    st = str(run.get("status", ""))
    return run["label"] if st == "" or is_completed(st) else f"{run['label']} ({st})"


def curves_figure(runs: list[dict], y: str, ylabel: str, mark_peak: bool,
                  zero_line: bool = False) -> Figure:
    groups = grouped(runs)
    if not groups:
        raise ValueError("no runs to plot")
    fig, axes = style.panels(len(groups))
    for ax in axes[1:]:
        ax.sharey(axes[0])
    k = 0
    for n, (ax, (g, members)) in enumerate(zip(axes, groups.items())):
        for run in members:
            c, ls = style.colour(run["label"], k), style.linestyle(run["label"])
            k += 1
            ax.plot(run["axial_strain"], run[y], color=c, ls=ls, lw=1.5, label=_legend(run))
            if mark_peak and "peak_q" in run and "strain_at_peak" in run:
                ax.scatter([run["strain_at_peak"]], [run["peak_q"]], color=c, s=18, zorder=3)
        if zero_line:  # unlabelled, so it stays out of the legend
            ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel(style.AXIAL_STRAIN)
        ax.set_title(f"({chr(97 + n)}) {g} group" if g != style.OTHER else f"({chr(97 + n)}) other")
        style.legend_inside(ax, fontsize=8)   # a panel of 200 REVs names the first ones
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(style.two_lines(ylabel))
    return fig


def strength_figure(runs: list[dict]) -> Figure:
    """Fig. 5: q/σ0 against ε_a, one panel per group, the peak dotted."""
    return curves_figure(runs, "q_over_p", style.DEVIATOR, mark_peak=True)


def volumetric_figure(runs: list[dict]) -> Figure:
    """ε_v against ε_a, same panels as Fig. 5."""
    return curves_figure(runs, "volumetric_strain", style.VOLUMETRIC, mark_peak=False,
                         zero_line=True)


def plot_dem_biaxial(path: Path, **_) -> list[tuple[str, Figure | str]]:
    runs = read_runs(path)
    if not runs:
        raise InputError(f"{path}: has no runs to plot")
    try:
        ranking = read_ranking(path)
    except InputError:  # a file whose runs all failed has no ranking; the table says so
        ranking = None
    rows = tables.biaxial_rows(runs, ranking)
    rank = {lab: n for n, lab in enumerate(ordered(r["label"] for r in rows))}
    rows.sort(key=lambda row: rank[row["label"]])
    return [("strength", strength_figure(runs)), ("volumetric", volumetric_figure(runs)),
            ("summary.md", tables.markdown(rows)), ("summary.csv", tables.csv(rows))]
