"""One specimen on several meshes (the paper's conclusion asks for a finer one): the global
curves together, the cumulative ε_d of each mesh at the strain all of them reached, and a table
of each run's band measured at the same strains and its cost.

*One specimen on several meshes*: FEM×DEM runs (material ``dem``) of one scheme and one outline
(the nodes' bounding box, to 1e-9 of its size) with different numbers of elements, whose REV
layouts are

* the same in space: every element of the finer mesh carries the label of the coarser element
  its centre lies in (homogeneous specimens; an imperfection drawn as a map on the finer mesh
  over the coarse element it stands for), or
* the same pattern drawn anew on each mesh: pattern kind checkerboard, random or draw with the
  same ``pattern.labels`` (the layouts differ element by element, the specimen kind does not).

The band (:mod:`femdem_cli.analysis.run_bands`) is measured at the rows nearest 2, 4 and 8 %
axial strain that the run reached (a row within half a row spacing of the strain,
:func:`femdem_cli.analysis.response.rows_near`) and at its last row; its width is given
in elements and as a fraction of the specimen's width: a band as narrow as the mesh lets it be
keeps its width in elements and halves in the specimen when the mesh is refined twice over —
the mesh dependence of a local continuum.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from femdem_cli.analysis import run_bands
from femdem_cli.analysis.response import common_strain, row_nearest, rows_near, summary
from femdem_cli.analysis.rev_source import Pairing
from femdem_cli.analysis.runs import FemRun, curves, n_elements, stored_config
from femdem_cli.plots import style, tables
from femdem_cli.plots.fem_biaxial import draw_fields

BAND_STRAINS = (0.02, 0.04, 0.08)
REDRAWN = ("checkerboard", "random", "draw")   # pattern kinds drawn anew on every mesh

COLUMNS = ("specimen", "run", "mesh", "gauss_points", "status", "axial_strain", "peak_q",
           "peak_strain", "residual_q", "at_strain", "inclination_deg", "width_elements",
           "width_fraction", "weak_share", "onset_strain", "dem_steps", "dem_steps_per_point",
           "wall_time")
HEADER = ("specimen", "run", "mesh", "Gauss points", "status", "ε_a reached", "peak q/σ0",
          "ε_a at peak", "residual q/σ0", "band at ε_a", "inclination (°)", "width (elements)",
          "width / specimen width", "weak share of band", "band onset ε_a", "DEM particle-steps",
          "particle-steps per Gauss point", "wall time [s]")
FORMATS = {"axial_strain": ".4g", "peak_q": ".4g", "peak_strain": ".4g", "residual_q": ".4g",
           "at_strain": ".4g", "inclination_deg": ".1f", "width_elements": ".1f",
           "width_fraction": ".3f", "weak_share": ".2f", "onset_strain": ".4g",
           "dem_steps": ".4g", "dem_steps_per_point": ".4g", "wall_time": ".4g"}
NOTE = ("\nOne specimen on several meshes (femdem_cli/plots/meshes.py). Residual: mean q/σ0 over "
        "the last 2 % of axial strain reached. Band: measured at the row nearest each strain "
        "(femdem_cli/analysis/bands.py); an empty inclination: not localised there "
        "(ε_d contrast below 2). Width / specimen width = width in elements × element size / "
        "specimen width. Wall times compare only between runs on one machine under one load.\n")


def _extent(run: FemRun) -> tuple:
    nodes = np.asarray(run.result.mesh["nodes"], float)
    lo, hi = nodes.min(axis=0), nodes.max(axis=0)
    size = float(np.max(hi - lo)) or 1.0
    return tuple(np.round(np.concatenate([lo, hi]) / size, 9))


def element_boxes(run: FemRun) -> tuple[np.ndarray, np.ndarray]:
    """(ne, 2) lower and upper corners of each element's corner nodes, reference configuration."""
    mesh = run.result.mesh
    c = np.asarray(mesh["nodes"], float)[np.asarray(mesh["elements"])[:, :4]]
    return c.min(axis=1), c.max(axis=1)


def same_layout(fine: FemRun, coarse: FemRun) -> bool:
    """Whether each element of ``fine`` carries the label of the ``coarse`` element its centre
    lies in (every centre inside one)."""
    lo, hi = element_boxes(fine)
    centres = 0.5 * (lo + hi)
    clo, chi = element_boxes(coarse)
    tol = 1e-9 * float(np.max(chi - clo))
    inside = np.all((centres[:, None] >= clo[None] - tol) & (centres[:, None] <= chi[None] + tol),
                    axis=2)                                        # (ne_fine, ne_coarse)
    if not inside.any(axis=1).all():
        return False
    owner = np.argmax(inside, axis=1)
    fl = np.array([str(x) for x in fine.result.mesh["element_rev"]])
    cl = np.array([str(x) for x in coarse.result.mesh["element_rev"]])
    return bool(np.array_equal(fl, cl[owner]))


def same_specimen(a: FemRun, b: FemRun) -> bool:
    """``a`` and ``b`` are one specimen on two different meshes (see the module)."""
    if (a.material != "dem" or b.material != "dem" or a.scheme != b.scheme
            or n_elements(a) == n_elements(b) or _extent(a) != _extent(b)):
        return False
    if a.pattern in REDRAWN and a.pattern == b.pattern:
        return a.roles == b.roles
    fine, coarse = (a, b) if n_elements(a) > n_elements(b) else (b, a)
    return same_layout(fine, coarse)


def mesh_groups(runs: list[FemRun], pairing: Pairing | None = None) -> list[list[FemRun]]:
    """Runs of one specimen on two meshes or more, in first-seen order, each group coarsest
    first (a run joins the first group whose first run it matches, on a mesh not yet in it,
    with the REVs of one file: :mod:`femdem_cli.analysis.rev_source`; one of other REVs is
    warned about)."""
    pairing = pairing or Pairing()
    groups: list[list[FemRun]] = []
    for r in runs:
        for g in groups:
            if (same_specimen(r, g[0]) and all(n_elements(m) != n_elements(r) for m in g)
                    and pairing.same(g[0].source, r.source, "one specimen on two meshes")):
                g.append(r)
                break
        else:
            groups.append([r])
    return [sorted(g, key=lambda r: (n_elements(r), r.stem)) for g in groups if len(g) > 1]


def mesh_name(run: FemRun) -> str:
    mesh = stored_config(run.result).get("mesh") or {}
    if "nx" in mesh and "ny" in mesh:
        return f"{mesh['nx']} × {mesh['ny']}"
    return f"{n_elements(run)} elements"


def _width(run: FemRun) -> float:
    nodes = np.asarray(run.result.mesh["nodes"], float)
    return float(np.ptp(nodes[:, 0]))


def mesh_rows(groups: list[list[FemRun]]) -> list[dict]:
    rows = []
    for group in groups:
        for r in group:
            head = {"specimen": group[0].name, "run": r.name, "mesh": mesh_name(r),
                    "gauss_points": len(r.result.mesh["gauss_points"]),
                    "status": r.result.status, **summary(r)}
            fraction = run_bands.element_size(r.result) / _width(r)
            # inclination and width nan where not localised
            for b in run_bands.band_rows(r.result, rows_near(r, BAND_STRAINS)):
                rows.append({**head, "at_strain": b["axial_strain"],
                             "inclination_deg": b["inclination_deg"],
                             "width_elements": b["width_elements"],
                             "width_fraction": b["width_elements"] * fraction,
                             "weak_share": b["weak_share"], "onset_strain": b["onset_strain"]})
    return rows


def figure(group: list[FemRun]) -> Figure:
    """(a) q/σ0 and (b) ε_v against ε_a per mesh (gid: the run's stem), then each mesh's
    cumulative ε_d at the row nearest the strain all of them reached, those stopped for good
    aside (:func:`~femdem_cli.analysis.response.common_strain`)."""
    reach = common_strain(group)
    map_in = 2.6
    widths = [4.4] + [map_in + 1.2] * len(group)
    fig = Figure(figsize=(sum(widths), 6.4), layout="constrained")
    subs = fig.subfigures(1, 1 + len(group), width_ratios=widths, wspace=0.02)
    a, b = subs[0].subplots(2, 1, sharex=True)
    for k, r in enumerate(group):
        ea, q, ev = curves(r)
        colour = style.FALLBACK[k % len(style.FALLBACK)]
        text = f"{mesh_name(r)}: {r.name}{style.status_tag(r)}"
        for ax, y in ((a, q), (b, ev)):
            ax.plot(ea, y, color=colour, lw=1.5, label=text, gid=r.stem)
    a.set_title(style.wrap(f"(a) {group[0].name} on {len(group)} meshes", 3.4), fontsize=10)
    style.stacked_response(subs[0], a, b)
    for k, (sub, r) in enumerate(zip(subs[1:], group)):
        draw_fields(sub, r.result, [row_nearest(r, reach)])
        sub.suptitle(style.wrap(f"({chr(98 + k)}) {mesh_name(r)}: " + sub.get_suptitle(),
                                map_in + 1.2, 9), fontsize=9)
    return fig


def mesh_items(runs: list[FemRun],
               pairing: Pairing | None = None) -> list[tuple[str, Figure | str]]:
    """``compare_meshes_<stem>`` per specimen (its coarsest run's stem) and the table."""
    groups = mesh_groups(runs, pairing)
    return tables.grouped_items("compare_meshes", groups, figure, mesh_rows(groups), COLUMNS,
                                HEADER, FORMATS, NOTE)
