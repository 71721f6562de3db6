"""Structured W × H rectangle of nx × ny Q8 elements: nodes, connectivity, node sets, edges.

Numbering: nodes row by row on the (2nx+1) × (2ny+1) half-grid from the bottom-left, skipping
element centres (Q8 has none); element e = iy·nx + ix (bottom row first); Gauss point
g = 4e + k with k the 2 × 2 point nearest to corner k. The default 1 × 2, 5 × 10 mesh has 181
nodes, 362 dofs, 50 elements and 200 Gauss points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem.quadrature import gauss_square


@dataclass(frozen=True)
class RectangleMesh:
    width: float
    height: float
    nx: int
    ny: int
    nodes: np.ndarray          # (nn, 2) reference coordinates
    elements: np.ndarray       # (ne, 8) node indices, Q8 order
    element_ij: np.ndarray     # (ne, 2) element column ix and row iy
    bottom: np.ndarray         # node indices on y = 0, sorted by x
    top: np.ndarray            # node indices on y = H, sorted by x
    left: np.ndarray           # node indices on x = 0, sorted by y
    right: np.ndarray          # node indices on x = W, sorted by y
    bottom_centre: int         # node at (W/2, 0)
    lateral_edges: np.ndarray  # (2·ny, 3) (start, mid, end) nodes of the lateral faces, boundary counter-clockwise

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_dofs(self) -> int:
        return 2 * len(self.nodes)

    @property
    def n_elements(self) -> int:
        return len(self.elements)

    @property
    def n_gauss(self) -> int:
        return 4 * len(self.elements)


def rectangle_mesh(width: float = 1.0, height: float = 2.0, nx: int = 5, ny: int = 10) -> RectangleMesh:
    if nx < 1 or ny < 1 or not (width > 0 and height > 0):
        raise ValueError("rectangle_mesh needs nx, ny >= 1 and width, height > 0")
    gi, gj = 2 * nx + 1, 2 * ny + 1
    index = -np.ones((gj, gi), dtype=np.int64)        # half-grid (J, I) -> node, -1 at centres
    keep = ~((np.arange(gj)[:, None] % 2 == 1) & (np.arange(gi)[None, :] % 2 == 1))
    index[keep] = np.arange(keep.sum())
    J, I = np.nonzero(keep)
    nodes = np.column_stack([I * width / (2 * nx), J * height / (2 * ny)])

    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny))
    ix, iy = ix.ravel(), iy.ravel()
    ci, cj = 2 * ix, 2 * iy
    offsets = [(0, 0), (2, 0), (2, 2), (0, 2), (1, 0), (2, 1), (1, 2), (0, 1)]
    elements = np.column_stack([index[cj + dj, ci + di] for di, dj in offsets])

    right_e = np.nonzero(ix == nx - 1)[0]
    left_e = np.nonzero(ix == 0)[0]
    lateral = np.vstack([elements[right_e][:, q8.EDGES[1]], elements[left_e][:, q8.EDGES[3]]])
    return RectangleMesh(
        width=float(width), height=float(height), nx=int(nx), ny=int(ny), nodes=nodes,
        elements=elements, element_ij=np.column_stack([ix, iy]),
        bottom=index[0][index[0] >= 0], top=index[-1][index[-1] >= 0],
        left=index[:, 0][index[:, 0] >= 0], right=index[:, -1][index[:, -1] >= 0],
        bottom_centre=int(index[0, nx]), lateral_edges=lateral)


def gauss_point_coordinates(mesh: RectangleMesh, x: np.ndarray | None = None) -> np.ndarray:
    """Gauss point positions (ng, 2) in configuration x (nn, 2) (default: the reference)."""
    x = mesh.nodes if x is None else x
    pts, _ = gauss_square(2)
    n = q8.shape(pts)                                           # (4, 8)
    return np.einsum("ka,eai->eki", n, x[mesh.elements]).reshape(-1, 2)


def element_of_gauss_point(mesh: RectangleMesh) -> np.ndarray:
    """Element index of each Gauss point (ng,)."""
    return np.repeat(np.arange(mesh.n_elements), 4)


def element_at(mesh: RectangleMesh, x: float, y: float) -> int:
    """Index of the element containing the reference point (x, y) (origin bottom-left); a
    point on an edge between elements belongs to the one above / to the right, the far
    sides to the last column / row."""
    ix = min(int(np.floor(x / mesh.width * mesh.nx)), mesh.nx - 1)
    iy = min(int(np.floor(y / mesh.height * mesh.ny)), mesh.ny - 1)
    if ix < 0 or iy < 0:
        raise ValueError(f"point ({x:g}, {y:g}) is outside the mesh")
    return iy * mesh.nx + ix
