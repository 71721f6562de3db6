"""Drawing per-element values on the Q8 mesh, shared by the fem_biaxial maps.

Each Q8 element is drawn as the polygon through its eight nodes in boundary order (corner 0,
mid 4, corner 1, mid 5, 2, 6, 3, 7: see :mod:`femdem_cli.fem.element_q8`) at reference position
+ displacement; Gauss point g belongs to element g // 4 (:mod:`femdem_cli.fem.mesh`).
:func:`draw_map` draws one row's per-element values so (the reference mesh dotted beneath),
:func:`shared_norm` gives several maps one colour scale, :func:`draw_band_line` the measured
band's line over a map.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.collections import PolyCollection
from matplotlib.colors import Normalize, to_hex

from femdem_cli.analysis.bands import Band
from femdem_cli.analysis.labels import ordered
from femdem_cli.io.fem_file import FemResult
from femdem_cli.plots import style

# Q8 nodes in the order met walking around the element boundary (corners 0-3, mid-sides 4-7)
BOUNDARY_ORDER = np.array([0, 4, 1, 5, 2, 6, 3, 7])
CMAP = "viridis"
BAND_COLOUR = "#c0392b"


def element_outlines(nodes: np.ndarray, elements: np.ndarray,
                     displacement: np.ndarray | None = None, scale: float = 1.0) -> np.ndarray:
    """(ne, 8, 2) polygon vertices of each Q8 element, in boundary order, in the configuration
    nodes + scale·displacement (the reference one without displacement)."""
    x = np.asarray(nodes, dtype=float)
    if displacement is not None:
        x = x + scale * np.asarray(displacement, dtype=float)
    return x[np.asarray(elements)[:, BOUNDARY_ORDER]]


def element_means(gp_values: np.ndarray, n_elements: int) -> np.ndarray:
    """Mean of each element's four Gauss-point values (Gauss point g = 4e + k)."""
    return np.asarray(gp_values, dtype=float).reshape(n_elements, 4).mean(axis=1)


def element_minima(gp_values: np.ndarray, n_elements: int) -> np.ndarray:
    """Smallest of each element's four Gauss-point values, NaN ignored (NaN if all are)."""
    v = np.asarray(gp_values, dtype=float).reshape(n_elements, 4)
    out = np.full(n_elements, np.nan)
    ok = np.isfinite(v).any(axis=1)
    out[ok] = np.nanmin(v[ok], axis=1)
    return out


def label_colours(labels) -> dict:
    """label → colour, labels in the paper's order (others alphabetically after). More labels
    than the fallback palette holds (a ``draw`` pattern of 12 REVs) take tab20's colours, so no
    two REVs of a map share one."""
    names = ordered(set(labels))
    if len(names) > len(style.FALLBACK):
        tab = colormaps["tab20"]
        return {lab: to_hex(tab(k % tab.N)) for k, lab in enumerate(names)}
    return {lab: style.colour(lab, k) for k, lab in enumerate(names)}


def mesh_axes(ax, outlines: np.ndarray) -> None:
    ax.set_aspect("equal")
    lo, hi = outlines.reshape(-1, 2).min(axis=0), outlines.reshape(-1, 2).max(axis=0)
    pad = 0.04 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def draw_band_line(ax, band: Band, outlines: np.ndarray) -> None:
    """The band's line across the drawn specimen (dashed, gid ``band``), if there is a band."""
    if not band.localised:
        return
    lo, hi = outlines.reshape(-1, 2).min(axis=0), outlines.reshape(-1, 2).max(axis=0)
    a = np.deg2rad(band.inclination)
    d = np.array([np.cos(a), np.sin(a)])
    span = float(np.linalg.norm(hi - lo))
    p = band.point[None, :] + np.linspace(-span, span, 200)[:, None] * d
    keep = np.all((p >= lo) & (p <= hi), axis=1)
    ax.plot(p[keep, 0], p[keep, 1], ls="--", color=BAND_COLOUR, lw=1.2, gid="band")


def shared_norm(values: list[np.ndarray]) -> Normalize:
    """One colour scale over the finite values of every array of ``values``."""
    finite = np.concatenate([v[np.isfinite(v)] for v in values] + [np.zeros(0)])
    vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    if vmax <= vmin:
        vmax = vmin + 1e-12
    return Normalize(vmin=vmin, vmax=vmax)


def draw_map(ax, result: FemResult, k: int, values: np.ndarray, norm: Normalize,
             deformation_scale: float = 1.0) -> tuple[PolyCollection, np.ndarray]:
    """Per-element ``values`` (ne,) on row k's deformed mesh into ``ax``, over the reference
    mesh (dotted); returns the coloured collection and the deformed outlines (ne, 8, 2)."""
    nodes, elements = result.mesh["nodes"], result.mesh["elements"]
    ref = element_outlines(nodes, elements)
    outlines = element_outlines(nodes, elements, result.fields["displacement"][k],
                                deformation_scale)
    ax.add_collection(PolyCollection(ref, facecolors="none", edgecolors="0.75",
                                     linewidths=0.4, linestyles=":", gid="reference"))
    coll = PolyCollection(outlines, array=values, cmap=CMAP, norm=norm, edgecolors="0.2",
                          linewidths=0.3, gid="elements")
    ax.add_collection(coll)
    mesh_axes(ax, np.concatenate([outlines, ref]))
    return coll, outlines


def row_title(result: FemResult, k: int) -> str:
    return f"step {k}, ε_a = {float(result.steps['axial_strain'][k]):.4g}"
