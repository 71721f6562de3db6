"""Drawing per-element values on the Q8 mesh, shared by the fem_biaxial maps.

Each Q8 element is drawn as the polygon through its eight nodes in boundary order (corner 0,
mid 4, corner 1, mid 5, 2, 6, 3, 7: see :mod:`femdem_cli.fem.element_q8`) at reference position
+ displacement; Gauss point g belongs to element g // 4 (:mod:`femdem_cli.fem.mesh`).
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import to_hex

from femdem_cli.analysis.labels import ordered
from femdem_cli.plots import style

# Q8 nodes in the order met walking around the element boundary (corners 0-3, mid-sides 4-7)
BOUNDARY_ORDER = np.array([0, 4, 1, 5, 2, 6, 3, 7])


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
