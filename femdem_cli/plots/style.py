"""Shared look of every figure: axis labels with their sign conventions, REV groups, colours.

Labels state the conventions of SPEC §2 so that a figure read on its own cannot be misread:
stress is tension-positive in files, but q and ε_a are reported compression-positive.
"""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")  # files only, never a display (CI, SLURM, ssh)

from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from femdem_cli.status import Status  # noqa: E402

AXIAL_STRAIN = "axial strain ε_a (compression > 0)"
DEVIATOR = "q/σ0 = (σ1 − σ2)/σ0 (compression > 0)"
VOLUMETRIC = "volumetric strain ε_v = A/A0 − 1 (< 0: contraction)"
QUANTITY = {"pf": "packing fraction PF", "cn": "coordination number CN",
            "rs": "remaining shear stress RS = −σ_xy/P"}

# Paper Fig. 5 panels: each selection criterion's pair of REVs
GROUPS = {"PF": ("PF-A", "PF-B"), "CN": ("CN-A", "CN-B"), "RS": ("RS-A", "RS-B")}
OTHER = "other"

# "A" solid dark, "B" dashed light: the pair stays readable in black and white too
COLOURS = {"PF-A": "#1f4e9c", "PF-B": "#6fa8dc", "CN-A": "#b03a2e", "CN-B": "#f1948a",
           "RS-A": "#1e8449", "RS-B": "#82e0aa"}
LINESTYLES = {"A": "-", "B": "--"}
FALLBACK = ("#7d3c98", "#b9770e", "#566573", "#117a65", "#a04000", "#283747")

FORMATS = ("png", "pdf", "svg")
LEGEND_FONTSIZE = 7
# A legend names at most what fits: under a figure, LEGEND_SHARE of its height in rows of
# LEGEND_ROW_IN (one row at LEGEND_FONTSIZE with its spacing); inside axes, LEGEND_INSIDE
# entries. More curves (a plot of 200 files) would push the axes to nothing ("constrained_layout
# not applied") and name none legibly: the rest are counted in one last entry.
LEGEND_ROW_IN = 0.17
LEGEND_SHARE = 0.3
LEGEND_INSIDE = 10
# DejaVu Sans: about 0.55 em a letter, 0.64 a digit; the width a title is wrapped to
CHAR_EM = 0.62
AXIS_LABELS_IN = 1.0  # of a panel's width, its y label and tick labels: no room for a title
DPI = 150


def colour(label: str, k: int = 0) -> str:
    return COLOURS.get(label, FALLBACK[k % len(FALLBACK)])


def linestyle(label: str) -> str:
    return LINESTYLES.get(label[-1:], "-") if label in COLOURS else "-"


def status_tag(run) -> str:
    """`` [status]`` for a legend entry of a run (:class:`femdem_cli.analysis.runs.FemRun`),
    empty for a completed run."""
    return "" if run.result.status == Status.COMPLETED else f" [{run.result.status}]"


def status_note(result) -> str:
    """`` [status]`` for a title of a result's figure (:class:`femdem_cli.io.fem_file.FemResult`),
    empty for a completed run."""
    return "" if result.status == Status.COMPLETED else f" [{result.status}]"


def two_lines(label: str) -> str:
    """Put a label's parenthesised convention on its own line (long y labels get cut)."""
    head, sep, tail = label.rpartition(" (")
    return f"{head}\n({tail}" if sep else label


def group_of(label: str) -> str:
    for g, members in GROUPS.items():
        if label in members:
            return g
    return OTHER


def panels(n: int, width: float = 4.2, height: float = 3.6) -> tuple[Figure, list]:
    """A row of n panels. Figure() rather than pyplot: no global state, nothing to leak."""
    fig = Figure(figsize=(width * n, height), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    return fig, list(axes)


def wrap(text: str, width_in: float, fontsize: float = 10) -> str:
    """``text`` with each line wrapped to fit ``width_in`` inches at ``fontsize`` points: a
    title wider than its figure is clipped at the edges, constrained layout cannot shrink it."""
    chars = max(20, int(width_in * 72 / (CHAR_EM * fontsize)))
    return "\n".join(textwrap.fill(line, chars, break_on_hyphens=False) or line
                     for line in text.split("\n"))


def legend_rows(fig) -> int:
    """Rows a legend under ``fig`` (a Figure or SubFigure) may take."""
    height = float(fig.figure.get_size_inches()[1])
    return max(3, int(LEGEND_SHARE * height / LEGEND_ROW_IN))


def capped(handles: list, labels: list, most: int, first: tuple = ()) -> tuple[list, list]:
    """At most ``most`` legend entries: those of the artists whose gid is in ``first`` (the
    references a reader looks for: the DEM test), then the others in order, the last entry
    counting what is left out."""
    order = sorted(range(len(handles)), key=lambda i: handles[i].get_gid() not in first)
    handles, labels = [handles[i] for i in order], [labels[i] for i in order]
    if len(handles) <= most:
        return handles, labels
    rest = len(handles) - (most - 1)
    return (handles[:most - 1] + [Line2D([], [], linestyle="none")],
            labels[:most - 1] + [f"… and {rest} more, not named here"])


def legend_below(fig, ax, ncols: int = 1, first: tuple = ()) -> None:
    """One legend of ``ax``'s curves under ``fig`` (a Figure or SubFigure), off the data, of
    as many entries as fit (:func:`capped`)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        handles, labels = capped(handles, labels, legend_rows(fig) * max(1, ncols), first)
        fig.legend(handles, labels, loc="outside lower center", fontsize=LEGEND_FONTSIZE,
                   ncols=max(1, min(ncols, len(handles))), frameon=False)


def legend_inside(ax, **kw) -> None:
    """``ax``'s legend inside it, of at most :data:`LEGEND_INSIDE` entries (:func:`capped`)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(*capped(handles, labels, LEGEND_INSIDE), **kw)


def stacked_response(fig, a, b, ncols: int = 1) -> None:
    """Labels and grid of a q/σ0 panel ``a`` over an ε_v panel ``b`` sharing ε_a, and one
    legend of ``a``'s curves under ``fig``."""
    a.set_ylabel(two_lines(DEVIATOR))
    b.set_ylabel(two_lines(VOLUMETRIC))
    b.set_xlabel(AXIAL_STRAIN)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    legend_below(fig, a, ncols)
