"""Mesh convergence with and without ``fem.regularisation: {kind: second_gradient, D, r}``
(fem/second_gradient.py, docs/regularisation.md), across the files of one ``plot``.

``compare_regularisation_<stem>`` (:func:`figure`) and ``compare_regularisation.md`` / ``.csv``:
the runs of one specimen on several meshes, with and without the second gradient, at least one
with it (:func:`regularisation_groups`). The figure: the ε_d excess across the band
(:func:`femdem_cli.analysis.bands.profile`: the binned profile whose FWHM ``bands.measure``
gives as the band's width), over its maximum, against the distance from the band's middle in
specimen units, one panel per regularisation (none, then each D, r), one curve per mesh (one
colour per mesh on every panel), at the row nearest the strain all runs reached
(:func:`femdem_cli.analysis.response.common_strain`); and that width against the element size h
per regularisation, with the lines k·h (a band k elements wide) for reference. The table: per
run, its mesh, h, D and r, the strain, the band's width, width / h and its inclination.

*One specimen*: fem_biaxial runs whose nodes span the same rectangle (9 significant digits),
whose stored ``material`` (the law, its weak spot included), ``loading`` (but for
``max_axial_strain``: a longer run of the same test is the same specimen), pattern kind and
labels and scheme are equal — for REVs laid out element by element (an imperfection, a map)
the layout instead, as ``compare_meshes`` compares it (each fine element carries the label of
the coarse element its centre lies in) — and whose REVs (material ``dem``) come from one file
(:mod:`femdem_cli.analysis.rev_source`); each mesh once per regularisation.
"""

from __future__ import annotations

import json
import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FormatStrFormatter, LogLocator, NullLocator

from femdem_cli.analysis import run_bands
from femdem_cli.analysis import second_gradient as sg
from femdem_cli.analysis.response import common_strain, row_nearest
from femdem_cli.analysis.rev_source import Pairing
from femdem_cli.analysis.runs import FemRun, n_elements, stored_config
from femdem_cli.plots import style, tables
from femdem_cli.plots.meshes import REDRAWN, mesh_name, same_layout

NONE_STYLE = ":"
REG_STYLES = ("-", "--", "-.")
REG_COLOURS = ("#1f77b4", "#2ca02c", "#d62728")   # the width panel's (D, r); "none" black
REFERENCE_ELEMENTS = (1, 2, 4)       # the k·h lines of the width panel


def _span(run: FemRun) -> tuple:
    nodes = np.asarray(run.result.mesh["nodes"], float)
    return tuple(float(f"{v:.9g}") for v in np.concatenate([nodes.min(0), nodes.max(0)]))


def _canonical(section) -> str:
    return json.dumps(section or {}, sort_keys=True, default=str)


def specimen_key(run: FemRun) -> tuple:
    """What one specimen's runs share (see the module); an REV layout given element by element
    is compared by :func:`same_pattern`."""
    cfg = stored_config(run.result)
    loading = {k: v for k, v in (cfg.get("loading") or {}).items() if k != "max_axial_strain"}
    laid_out = run.material == "dem" and run.pattern not in REDRAWN
    return (_span(run), _canonical(cfg.get("material")), _canonical(loading), run.scheme,
            () if laid_out else (run.pattern, tuple(run.roles)))


def same_pattern(a: FemRun, b: FemRun) -> bool:
    """REVs laid out alike: the same labels element by element on one mesh; on two, each fine
    element carrying its coarse element's label (an imperfection on 5 x 10 and its map on
    10 x 20 are one specimen: :func:`femdem_cli.plots.meshes.same_layout`)."""
    if a.material != "dem" or a.pattern in REDRAWN:
        return True          # compared by specimen_key
    if n_elements(a) == n_elements(b):
        return bool(np.array_equal(np.asarray(a.result.mesh["element_rev"]).astype(str),
                                   np.asarray(b.result.mesh["element_rev"]).astype(str)))
    fine, coarse = (a, b) if n_elements(a) > n_elements(b) else (b, a)
    return same_layout(fine, coarse)


def setting(run: FemRun) -> tuple:
    """() without the second gradient, (D, r) with it: the runs' order in a group."""
    reg = sg.settings(run.result)
    return () if reg is None else (reg["D"], reg["r"])


def setting_name(key: tuple) -> str:
    return "none" if not key else f"D = {key[0]:g}, r = {key[1]:g}"


def _line(key: tuple, keys: list[tuple]) -> str:
    """Dotted without the second gradient, one line style per (D, r) with it."""
    regs = [k for k in keys if k]
    return NONE_STYLE if not key else REG_STYLES[regs.index(key) % len(REG_STYLES)]


def regularisation_groups(runs: list[FemRun],
                          pairing: Pairing | None = None) -> list[list[FemRun]]:
    """The runs of each specimen, one per (mesh, regularisation), in first-seen order, when
    they are two or more and one has the second gradient; each group sorted unregularised
    first, then by D, r, then coarsest mesh first."""
    pairing = pairing or Pairing()
    keys = [(specimen_key(r), n_elements(r), setting(r)) for r in runs]   # each config read once
    groups: list[list[int]] = []
    for i, r in enumerate(runs):
        for g in groups:
            if (keys[g[0]][0] == keys[i][0] and all(keys[m][1:] != keys[i][1:] for m in g)
                    and same_pattern(runs[g[0]], r)
                    and pairing.same(runs[g[0]].source, r.source,
                                     "one specimen with and without the second gradient")):
                g.append(i)
                break
        else:
            groups.append([i])
    return [[runs[i] for i in sorted(g, key=lambda i: (keys[i][2], keys[i][1], runs[i].stem))]
            for g in groups if len(g) > 1 and any(keys[i][2] for i in g)]


def group_strain(group: list[FemRun], strains=None) -> float:
    """The strain the group is compared at: the first of ``strains`` (``plot --strain``) when
    given, else the one all its runs reached (and never beyond it)."""
    common = common_strain(group)
    return min(float(strains[0]), common) if strains else common


def band_row(group: list[FemRun], r: FemRun, strain: float | None = None) -> dict:
    """The table's row of ``r`` at its row nearest ``strain`` (default: the strain ``group``
    reached)."""
    k = row_nearest(r, common_strain(group) if strain is None else strain)
    b = run_bands.measure_row(r.result, k)
    h = run_bands.element_size(r.result)
    key = setting(r)
    return {"specimen": group[0].name, "run": r.name, "mesh": mesh_name(r), "h": h,
            "regularisation": setting_name(key), "D": key[0] if key else math.nan,
            "r": key[1] if key else math.nan, "status": r.result.status,
            "axial_strain": float(r.result.steps["axial_strain"][k]), "localised": b.localised,
            "width": b.width * h, "width_elements": b.width, "inclination_deg": b.inclination}


COLUMNS = ("specimen", "run", "mesh", "h", "regularisation", "D", "r", "status",
           "axial_strain", "localised", "width", "width_elements", "inclination_deg")
HEADER = ("specimen", "run", "mesh", "element size h", "regularisation", "D", "r", "status",
          "band at ε_a", "localised", "band width", "width / h", "inclination (°)")
FORMATS = {"h": ".4g", "D": ".4g", "r": ".4g", "axial_strain": ".4g", "width": ".4g",
           "width_elements": ".2f", "inclination_deg": ".1f"}
NOTE = ("\nOne specimen on several meshes with and without the second gradient "
        "(femdem_cli/plots/regularisation.py), each run at its row nearest the strain all of "
        "them reached, or the first `plot --strain` below it. Band width: FWHM of the ε_d excess across the band in specimen units "
        "(femdem_cli/analysis/bands.py, bins h/2, at least h), the width `femdem plot` "
        "reports; h: side of the mean element's square; an empty width: not localised there "
        "(ε_d contrast below 2).\n")


def _width_panel(ax, group: list[FemRun], rows: list[dict], keys: list[tuple]) -> None:
    for j, key in enumerate(keys):
        pts = sorted((row["h"], row["width"]) for r, row in zip(group, rows)
                     if setting(r) == key and row["localised"])
        if pts:
            h, w = map(np.array, zip(*pts))
            regs = [k for k in keys if k]
            ax.plot(h, w, _line(key, keys), marker="s" if not key else "o",
                    color="k" if not key else REG_COLOURS[regs.index(key) % len(REG_COLOURS)],
                    label=setting_name(key), gid=f"width_{setting_name(key)}")
    hs = np.array([row["h"] for row in rows])
    span = np.array([hs.min() / 1.5, hs.max() * 1.5])
    for k in REFERENCE_ELEMENTS:
        ax.plot(span, k * span, color="0.6", lw=0.7, ls="--", gid=f"elements_{k}")
        ax.annotate(f"{k} h", (span[-1], k * span[-1]), fontsize=7, color="0.4",
                    ha="right", va="bottom")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # h ticked at the meshes' element sizes, widths at 1, 2, 5 per decade: 0.125, not 1.25e-1
    ax.xaxis.set_major_locator(FixedLocator(sorted(set(hs))))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_minor_locator(NullLocator())
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FormatStrFormatter("%g"))
    ax.set_xlabel("element size h")
    ax.set_ylabel("band width (FWHM, specimen units)")
    ax.grid(alpha=0.3)
    style.legend_inside(ax, fontsize=7, loc="upper left")


def figure(group: list[FemRun], strain: float | None = None) -> Figure:
    """The ε_d profiles across the band, one panel per regularisation, and the width
    against h (see the module), at ``strain`` (default: the strain all runs reached)."""
    keys = sorted({setting(r) for r in group})
    strain = common_strain(group) if strain is None else strain
    rows = [band_row(group, r, strain) for r in group]
    fig, axes = style.panels(len(keys) + 1, height=3.8)
    sizes = sorted({n_elements(r) for r in group})
    for j, (ax, key) in enumerate(zip(axes, keys)):
        for r, row in zip(group, rows):
            if setting(r) != key:
                continue
            p = run_bands.profile_row(r.result, row_nearest(r, strain))
            colour = style.FALLBACK[sizes.index(n_elements(r)) % len(style.FALLBACK)]
            if p is None:
                ax.plot([], [], color=colour, label=f"{mesh_name(r)}: no band", gid=r.stem)
                continue
            ax.plot(p.distance, p.excess / p.excess.max(), _line(key, keys), marker=".", ms=4,
                    color=colour, gid=r.stem,
                    label=f"{mesh_name(r)}: FWHM {p.width:.3g} = {p.width / row['h']:.2g} h")
        ax.axhline(0.5, color="0.6", lw=0.7, ls=":")
        ax.set_xlabel("distance from the band's middle (specimen units)")
        ax.set_ylabel("ε_d excess / its maximum")
        ax.grid(alpha=0.3)
        ax.set_title(style.wrap(f"({chr(97 + j)}) across the band: {setting_name(key)}",
                                3.6), fontsize=10)
        style.legend_inside(ax, fontsize=7, loc="upper right")
    _width_panel(axes[-1], group, rows, keys)
    axes[-1].set_title(f"({chr(97 + len(keys))}) band width against h", fontsize=10)
    why = ("the strain all runs reached" if strain == common_strain(group)
           else "the strain asked for")
    fig.suptitle(style.wrap(f"{group[0].name}: band at ε_a ≈ {strain:.4g} ({why})",
                            fig.get_figwidth()), fontsize=10)
    return fig


def regularisation_items(runs: list[FemRun], pairing: Pairing | None = None,
                         strains=None) -> list[tuple[str, Figure | str]]:
    """``compare_regularisation_<stem>`` per specimen (its first run's stem) and the table,
    at :func:`group_strain`."""
    groups = regularisation_groups(runs, pairing)
    at = {id(g): group_strain(g, strains) for g in groups}
    rows = [band_row(g, r, at[id(g)]) for g in groups for r in g]
    return tables.grouped_items("compare_regularisation", groups,
                                lambda g: figure(g, at[id(g)]), rows, COLUMNS, HEADER, FORMATS,
                                NOTE)
