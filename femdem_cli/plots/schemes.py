"""Implicit against explicit: the runs of one specimen made with different schemes, on one plot,
and what each cost to the strain they all reached, the runs stopped for good aside
(:func:`femdem_cli.analysis.response.common_strain`: a run unstable after one row is listed
apart with its status rather than pulling the comparison down to where it broke).

A *specimen* is a FEM×DEM mesh and its REV layout: runs whose mesh
(:func:`femdem_cli.analysis.runs.mesh_key`: node coordinates and elements) and
``/mesh/element_rev`` are equal, whose material is ``dem`` and whose REVs come from one file
(:mod:`femdem_cli.analysis.rev_source`). A group of them is drawn when it
holds more than one scheme (:func:`scheme_groups`). The cost of a run to a strain is
:func:`femdem_cli.analysis.costs.cost_to` (its rows' ``dem_steps`` and ``wall_time`` up to that
strain, the row that crosses it counted in proportion: rows are what survive an interrupted or
resumed run, the ``*_total`` attributes are not). The difference of two curves is
:func:`femdem_cli.analysis.response.rms_difference`: the RMS of q/σ0 over the common range, at
the reference run's rows, the other run interpolated linearly there.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from femdem_cli.analysis.costs import cost_to, cumulative
from femdem_cli.analysis.response import common_strain, rms_difference, short_runs
from femdem_cli.analysis.rev_source import Pairing
from femdem_cli.analysis.runs import FemRun, curves, mesh_key
from femdem_cli.plots import style, tables

COLUMNS = ("specimen", "run", "scheme", "status", "axial_strain", "common_strain", "dem_steps",
           "dem_steps_pct", "wall_time", "wall_time_pct", "rms_q")
HEADER = ("specimen", "run", "scheme", "status", "ε_a reached", "to ε_a", "DEM particle-steps",
          "particle-steps [%]", "wall time [s]", "wall time [%]", "RMS Δq/σ0")
FORMATS = {"axial_strain": ".4g", "common_strain": ".4g", "dem_steps": ".4g",
           "dem_steps_pct": ".3g", "wall_time": ".4g", "wall_time_pct": ".3g", "rms_q": ".3g"}
NOTE = ("\nEach specimen's runs to the strain all of them reached (to ε_a), the runs stopped "
        "for good (unstable, min_step_reached) aside; particle-steps and wall time relative to "
        "the group's reference, its first run that reached that strain, explicit first "
        "(= 100 %); RMS Δq/σ0: q/σ0 of the run against the reference over 0 to that strain. A "
        "run stopped for good short of that strain is listed after its group's (to ε_a —) with "
        "its status and its cost to where it stopped, not compared. Wall times compare only "
        "between runs on one machine under the same load.\n")


def _specimen(run: FemRun) -> tuple:
    return mesh_key(run) + (tuple(str(lab) for lab in run.result.mesh["element_rev"]),)


def scheme_groups(runs: list[FemRun], pairing: Pairing | None = None) -> list[list[FemRun]]:
    """The FEM×DEM runs of each specimen, of one REV file (:mod:`femdem_cli.analysis.rev_source`),
    that was run with more than one scheme, in first-seen order, each group sorted explicit
    first (its reference), then by stem. A specimen's runs of other REV files are warned
    about, not compared."""
    pairing = pairing or Pairing()
    found: dict[tuple, list[FemRun]] = {}
    for r in runs:
        if r.material == "dem":
            found.setdefault(_specimen(r), []).append(r)
    groups = []
    for g in found.values():
        if len({r.scheme for r in g}) < 2:
            continue
        parts: dict = {}
        for r in g:
            pairing.same(g[0].source, r.source, "one specimen, two schemes")  # warns if not
            parts.setdefault(r.revs, []).append(r)
        groups += [sorted(p, key=lambda r: (r.scheme != "explicit", r.scheme, r.stem))
                   for p in parts.values() if len({r.scheme for r in p}) > 1]
    return groups


def scheme_rows(groups: list[list[FemRun]]) -> list[dict]:
    """Per group, its runs compared to their common strain, then the runs stopped for good
    short of it, apart: their cost to where they stopped, nothing compared."""
    rows = []
    for group in groups:
        reach = common_strain(group)
        short = short_runs(group, reach)
        compared = [r for r in group if r not in short]
        ref = compared[0]
        ref_steps, ref_wall = cost_to(ref, reach)
        for r in compared + short:
            ea = float(np.nanmax(curves(r)[0]))
            apart = r in short
            steps, wall = cost_to(r, ea if apart else reach)
            rows.append({"specimen": "/".join(group[0].labels), "run": r.name, "scheme": r.scheme,
                         "status": r.result.status, "axial_strain": ea,
                         "common_strain": math.nan if apart else reach, "dem_steps": steps,
                         "dem_steps_pct": math.nan if apart or not ref_steps
                         else 100.0 * steps / ref_steps,
                         "wall_time": wall,
                         "wall_time_pct": math.nan if apart or not ref_wall
                         else 100.0 * wall / ref_wall,
                         "rms_q": math.nan if apart else rms_difference(r, ref, reach)})
    return rows


def figure(group: list[FemRun]) -> Figure:
    """(a) q/σ0, (b) ε_v and (c) cumulative particle-steps against ε_a of each run of one
    specimen (gid: its stem), a dotted line at the strain all of them reached."""
    fig, (a, b, c) = style.panels(3)
    reach = common_strain(group)
    for k, r in enumerate(group):
        ea, q, ev = curves(r)
        colour = style.FALLBACK[k % len(style.FALLBACK)]
        text = f"{r.name} ({r.scheme}){style.status_tag(r)}"
        steps = cumulative(r, "dem_steps")
        for ax, y in ((a, q), (b, ev)):
            ax.plot(ea, y, color=colour, lw=1.5, label=text, gid=r.stem)
        c.plot(ea[1:], steps[1:], color=colour, lw=1.5, gid=r.stem)
    specimen = "/".join(group[0].labels)
    a.set_title(style.wrap(f"(a) {specimen}: the schemes on one specimen",
                           4.2 - style.AXIS_LABELS_IN), fontsize=10)
    b.set_title("(b) volumetric strain", fontsize=10)
    c.set_title("(c) cost to each strain", fontsize=10)
    a.set_ylabel(style.two_lines(style.DEVIATOR))
    b.set_ylabel(style.two_lines(style.VOLUMETRIC))
    c.set_ylabel("DEM particle-steps")
    c.set_yscale("log")
    for ax in (a, b, c):
        ax.axvline(reach, color="0.5", ls=":", lw=1.0)
        ax.set_xlabel(style.AXIAL_STRAIN)
        ax.grid(alpha=0.3)
    style.legend_below(fig, a, 2)
    return fig


def scheme_items(runs: list[FemRun],
                 pairing: Pairing | None = None) -> list[tuple[str, Figure | str]]:
    """``compare_schemes_<stem>`` per specimen (its first run's stem), and the cost table."""
    groups = scheme_groups(runs, pairing)
    return tables.grouped_items("compare_schemes", groups, figure, scheme_rows(groups), COLUMNS,
                                HEADER, FORMATS, NOTE)
