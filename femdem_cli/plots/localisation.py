"""Per-file figure ``localisation`` of a fem_biaxial.h5: where and when ellipticity is lost.

``/fields/gp_localisation`` holds, per step and Gauss point, Rice's indicator
min_θ det A(n), A_ik = n_j C_ijkl n_l, n = (cos θ, sin θ), of the step's secant operator C: the
operator the step used, corrected along the step's own strain increment so that it returns the
stress increment the REV gave (:func:`femdem_cli.fem.measures.secant_operator`; row 0: the
initial operator); det A ≤ 0 for some n means the acoustic tensor is singular there: loss of
ellipticity, the onset of a shear band of normal n.

* (a) the indicator on the deformed mesh at the **first row where any Gauss point has it ≤ 0**
  (:func:`femdem_cli.analysis.localisation.first_loss`; if none ever does, the last row, and
  the title says ellipticity was never lost). An element is coloured by the **smallest of its
  four Gauss-point values** — one Gauss point losing ellipticity is the event, and a mean
  would hide it — on a diverging scale centred on 0 (red ≤ 0 < blue); elements holding a
  Gauss point ≤ 0 are outlined (gid ``lost``).
* (b) the minimum over Gauss points against ε_a (symlog: the sign and the magnitude both
  show), the mapped row marked. Row 0 (the initial state's operator) is included.

The secant correction is what lets the indicator see softening: with ``perturbation_averaged``
(the paper's tangent) the step's C is frozen after its first ``n_steps`` steps, and the explicit
scheme's C is the affine stiffness bound; neither softens. Files written before it carry the
indicator of the uncorrected operator.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from femdem_cli.analysis.localisation import first_loss
from femdem_cli.plots import style
from femdem_cli.plots.mesh_maps import element_minima, element_outlines, mesh_axes
from femdem_cli.status import Status

INDICATOR = "min_θ det A(θ) (≤ 0: ellipticity lost)"
LOST_COLOUR = "k"


def _norm(v: np.ndarray) -> TwoSlopeNorm:
    """Diverging about 0 whatever the range (TwoSlopeNorm needs vmin < 0 < vmax)."""
    finite = v[np.isfinite(v)]
    span = float(np.max(np.abs(finite))) if len(finite) else 1.0
    tiny = 1e-9 * span if span > 0 else 1e-12
    lo = min(float(finite.min()), -tiny) if len(finite) else -1.0
    hi = max(float(finite.max()), tiny) if len(finite) else 1.0
    return TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)


def localisation_figure(result, deformation_scale: float = 1.0) -> Figure:
    values = np.asarray(result.fields["gp_localisation"], dtype=float)   # (k, ng)
    nodes, elements = result.mesh["nodes"], result.mesh["elements"]
    ea = np.asarray(result.steps["axial_strain"], dtype=float)
    ne, ng = len(elements), values.shape[1]
    first = first_loss(values)
    k = first if first is not None else result.n_steps - 1
    per_element = element_minima(values[k], ne)
    fig, (a, b) = style.panels(2, width=4.2, height=4.6)
    outlines = element_outlines(nodes, elements, result.fields["displacement"][k],
                                deformation_scale)
    coll = PolyCollection(outlines, array=per_element, cmap="RdBu", norm=_norm(per_element),
                          edgecolors="0.3", linewidths=0.3, gid="elements")
    a.add_collection(coll)
    lost = np.isfinite(per_element) & (per_element <= 0.0)
    if lost.any():
        a.add_collection(PolyCollection(outlines[lost], facecolors="none",
                                        edgecolors=LOST_COLOUR, linewidths=1.6, gid="lost"))
    mesh_axes(a, outlines)
    fig.colorbar(coll, ax=a, label="element minimum of " + INDICATOR, shrink=0.9)
    n_lost = int(np.sum(np.isfinite(values[k]) & (values[k] <= 0.0)))
    if first is not None:
        a.set_title(f"(a) first loss of ellipticity: step {k}, ε_a = {ea[k]:.4g}\n"
                    f"{n_lost} of {ng} Gauss points ≤ 0", fontsize=9)
    else:
        a.set_title(f"(a) ellipticity never lost; last step {k}, ε_a = {ea[k]:.4g}",
                    fontsize=9)
    with np.errstate(all="ignore"):
        lowest = np.array([np.nanmin(r) if np.isfinite(r).any() else np.nan for r in values])
    b.plot(ea, lowest, color="k", lw=1.2, marker=".", ms=3, label="minimum over Gauss points",
           gid="curve")
    b.axhline(0.0, color="0.5", lw=0.8)
    b.axvline(ea[k], color="#c0392b", lw=0.9, ls="--", label=f"mapped: step {k}", gid="step")
    finite = np.abs(lowest[np.isfinite(lowest)])
    if len(finite) and finite.max() > 0:
        b.set_yscale("symlog", linthresh=max(1e-3 * float(finite.max()), 1e-300))
    b.set_xlabel(style.AXIAL_STRAIN)
    b.set_ylabel(style.two_lines(INDICATOR))
    b.set_title("(b) Rice's indicator, lowest Gauss point", fontsize=9)
    b.grid(alpha=0.3)
    b.legend(fontsize=8)
    note = "" if result.status == Status.COMPLETED else f" [{result.status}]"
    fig.suptitle("localisation indicator of the step's tangent operator" + note, fontsize=10)
    return fig
