"""The second gradient's fields of a run made with ``fem.regularisation: {kind:
second_gradient, D, r}`` (fem/second_gradient.py, docs/regularisation.md): the per-file figure
``regularisation`` of :func:`femdem_cli.plots.fem_biaxial.plot_fem_biaxial`.

One column per field, each panel with its own colour scale, element means of the 4 Gauss points on
the deformed mesh as the ε_d maps draw them (:func:`.mesh_maps.draw_map`): v's in-plane shear
strain ½ γ_max of sym(v) (v ≈ ∇u, the relaxed gradient, from the reference configuration), the
double stress's norm |τ| and the constraint's misfit |v − ∇u|
(:mod:`femdem_cli.analysis.second_gradient`); one row of panels at the band's onset
(:func:`femdem_cli.analysis.bands.onset`, when the run has one) and one at the last row, the
band's line dashed where the row is localised. Drawn only for a file that holds the
``gp_sg_*`` fields: an unregularised file draws what it drew before.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from femdem_cli.analysis import bands, run_bands
from femdem_cli.analysis import second_gradient as sg
from femdem_cli.io.fem_file import FemResult
from femdem_cli.plots import style
from femdem_cli.plots.mesh_maps import (draw_band_line, draw_map, element_means, row_title,
                                        shared_norm)

FIELD_LABELS = {"v_shear": "shear strain of v, ½ γ_max of sym(v)",
                "tau_norm": "double stress |τ|",
                "misfit": "misfit |v − ∇u|"}
SHORT = {"v_shear": "½ γ_max(v)", "tau_norm": "|τ|", "misfit": "|v − ∇u|"}
MAP_IN, MAP_HEIGHT_IN = 3.0, 4.4


def map_rows(result: FemResult) -> list[int]:
    """The band's onset row (if the run has one) and the last row, sorted."""
    last = result.n_steps - 1
    start = bands.onset(np.asarray(result.fields["gp_dev_strain"], dtype=float))
    return sorted({last} | ({start} if start is not None else set()))


def fields_figure(result: FemResult, deformation_scale: float = 1.0) -> Figure:
    """v's shear strain, |τ| and |v − ∇u| (columns) at :func:`map_rows` (rows of panels)."""
    rows = map_rows(result)
    ne = len(result.mesh["elements"])
    per_row = [sg.gauss_scalars(result, k) for k in rows]
    fig = Figure(figsize=(len(sg.FIELDS) * (MAP_IN + 1.0), MAP_HEIGHT_IN * len(rows) + 0.6),
                 layout="constrained")
    subs = fig.subfigures(1, len(sg.FIELDS), wspace=0.02)
    reg = sg.settings(result) or {}
    band = {k: run_bands.measure_row(result, k) for k in rows}
    for sub, name in zip(subs, sg.FIELDS):
        axes = sub.subplots(len(rows), 1, squeeze=False)[:, 0]
        for ax, k, p in zip(axes, rows, per_row):
            v = element_means(p[name], ne)
            # a scale per panel: at the onset the fields are a small part of the last row's
            coll, outlines = draw_map(ax, result, k, v, shared_norm([v]), deformation_scale)
            if band[k].localised and deformation_scale == 1.0:
                draw_band_line(ax, band[k], outlines)
            onset = " (band onset)" if k != rows[-1] else ""
            ax.set_title(row_title(result, k) + onset, fontsize=9)
            sub.colorbar(coll, ax=ax, label=SHORT[name], shrink=0.9)
        sub.suptitle(style.wrap(FIELD_LABELS[name], MAP_IN + 1.0, 9), fontsize=9)
    title = (f"second gradient D = {reg.get('D', math.nan):g}, r = {reg.get('r', math.nan):g}: "
             "element means of the 4 Gauss points, reference-configuration gradients, band "
             "dashed")
    if deformation_scale != 1.0:
        title += f", displacement ×{deformation_scale:g}"
    fig.suptitle(style.wrap(title + style.status_note(result), fig.get_figwidth()), fontsize=10)
    return fig
