"""Figures and tables across the files given to one ``plot`` (paper Figs. 6, 7, 9–12, Table VI).

:func:`compare_items` is called by :func:`femdem_cli.plots.plot_files` after the per-file
figures, with every fem_biaxial and dem_biaxial input. What it draws (``<stem>``: the input's
distinct name, as the per-file figures use it):

* ``compare_fig6_<label>`` (Fig. 6): each **homogeneous FEM×DEM run** — a fem_biaxial file
  whose ``/mesh/element_rev`` holds one label and whose stored config has ``material.kind: dem``
  (the config model's default when the key is absent) — against the pure DEM test of the same
  label in every dem_biaxial input holding one of the same REVs; q/σ0 (a) and ε_v (b) against
  ε_a, curves with gids ``fem`` and ``dem``. Runs that share a label and their REV file share
  its figure, each named with its scheme (implicit, explicit): one plot of the two schemes and
  the DEM test; runs of one label from several REV files get a figure each
  (``compare_fig6_<label>_<stem>``).
* ``compare_fig7_homogeneous`` (Fig. 7): every homogeneous FEM×DEM run together (two or more),
  one curve per run (gid: its stem) in the paper's colour of its label, q/σ0 and ε_v.
* ``compare_fig8_patterns`` (Fig. 8): the distinct strong/weak layouts of the two-REV
  inhomogeneous runs, strong elements dark grey and weak ones light grey as the paper draws
  them; strong and weak are the config's ``pattern.labels`` order ([strong, weak]), so runs of
  different groups with one layout (the checkerboards, the random patterns of one seed) share a
  panel, titled with their names. Drawn when there are two layouts or more.
* ``compare_fig9-12_<stem>`` (Figs. 9–12): each **inhomogeneous run** (more than one label:
  checkerboard, random, imperfection, map) with its **homogeneous counterparts**: the
  homogeneous runs among the inputs, of the same material kind, whose label is in its
  pattern; only those on its mesh when there are any (Table VI then compares costs on one
  mesh; runs on several meshes are :mod:`.meshes`' comparison). Left: q/σ0 and ε_v against ε_a (the inhomogeneous run black, gid
  ``inhomogeneous``; each counterpart in its label's colour, gid ``homogeneous``); middle: its
  REV pattern; right: the
  cumulative deviatoric strain on the deformed mesh at the rows the ``steps``/``strains``
  options choose (default the last), as the per-file ``fields`` figure draws them. Drawn only
  when it has a counterpart (alone it is the per-file figures). The paper puts the checkerboard
  and the random specimen of a pair in one panel; here each has its own figure.
* ``compare_table6.md`` / ``.csv`` (Table VI): for each inhomogeneous run and each counterpart,
  a block of two rows: the counterpart (100 %) and the run, with wall time, DEM particle-steps
  (sum of ``/steps/dem_steps``), Newton iterations and step cuts, each also relative to the
  counterpart's, the axial strain reached and the status.
* ``compare_schemes_<stem>``, ``compare_schemes.md`` / ``.csv``: the runs of one specimen made
  with different schemes (implicit, explicit) on one plot with their cost to each strain, and
  what each cost to the strain all of them reached (:mod:`.schemes`).
* ``compare_meshes_<stem>``, ``compare_meshes.md`` / ``.csv``: one specimen on several meshes
  (the same REV layout in space, or the same pattern drawn anew on each): the curves together,
  each mesh's ε_d map at the strain all reached, and each run's band at 2, 4, 8 % with its
  width in elements and in the specimen's width, peak, residual and cost (:mod:`.meshes`).
* ``compare_revsets_<stem>``, ``compare_revsets.md`` / ``.csv``: one specimen whose elements
  take their REVs at random from sets of different sizes (``random``: two; ``draw``: k) on one
  mesh: the curves over the pure DEM tests of the REVs, each run's pattern and ε_d map, and each
  band with the mean DEM peak of the REVs it passes through against the specimen's
  (:mod:`.revsets`).
* ``compare_regularisation_<stem>``, ``compare_regularisation.md`` / ``.csv``: one specimen (any
  material) on several meshes with and without ``fem.regularisation: second_gradient``, one
  run at least with it: the ε_d excess across the band per mesh, one panel per regularisation,
  the band's width against the element size, and the table of the widths
  (:mod:`.regularisation`).

Costs come from :mod:`femdem_cli.analysis.costs` (the per-step rows, which survive an
interrupted or resumed run, else the root ``*_total`` attributes). Nothing is drawn for inputs
that do not make a pair, so a plot of unrelated files adds no comparison. Every pairing above
(a run and a DEM test, a run and its counterparts, the runs of one specimen) holds only results
of the same REVs — the same REV file by its recorded content hash
(:mod:`femdem_cli.analysis.rev_source`): a label names an REV only within its population;
results of two populations that share a label are a warning naming both files, not a pair.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from femdem_cli.analysis.costs import costs
from femdem_cli.analysis.labels import ordered
from femdem_cli.analysis.rev_source import DemFile, Pairing, of_file
from femdem_cli.analysis.runs import FemRun, curves, fem_run, mesh_key
from femdem_cli.io.dem_biaxial_file import read_runs
from femdem_cli.io.fem_file import FemResult
from femdem_cli.plots import style, tables
from femdem_cli.plots.fem_biaxial import chosen_steps, draw_elements, draw_fields, draw_pattern
from femdem_cli.plots.meshes import mesh_items
from femdem_cli.plots.regularisation import regularisation_items
from femdem_cli.plots.revsets import revset_items
from femdem_cli.plots.schemes import scheme_items

INHOMOGENEOUS_COLOUR = "k"
DEM_COLOUR = "0.45"
DEM_STYLES = ("-", ":", "-.", "--")
PANEL_IN = 4.2  # style.panels' default panel width


def counterparts(run: FemRun, runs: list[FemRun], pairing: Pairing | None = None) -> list[FemRun]:
    """The homogeneous runs of ``run``'s material whose label is in its pattern and whose REVs
    are its own (:mod:`femdem_cli.analysis.rev_source`), those on its mesh only when there are
    any (else those of other meshes, as the demo's 2 x 4 imperfection against its 1 x 2
    homogeneous runs)."""
    pairing = pairing or Pairing()
    found = [h for h in runs if h.homogeneous and h.material == run.material
             and h.labels[0] in run.labels
             and pairing.same(run.source, h.source,
                              f"{run.name} against homogeneous {h.labels[0]}")]
    key = mesh_key(run)
    found = [h for h in found if mesh_key(h) == key] or found
    return sorted(found, key=lambda h: (run.labels.index(h.labels[0]), h.stem))


def safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+=-]+", "_", text)


def _response_axes(fig, a, b, ncols: int = 2, first: tuple = ()) -> None:
    """Labels and grid of the q/σ0 (a) and ε_v (b) panels; both draw the same curves, so one
    legend under ``fig`` names them (inside, it hid the curves of a short run), ``first`` (gids)
    named first (:func:`.style.capped`)."""
    a.set_ylabel(style.two_lines(style.DEVIATOR))
    b.set_ylabel(style.two_lines(style.VOLUMETRIC))
    b.axhline(0.0, color="0.6", lw=0.6)
    for ax in (a, b):
        ax.set_xlabel(style.AXIAL_STRAIN)
        ax.grid(alpha=0.3)
    style.legend_below(fig, a, ncols, first)


# ---------------------------------------------------------------------------------- Fig. 6
def fig6(runs: list[FemRun], dem: list[tuple[str, dict]]) -> Figure:
    """The homogeneous FEM×DEM runs of one label (one, or several: e.g. the implicit and the
    explicit scheme, each named with its scheme) against the pure DEM tests of that label
    ((stem, run) pairs)."""
    label = runs[0].labels[0]
    reach = max(float(np.nanmax(curves(r)[0])) for r in runs)
    peak = max((float(d["axial_strain"][np.argmax(d["q_over_p"])]) for _, d in dem), default=reach)
    # Fig. 6 is about following the DEM test to its peak: when the runs go far past it, a third
    # panel shows the curves up to 1.5 times the peak strain, where the whole run squeezes them
    zoom = reach > 3.0 * peak > 0.0
    fig, axes = style.panels(3 if zoom else 2)
    a, b = axes[:2]
    q_axes = (a, axes[2]) if zoom else (a,)
    for k, run in enumerate(runs):
        ea, q, ev = curves(run)
        colour = style.colour(label) if len(runs) == 1 else style.FALLBACK[k % len(style.FALLBACK)]
        text = f"FEM×DEM {run.name}" + (f" ({run.scheme})" if len(runs) > 1 else "")
        for ax, y in [(b, ev)] + [(ax, q) for ax in q_axes]:
            ax.plot(ea, y, color=colour, lw=2.0 if len(runs) == 1 else 1.5,
                    label=text + style.status_tag(run), gid="fem")
    for n, (stem, d) in enumerate(dem):
        tag = f"pure DEM {label}" + (f" ({stem})" if len(dem) > 1 else "")
        for ax, key in [(b, "volumetric_strain")] + [(ax, "q_over_p") for ax in q_axes]:
            ax.plot(d["axial_strain"], d[key], color=DEM_COLOUR, lw=1.0,
                    ls=DEM_STYLES[n % len(DEM_STYLES)], label=tag, gid="dem")
    a.set_title(style.wrap(f"(a) {label}: FEM×DEM against pure DEM",
                           PANEL_IN - style.AXIS_LABELS_IN), fontsize=10)
    b.set_title("(b) volumetric strain", fontsize=10)
    _response_axes(fig, a, b, first=("dem",))   # many runs of a label: the DEM test named
    if zoom:
        c = axes[2]
        c.set_xlim(0.0, 1.5 * peak)
        c.set_title(style.wrap(f"(c) q/σ0 to 1.5 × the DEM peak strain ({100 * peak:.2f} %)",
                               PANEL_IN - style.AXIS_LABELS_IN), fontsize=10)
        c.set_xlabel(style.AXIAL_STRAIN)
        c.grid(alpha=0.3)
    return fig


# ---------------------------------------------------------------------------------- Fig. 7
FIG7_COLUMNS = 3


def fig7(runs: list[FemRun]) -> Figure:
    """Every homogeneous FEM×DEM run together, in label order. More runs than its legend can
    name (a plot of 200 files) are drawn in their label's colour, one entry per label with its
    count: names nobody could match to 200 curves of six colours would say nothing."""
    order = ordered({r.labels[0] for r in runs})
    runs = sorted(runs, key=lambda r: (order.index(r.labels[0]), r.stem))
    count = {lab: sum(r.labels[0] == lab for r in runs) for lab in order}
    shared = {lab for lab, n in count.items() if n > 1}
    fig, (a, b) = style.panels(2)
    by_label = len(runs) > style.legend_rows(fig) * FIG7_COLUMNS
    named: set[str] = set()
    for k, r in enumerate(runs):
        lab = r.labels[0]
        ea, q, ev = curves(r)
        if by_label:
            text = "_nolegend_" if lab in named else f"{lab} ({count[lab]} runs)"
            named.add(lab)
            colour, ls = style.colour(lab, order.index(lab)), style.linestyle(lab)
        else:
            text = (f"{lab} ({r.name})" if lab in shared else lab) + style.status_tag(r)
            # a label met twice (two runs of one REV) gets distinct fallback colours
            colour = (style.FALLBACK[k % len(style.FALLBACK)] if lab in shared
                      else style.colour(lab, k))
            ls = "-" if lab in shared else style.linestyle(lab)
        for ax, y in ((a, q), (b, ev)):
            ax.plot(ea, y, color=colour, ls=ls, lw=1.0 if by_label else 1.5, label=text,
                    gid=r.stem)
    a.set_title(f"(a) homogeneous FEM×DEM specimens ({len(runs)})", fontsize=10)
    b.set_title("(b) volumetric strain", fontsize=10)
    _response_axes(fig, a, b, ncols=FIG7_COLUMNS)
    return fig


# ------------------------------------------------------------------------------ Figs. 9–12
FIG9_HEIGHT = 6.4
RESPONSE_IN = 4.4   # the q/σ0 and ε_v column
LEGEND_IN = 1.1     # the pattern's label legend
COLORBAR_IN = 1.3   # the maps' colour bar and its label
MESH_MIN_IN, MESH_MAX_IN = 2.4, 5.0


def _mesh_width(result: FemResult, height: float) -> float:
    """Width [in] of one mesh panel ``height`` tall (less titles and tick labels), clamped:
    a tall specimen gets a narrow panel rather than a map shrunk into a wide one."""
    xy = np.asarray(result.mesh["nodes"], float)
    span = xy.max(axis=0) - xy.min(axis=0)
    aspect = float(span[0] / span[1]) if span[1] > 0 else 1.0
    return min(max((height - 2.0) * aspect + 0.9, MESH_MIN_IN), MESH_MAX_IN)


def fig9_12(run: FemRun, homs: list[FemRun], rows: list[int],
            deformation_scale: float = 1.0) -> Figure:
    """An inhomogeneous run with its homogeneous counterparts, its pattern and its maps."""
    # mesh panels as tall as the response column (aspect ratio kept), the pattern and each
    # map equally wide: the pattern's legend and the maps' colour bar get their own room
    width = _mesh_width(run.result, FIG9_HEIGHT)
    widths = [RESPONSE_IN, width + LEGEND_IN, width * len(rows) + COLORBAR_IN]
    fig = Figure(figsize=(sum(widths), FIG9_HEIGHT), layout="constrained")
    left, middle, right = fig.subfigures(1, 3, width_ratios=widths, wspace=0.02)
    a, b = left.subplots(2, 1, sharex=True)
    ea, q, ev = curves(run)
    for ax, y in ((a, q), (b, ev)):
        ax.plot(ea, y, color=INHOMOGENEOUS_COLOUR, lw=2.0,
                label=f"{run.name} ({run.pattern}){style.status_tag(run)}", gid="inhomogeneous")
    for k, h in enumerate(homs):
        lab = h.labels[0]
        hea, hq, hev = curves(h)
        for ax, y in ((a, hq), (b, hev)):
            ax.plot(hea, y, color=style.colour(lab, k), ls=style.linestyle(lab), lw=1.2,
                    label=f"homogeneous {lab}{style.status_tag(h)}", gid="homogeneous")
    _response_axes(left, a, b, ncols=1)
    a.set_xlabel("")
    a.set_title(style.wrap(f"(a) {run.name} and its homogeneous specimens",
                           RESPONSE_IN - style.AXIS_LABELS_IN),
                fontsize=10)
    (p,) = middle.subplots(1, 1, squeeze=False)[0]
    draw_pattern(middle, p, run.result)
    # centred on its axes, with the legend's room to the right
    p.set_title(style.wrap(f"(b) REV pattern: {run.pattern}", width), fontsize=10)
    maps = draw_fields(right, run.result, rows, deformation_scale)
    # the maps' title is one long line: wrapped to their width, else cut at the figure edge
    right.suptitle(style.wrap(right.get_suptitle(), widths[2], 10), fontsize=10)
    for ax in maps:
        ax.set_title(ax.get_title(), fontsize=9)
    return fig


STRONG_GREY, WEAK_GREY = "0.35", "0.82"  # the paper's Fig. 8: dark strong, light weak


def layouts(runs: list[FemRun]) -> list[tuple[np.ndarray, list[FemRun]]]:
    """(weak mask per element, the runs with it) of each distinct layout among the two-REV
    inhomogeneous runs whose config names [strong, weak], in first-seen order."""
    found: list[tuple[np.ndarray, list[FemRun]]] = []
    for r in runs:
        if r.homogeneous or len(r.roles) != 2 or set(r.roles) != set(r.labels):
            continue
        weak = np.array([str(lab) == r.roles[1] for lab in r.result.mesh["element_rev"]])
        for mask, members in found:
            if np.array_equal(mask, weak):
                members.append(r)
                break
        else:
            found.append((weak, [r]))
    return found


def fig8(groups: list[tuple[np.ndarray, list[FemRun]]]) -> Figure:
    """One panel per layout: strong elements dark, weak light, the runs that use it."""
    width = _mesh_width(groups[0][1][0].result, FIG9_HEIGHT)
    fig = Figure(figsize=(width * len(groups) + LEGEND_IN, FIG9_HEIGHT), layout="constrained")
    axes = fig.subplots(1, len(groups), squeeze=False)[0]
    for k, (ax, (weak, members)) in enumerate(zip(axes, groups)):
        draw_elements(ax, members[0].result.mesh,
                      [WEAK_GREY if w else STRONG_GREY for w in weak])
        names = ", ".join(m.name for m in members)
        ax.set_title(style.wrap(f"({chr(97 + k)}) {members[0].pattern}: {int(weak.sum())} of "
                                f"{len(weak)} weak\n{names}", width, 9), fontsize=9)
    for ax in axes[1:]:
        ax.set_ylabel("")
    fig.legend(handles=[Patch(facecolor=STRONG_GREY, edgecolor="k", label="strong REV"),
                        Patch(facecolor=WEAK_GREY, edgecolor="k", label="weak REV")],
               loc="outside right center", fontsize=8)
    return fig


# ------------------------------------------------------------------------------- Table VI
TABLE6_COLUMNS = ("comparison", "specimen", "pattern", "revs", "status", "axial_strain",
                  "wall_time", "time_cost_pct", "dem_steps", "dem_steps_pct", "iterations",
                  "iterations_pct", "step_cuts")
TABLE6_HEADER = ("comparison", "specimen", "pattern", "REVs", "status", "ε_a reached",
                 "wall time [s]", "time cost [%]", "DEM particle-steps", "particle-steps [%]",
                 "Newton iterations", "iterations [%]", "step cuts")
TABLE6_FORMATS = {"axial_strain": ".4g", "wall_time": ".3g", "time_cost_pct": ".3g",
                  "dem_steps": ".4g", "dem_steps_pct": ".3g", "iterations_pct": ".3g"}


def _pct(x: float, ref: float) -> float:
    return 100.0 * x / ref if ref and math.isfinite(ref) and math.isfinite(x) else math.nan


def _count(x: float):
    return int(x) if math.isfinite(x) else ""


def table6_rows(pairs: list[tuple[FemRun, list[FemRun]]]) -> list[dict]:
    rows = []
    for run, homs in pairs:
        mine = costs(run)
        for h in homs:
            ref = costs(h)
            for r, c in ((h, ref), (run, mine)):
                rows.append({"comparison": f"{run.name} vs {h.name}", "specimen": r.name,
                             "pattern": r.pattern, "revs": "/".join(r.labels),
                             "status": r.result.status, "axial_strain": c["axial_strain"],
                             "wall_time": c["wall_time"],
                             "time_cost_pct": _pct(c["wall_time"], ref["wall_time"]),
                             "dem_steps": c["dem_steps"],
                             "dem_steps_pct": _pct(c["dem_steps"], ref["dem_steps"]),
                             "iterations": _count(c["iterations"]),
                             "iterations_pct": _pct(c["iterations"], ref["iterations"]),
                             "step_cuts": _count(c["step_cuts"])})
    return rows


TABLE6_NOTE = ("\nTime cost of each run relative to the homogeneous specimen of its comparison "
               "(= 100 %), as paper Table VI. Compare runs that reached the same axial strain: "
               "one that stopped early (status other than completed) cost less for doing less.\n")


# ------------------------------------------------------------------------------ entry point
def by_revs(runs: list[FemRun]) -> list[list[FemRun]]:
    """``runs`` split by the REV file each read, in first-seen order."""
    found: dict = {}
    for r in runs:
        found.setdefault(r.revs, []).append(r)
    return list(found.values())


def compare_items(inputs: list[tuple[Path, str, str]], steps=None, strains=None,
                  deformation_scale: float = 1.0, warn=None,
                  **_) -> list[tuple[str, Figure | str]]:
    """Cross-file figures and tables of ``inputs`` ((path, kind, stem) of every input);
    ``warn`` is told each pair of files not compared for their REVs (:mod:`.rev_source`)."""
    pairing = Pairing(warn)
    fem = [fem_run(p, stem) for p, kind, stem in inputs if kind == "fem_biaxial"]
    dem = [DemFile(stem, p, read_runs(p), of_file(p, "dem_biaxial"))
           for p, kind, stem in inputs if kind == "dem_biaxial"]
    items: list[tuple[str, Figure | str]] = []
    homs = [r for r in fem if r.homogeneous and r.material == "dem"]
    for lab in ordered({r.labels[0] for r in homs}):
        # one figure per REV file: runs of another population's label are other REVs
        groups = by_revs([r for r in homs if r.labels[0] == lab])
        for group in groups:
            tests = pairing.tests(group[0].source, dem, [lab], f"Fig. 6 of {lab}")
            if tests:
                name = f"compare_fig6_{safe(lab)}" + (f"_{group[0].stem}" if len(groups) > 1
                                                      else "")
                items.append((name, fig6(group, tests)))
    if len(homs) > 1:
        items.append(("compare_fig7_homogeneous", fig7(homs)))
    groups = layouts(fem)
    if len(groups) > 1:
        items.append(("compare_fig8_patterns", fig8(groups)))
    pairs = [(r, counterparts(r, fem, pairing)) for r in fem if not r.homogeneous]
    pairs = [(r, hs) for r, hs in pairs if hs]
    for r, hs in pairs:
        rows = chosen_steps(r.result, steps, strains)
        items.append((f"compare_fig9-12_{r.stem}", fig9_12(r, hs, rows, float(deformation_scale))))
    if pairs:
        rows = table6_rows(pairs)
        items.append(("compare_table6.md", tables.markdown(rows, TABLE6_COLUMNS, TABLE6_HEADER,
                                                          TABLE6_FORMATS, ".4g") + TABLE6_NOTE))
        items.append(("compare_table6.csv", tables.csv(rows, TABLE6_COLUMNS)))
    return (items + scheme_items(fem, pairing) + mesh_items(fem, pairing)
            + revset_items(fem, dem, pairing) + regularisation_items(fem, pairing, strains))
