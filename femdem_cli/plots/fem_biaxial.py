"""Figures of a fem_biaxial.h5 (SPEC §9, paper Figs. 8–12): global response, Newton convergence,
REV pattern map and cumulative deviatoric strain maps on the deformed mesh.

* ``response``: q/σ0 and ε_v against ε_a (two panels), the peak q dotted.
* ``convergence``: Newton iterations per step and the step size Δ (the top-displacement
  increment of the step, as ``fem.initial_step``/``min_step``/``max_step`` are given; log scale)
  against ε_a at the end of each step. Row 0 (the initial state) is left out. When
  ``/steps/step_cuts`` exists, a step that converged only after n > 0 cuts is marked (red ×)
  at its converged point on both panels.
* ``pattern``: the REV label of each element on the undeformed mesh (Fig. 8), one colour per
  label (the paper's six labels keep their colours of :mod:`.style`), legend.
* ``fields``: cumulative deviatoric strain on the deformed mesh (Figs. 9–12), one panel per
  chosen step (default: the last). Each Q8 element is drawn as the polygon through its eight
  nodes in boundary order (corner 0, mid 4, corner 1, mid 5, 2, 6, 3, 7: see
  :mod:`femdem_cli.fem.element_q8`) at reference position + displacement, coloured by the
  **mean of its four Gauss-point values** (Gauss point g = 4e + k, :mod:`femdem_cli.fem.mesh`).
  Element means rather than a smoothed field: they are the stored values, with no interpolation
  that could blur or invent a shear band one element wide. The panels share one colour scale.
* ``localisation``: Rice's indicator on the deformed mesh at the first step where a Gauss point
  loses ellipticity (:mod:`.localisation`), with its minimum against ε_a.
* ``band.md`` / ``band.csv``: the shear band measured at the mapped rows and the last
  (:mod:`femdem_cli.analysis.run_bands`); the ``fields`` maps draw its line (dashed) when the
  specimen is localised.
* ``regularisation``: only for a run made with ``fem.regularisation: second_gradient``: v's
  shear strain, the double stress |τ| and |v − ∇u| on the deformed mesh at the band's onset and
  the last row (:mod:`.second_gradient`).

Options (others are ignored): ``steps=[k, ...]`` rows to map (negative counts from the end),
``strains=[ε_a, ...]`` the rows nearest to those axial strains (added to ``steps``),
``deformation_scale`` (default 1: the true deformed shape) magnifies the displacement drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from femdem_cli.analysis import run_bands
from femdem_cli.analysis.second_gradient import has_fields as sg_fields
from femdem_cli.errors import InputError
from femdem_cli.io.fem_file import FemResult, read_fem
from femdem_cli.plots import second_gradient, style, tables
from femdem_cli.plots.localisation import localisation_figure
from femdem_cli.plots.mesh_maps import (draw_band_line, draw_map, element_means, element_outlines,
                                        label_colours, mesh_axes, row_title, shared_norm)

DEV_STRAIN = "cumulative deviatoric strain ε_d"
ITERATIONS = "Newton iterations per step"
STEP_SIZE = "step size Δ (top-displacement increment)"
CUT_COLOUR = "#c0392b"


# ------------------------------------------------------------------------------------ data
def chosen_steps(result: FemResult, steps=None, strains=None) -> list[int]:
    """Rows to map: ``steps`` (negative from the end) and the rows nearest to ``strains``;
    the last row when neither is given. Sorted, without repeats."""
    n = result.n_steps
    rows = []
    for k in steps or []:
        k = int(k)
        if not -n <= k < n:
            raise InputError(f"{result.path}: no step {k} (the file has steps 0 to {n - 1})")
        rows.append(k % n)
    ea = np.asarray(result.steps["axial_strain"], dtype=float)
    for e in strains or []:
        rows.append(int(np.argmin(np.abs(ea - float(e)))))
    return sorted(set(rows)) if rows else [n - 1]


def _fem_settings(result: FemResult) -> dict:
    """The stored config's ``fem`` section ({} if it cannot be read)."""
    try:
        cfg = yaml.safe_load(str(result.attrs.get("config", ""))) or {}
        return dict(cfg.get("fem") or {})
    except (yaml.YAMLError, AttributeError, TypeError, ValueError):
        return {}


# ---------------------------------------------------------------------------------- figures
def _finish_strain_axes(*axes) -> None:
    """Common x axis (axial strain), grid and legend of the panels plotted against ε_a."""
    for ax in axes:
        ax.set_xlabel(style.AXIAL_STRAIN)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)


def response_figure(result: FemResult) -> Figure:
    """q/σ0 against ε_a and ε_v against ε_a."""
    s = result.steps
    ea = np.asarray(s["axial_strain"], dtype=float)
    name = result.path.stem
    fig, (a, b) = style.panels(2)
    a.plot(ea, s["q_over_p"], color="k", lw=1.5, marker=".", ms=3, label=name, gid="curve")
    q = np.asarray(s["q_over_p"], dtype=float)
    if len(q) and np.isfinite(q).any():
        k = int(np.nanargmax(q))
        a.scatter([ea[k]], [q[k]], color="k", s=20, zorder=3, gid="peak")
    a.set_ylabel(style.two_lines(style.DEVIATOR))
    a.set_title(f"(a) global response{style.status_note(result)}", fontsize=10)
    b.plot(ea, s["volumetric_strain"], color="k", lw=1.5, marker=".", ms=3, label=name,
           gid="curve")
    b.axhline(0.0, color="0.6", lw=0.6)
    b.set_ylabel(style.two_lines(style.VOLUMETRIC))
    b.set_title("(b) volumetric strain", fontsize=10)
    _finish_strain_axes(a, b)
    return fig


def convergence_figure(result: FemResult) -> Figure:
    """Newton iterations and step size per step against ε_a; steps that needed cuts marked."""
    s = result.steps
    ea = np.asarray(s["axial_strain"], dtype=float)[1:]
    it = np.asarray(s["iterations"], dtype=float)[1:]
    size = np.asarray(s["step_size"], dtype=float)[1:]
    fig, (a, b) = style.panels(2)
    a.plot(ea, it, color="k", lw=1.0, marker="o", ms=3, label="iterations", gid="curve")
    b.plot(ea, size, color="k", lw=1.0, marker="o", ms=3, label="step size", gid="curve")
    if len(size) and np.all(size > 0):
        b.set_yscale("log")
    fem = _fem_settings(result)
    for key, ls in (("min_step", ":"), ("max_step", "--")):
        if isinstance(fem.get(key), (int, float)):
            b.axhline(float(fem[key]), color="0.5", lw=0.8, ls=ls, label=key, gid=key)
    if isinstance(fem.get("max_iterations"), (int, float)):
        a.axhline(float(fem["max_iterations"]), color="0.5", lw=0.8, ls="--",
                  label="max_iterations", gid="max_iterations")
    if "step_cuts" in s:
        cuts = np.asarray(s["step_cuts"], dtype=float)[1:]
        hit = cuts > 0
        if hit.any():
            total = int(cuts[hit].sum())
            lab = f"converged after cuts ({total} in all)"
            for ax, y in ((a, it), (b, size)):
                ax.scatter(ea[hit], y[hit], marker="x", s=40, color=CUT_COLOUR, zorder=3,
                           label=lab, gid="cuts")
    a.set_ylabel(ITERATIONS)
    a.set_title(f"(a) Newton iterations{style.status_note(result)}", fontsize=10)
    b.set_ylabel(STEP_SIZE)
    b.set_title("(b) adaptive step size", fontsize=10)
    _finish_strain_axes(a, b)
    return fig


def draw_elements(ax, mesh: dict, facecolors: list) -> None:
    """The undeformed mesh into ``ax``, element e filled with ``facecolors[e]``."""
    outlines = element_outlines(mesh["nodes"], mesh["elements"])
    ax.add_collection(PolyCollection(outlines, facecolors=facecolors, edgecolors="k",
                                     linewidths=0.6, gid="elements"))
    mesh_axes(ax, outlines)


def draw_pattern(fig, ax, result: FemResult) -> None:
    """The REV label of each element on the undeformed mesh into ``ax``, legend on ``fig`` (a
    Figure or SubFigure)."""
    labels = [str(lab) for lab in result.mesh["element_rev"]]
    colours = label_colours(labels)
    draw_elements(ax, result.mesh, [colours[lab] for lab in labels])
    ax.set_title(f"REV pattern ({len(labels)} elements)", fontsize=10)
    counts = {lab: labels.count(lab) for lab in colours}
    handles = [Patch(facecolor=c, edgecolor="k", label=f"{lab} ({counts[lab]})")
               for lab, c in colours.items()]
    fig.legend(handles=handles, loc="outside right center", fontsize=8)


def pattern_figure(result: FemResult) -> Figure:
    """REV label of each element on the undeformed mesh (paper Fig. 8)."""
    fig, (ax,) = style.panels(1, width=4.4, height=4.6)
    draw_pattern(fig, ax, result)
    return fig


def draw_fields(fig, result: FemResult, rows: list[int], deformation_scale: float = 1.0) -> list:
    """Cumulative deviatoric strain (element means) on the deformed mesh, one panel per row,
    drawn into ``fig`` (a Figure or SubFigure: its suptitle and colour bar); returns the axes."""
    if "gp_dev_strain" not in result.fields or "displacement" not in result.fields:
        raise InputError(f"{result.path}: has no gp_dev_strain/displacement fields to map")
    ne = len(result.mesh["elements"])
    values = [element_means(result.fields["gp_dev_strain"][k], ne) for k in rows]
    norm = shared_norm(values)
    axes = list(fig.subplots(1, len(rows), squeeze=False)[0])
    coll = None
    for ax, k, v in zip(axes, rows, values):
        coll, outlines = draw_map(ax, result, k, v, norm, deformation_scale)
        band = run_bands.measure_row(result, k)
        title = row_title(result, k)
        if band.localised and deformation_scale == 1.0:   # the line is in the true geometry
            draw_band_line(ax, band, outlines)
            title += f"\nband {band.inclination:.0f}°, {band.width:.1f} elements"
        ax.set_title(title, fontsize=10)
    for ax in axes[1:]:
        ax.set_ylabel("")
    title = DEV_STRAIN + " (element means of the 4 Gauss points)"
    if deformation_scale != 1.0:
        title += f", displacement ×{deformation_scale:g}"
    width = fig.get_figwidth() if hasattr(fig, "get_figwidth") else 3.2 * len(rows)  # SubFigure
    fig.suptitle(style.wrap(title + style.status_note(result), width), fontsize=10)
    fig.colorbar(coll, ax=axes, label=DEV_STRAIN, shrink=0.9)
    return axes


def fields_figure(result: FemResult, rows: list[int], deformation_scale: float = 1.0) -> Figure:
    """Cumulative deviatoric strain (element means) on the deformed mesh, one panel per row."""
    fig = Figure(figsize=(3.2 * len(rows), 4.6), layout="constrained")
    draw_fields(fig, result, rows, deformation_scale)
    return fig


def plot_fem_biaxial(path: Path, steps: list[int] | None = None,
                     strains: list[float] | None = None, deformation_scale: float = 1.0,
                     **_) -> list[tuple[str, Figure]]:
    result = read_fem(path)
    rows = chosen_steps(result, steps, strains)
    items = [("response", response_figure(result)),
             ("convergence", convergence_figure(result)),
             ("pattern", pattern_figure(result)),
             ("fields", fields_figure(result, rows, float(deformation_scale)))]
    if "gp_localisation" in result.fields:  # every file of this schema; older ones lack it
        items.append(("localisation", localisation_figure(result, float(deformation_scale))))
        rows = run_bands.band_rows(result, sorted(set(chosen_steps(result, steps, strains))
                                                  | {result.n_steps - 1}))
        items.append(("band.md", tables.markdown(rows, BAND_COLUMNS, BAND_HEADER,
                                                 BAND_FORMATS, ".4g") + BAND_NOTE))
        items.append(("band.csv", tables.csv(rows, BAND_COLUMNS)))
    if sg_fields(result):        # a run made with fem.regularisation: second_gradient
        items.append(("regularisation",
                      second_gradient.fields_figure(result, float(deformation_scale))))
    return items


BAND_COLUMNS = ("axial_strain", "localised", "contrast", "inclination_deg", "width_elements",
                "through_weak", "weak_share", "onset_strain", "ellipticity_lost_strain",
                "first_loss_in_weak")
BAND_HEADER = ("ε_a", "localised", "ε_d contrast", "inclination (°)", "width (elements)",
               "through weak", "weak share of band", "band onset ε_a", "ellipticity lost at ε_a",
               "first loss in weak")
BAND_FORMATS = {"inclination_deg": ".1f", "width_elements": ".1f", "contrast": ".2f",
                "weak_share": ".2f"}
BAND_NOTE = ("\nBand measured from the cumulative ε_d of the row (femdem_cli/analysis/bands.py: top "
             "decile, Hough strip and centre line, FWHM width); onset: the first of three rows "
             "whose ε_d increment has a top decile ≥ 2 × its mean; ellipticity lost: the first "
             "row with a Gauss point whose step secant operator has det A ≤ 0 (row 0 left out).\n")
