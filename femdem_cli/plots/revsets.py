"""One specimen with its REVs drawn from sets of different sizes (the paper's conclusion asks for
more REVs than two): the global curves together with the pure DEM tests of the REVs, each run's
pattern and cumulative ε_d at the strain all of them reached, and a table of each run's band
and the DEM strength of the REVs it passes through.

*Runs of one specimen from different REV sets*: FEM×DEM runs (material ``dem``) of one scheme
on one mesh (:func:`femdem_cli.analysis.runs.mesh_key`) whose elements take their REVs at
random — pattern kind ``random`` (two REVs, strong and weak) or ``draw`` (k REVs, balanced) —
with at least two different numbers of REVs among them, smallest set first.

The band (:mod:`femdem_cli.analysis.run_bands`) is measured as in :mod:`.meshes`, at the rows
nearest 1, 2, 4 and 8 % (1 %: about where the bands form) and the last row. With the pure DEM
tests of the run's REVs among the inputs (dem_biaxial files of its REV file, matched by label:
:mod:`femdem_cli.analysis.rev_source`), each localised row gets the **band REV strength** and
its **chance** (:mod:`femdem_cli.analysis.rev_strength`):
the mean DEM peak q/σ0 of the REVs of the band's Gauss points against that mean over all Gauss
points, and the share of random sets of as many elements as the band touches that are as weak.
Without a test for every REV of the run these columns are empty.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from femdem_cli.analysis import run_bands
from femdem_cli.analysis.response import common_strain, rows_near, summary
from femdem_cli.analysis.rev_source import DemFile, Pairing
from femdem_cli.analysis.rev_strength import (DRAWS, band_strength, dem_peaks, dem_tests,
                                              point_peaks)
from femdem_cli.analysis.runs import FemRun, curves, mesh_key, n_elements
from femdem_cli.plots import style, tables
from femdem_cli.plots.fem_biaxial import draw_fields, draw_pattern

RANDOM = ("random", "draw")       # pattern kinds that give each element an REV at random
STRAINS = (0.01, 0.02, 0.04, 0.08)
DEM_COLOUR = "0.65"

COLUMNS = ("specimen", "run", "pattern", "revs", "status", "axial_strain", "peak_q",
           "peak_strain", "residual_q", "at_strain", "inclination_deg", "width_elements",
           "onset_strain", "band_dem_peak", "specimen_dem_peak", "chance", "dem_steps",
           "wall_time")
HEADER = ("specimen", "run", "pattern", "REVs", "status", "ε_a reached", "peak q/σ0",
          "ε_a at peak", "residual q/σ0", "band at ε_a", "inclination (°)", "width (elements)",
          "band onset ε_a", "DEM peak q/σ0 of the band's REVs", "DEM peak q/σ0, all points",
          "chance of as weak a set", "DEM particle-steps", "wall time [s]")
FORMATS = {"axial_strain": ".4g", "peak_q": ".4g", "peak_strain": ".4g", "residual_q": ".4g",
           "at_strain": ".4g", "inclination_deg": ".1f", "width_elements": ".1f",
           "onset_strain": ".4g", "band_dem_peak": ".4f", "specimen_dem_peak": ".4f", "chance": ".3f",
           "dem_steps": ".4g", "wall_time": ".4g"}
NOTE = ("\nOne specimen, REVs drawn from sets of different sizes (femdem_cli/plots/revsets.py). "
        "Residual: mean q/σ0 over the last 2 % of a completed run. Band: measured at the row "
        "nearest each strain (femdem_cli/analysis/bands.py); an empty inclination: not "
        "localised there. DEM peak of the band's REVs: the mean pure DEM peak q/σ0 of the REVs "
        "at the band's Gauss points (top decile of ε_d), against the mean over all Gauss points; "
        f"chance: the share of {DRAWS} random sets of as many elements as the band touches "
        "whose mean DEM peak is as low or lower; empty without a DEM test of every REV of the "
        "run.\n")


def revset_groups(runs: list[FemRun]) -> list[list[FemRun]]:
    """Random/draw runs of one mesh and scheme, in first-seen order, each smallest set first;
    only groups with two set sizes or more."""
    groups: dict[tuple, list[FemRun]] = {}
    for r in runs:
        if r.material == "dem" and r.pattern in RANDOM:
            groups.setdefault((mesh_key(r), r.scheme), []).append(r)
    return [sorted(g, key=lambda r: (len(r.labels), r.stem)) for g in groups.values()
            if len({len(r.labels) for r in g}) > 1]


def tests_of(run: FemRun, dem: list[DemFile], pairing: Pairing) -> dict[str, dict]:
    """{label: pure DEM test} of ``run``'s REVs: tests of its REV file only
    (:mod:`femdem_cli.analysis.rev_source`)."""
    return dem_tests(pairing.tests(run.source, dem, run.labels, f"DEM tests of {run.name}'s REVs"))


def revset_rows(groups: list[list[FemRun]], tests) -> list[dict]:
    """``tests``: ``run -> {label: pure DEM test}`` (:func:`tests_of`)."""
    rows = []
    for group in groups:
        for r in group:
            head = {"specimen": group[0].name, "run": r.name, "pattern": r.pattern,
                    "revs": len(r.labels), "status": r.result.status, **summary(r)}
            head.pop("dem_steps_per_point")
            strength = point_peaks(r, dem_peaks(tests(r)))
            dev = np.asarray(r.result.fields["gp_dev_strain"], float)
            ks = rows_near(r, STRAINS)
            per_element = len(strength) // n_elements(r) if strength is not None else 1
            for k, b in zip(ks, run_bands.band_rows(r.result, ks)):
                band = specimen = odds = math.nan
                if strength is not None and b["localised"]:
                    band, specimen, odds = band_strength(strength, dev[k], per_element)
                rows.append({**head, "at_strain": b["axial_strain"],
                             "inclination_deg": b["inclination_deg"],
                             "width_elements": b["width_elements"],
                             "onset_strain": b["onset_strain"], "band_dem_peak": band,
                             "specimen_dem_peak": specimen, "chance": odds})
    return rows


def figure(group: list[FemRun], tests) -> Figure:
    """(a) q/σ0 and (b) ε_v against ε_a per run (gid: its stem) over the pure DEM tests of its
    REVs (gid ``dem``; ``tests``: :func:`tests_of`), then per run its REV pattern and its ε_d
    at the row nearest the strain all of them reached, those stopped for good aside
    (:func:`~femdem_cli.analysis.response.common_strain`)."""
    reach = common_strain(group)
    drawn: dict[int, dict] = {}   # each test once: two runs of one REV file share theirs
    for r in group:
        for d in tests(r).values():
            drawn.setdefault(id(d), d)
    longest = max(float(curves(r)[0][-1]) for r in group)
    widths = [4.4] + [3.6, 3.4] * len(group)
    fig = Figure(figsize=(sum(widths), 6.4), layout="constrained")
    subs = fig.subfigures(1, 1 + 2 * len(group), width_ratios=widths, wspace=0.02)
    a, b = subs[0].subplots(2, 1, sharex=True)
    for i, d in enumerate(drawn.values()):
        keep = np.asarray(d["axial_strain"], float) <= longest
        for ax, key in ((a, "q_over_p"), (b, "volumetric_strain")):
            ax.plot(np.asarray(d["axial_strain"])[keep], np.asarray(d[key])[keep],
                    color=DEM_COLOUR, lw=0.7, gid="dem",
                    label=f"pure DEM tests of the REVs ({len(drawn)})" if i == 0 and ax is a
                    else None)
    for k, r in enumerate(group):
        ea, q, ev = curves(r)
        colour = style.FALLBACK[k % len(style.FALLBACK)]
        text = f"{r.name}: {r.pattern}, {len(r.labels)} REVs{style.status_tag(r)}"
        for ax, y in ((a, q), (b, ev)):
            ax.plot(ea, y, color=colour, lw=1.6, label=text if ax is a else None, gid=r.stem)
    a.set_title(style.wrap(f"(a) {group[0].name}: REVs from sets of "
                           + ", ".join(str(len(r.labels)) for r in group), 3.4), fontsize=10)
    style.stacked_response(subs[0], a, b)
    for k, r in enumerate(group):
        pat, maps = subs[1 + 2 * k], subs[2 + 2 * k]
        draw_pattern(pat, pat.subplots(1, 1), r.result)
        pat.suptitle(style.wrap(f"({chr(99 + 2 * k)}) {r.name}", 3.4, 9), fontsize=9)
        draw_fields(maps, r.result, [int(np.argmin(np.abs(curves(r)[0] - reach)))])
        maps.suptitle(style.wrap(f"({chr(100 + 2 * k)}) " + maps.get_suptitle(), 3.4, 9),
                      fontsize=9)
    return fig


def revset_items(runs: list[FemRun], dem: list[DemFile], pairing: Pairing | None = None) -> list:
    """``compare_revsets_<stem>`` per specimen (its smallest set's run) and the table."""
    pairing = pairing or Pairing()
    groups = revset_groups(runs)
    memo: dict[int, dict] = {}

    def tests(r: FemRun) -> dict[str, dict]:
        if id(r) not in memo:
            memo[id(r)] = tests_of(r, dem, pairing)
        return memo[id(r)]
    return tables.grouped_items("compare_revsets", groups, lambda g: figure(g, tests),
                                revset_rows(groups, tests), COLUMNS, HEADER, FORMATS, NOTE)
