"""Diagonal (lumped) mass of a Q8 mesh by HRZ scaling, and the element time-step bound.

Row-sum lumping of the 8-node serendipity element gives negative corner masses (the corner
shape functions integrate to −1/12 of the element's area on a square), which makes the
central-difference scheme unconditionally unstable. HRZ (Hinton, Rock & Zienkiewicz 1976)
instead scales the diagonal of the consistent mass, M_aa = ρ ∫ N_a² dV, so that the element's
masses add up to its total mass: every mass is positive (on a square, corners 3/76 and
mid-sides 16/76 of the element's mass). The integrand N_a² is of degree 4 in each variable:
3 × 3 Gauss is exact on affine elements.

The mass is Lagrangian: computed once on the reference geometry (mass is conserved).

Time-step bound: the largest eigenvalue of the lumped system is at most the largest element
eigenvalue, ω²_max ≤ max_e λ_max(M_e⁻¹ K_e) (the element eigenvalue inequality, for positive
semi-definite K_e), so dt = safety · 2 / ω_max with K_e built from an operator that bounds the
material's stiffness from above.
"""

from __future__ import annotations

import numpy as np

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem.mesh import RectangleMesh
from femdem_cli.fem.quadrature import gauss_square


def element_masses(x: np.ndarray, elements: np.ndarray, density: float) -> np.ndarray:
    """HRZ element masses (ne, 8) of nodes x (nn, 2), elements (ne, 8)."""
    pts, wts = gauss_square(3)
    n = q8.shape(pts)                                        # (9, 8)
    dn = q8.shape_grad(pts)                                  # (9, 8, 2)
    jac = np.einsum("eai,gaj->egij", x[elements], dn)
    dv = np.linalg.det(jac) * wts                            # (ne, 9)
    diag = np.einsum("ga,eg->ea", n * n, dv)
    total = dv.sum(axis=1)
    return density * diag * (total / diag.sum(axis=1))[:, None]


def nodal_masses(mesh: RectangleMesh, density: float) -> np.ndarray:
    """Assembled lumped mass per node (nn,)."""
    me = element_masses(mesh.nodes, mesh.elements, density)
    return np.bincount(mesh.elements.ravel(), me.ravel(), mesh.n_nodes)


def stable_time_step(ke: np.ndarray, me: np.ndarray) -> float:
    """2 / ω_max (no safety factor) from element matrices ke (ne, 16, 16) and element masses
    me (ne, 8): ω²_max ≤ max_e λ_max(D_e^{-1/2} sym(K_e) D_e^{-1/2})."""
    d = np.repeat(me, 2, axis=1) ** -0.5                     # (ne, 16), dof 2a + i
    ks = 0.5 * (ke + np.swapaxes(ke, 1, 2))
    a = d[:, :, None] * ks * d[:, None, :]
    lam = float(np.linalg.eigvalsh(a).max())
    return 2.0 / np.sqrt(lam) if lam > 0 else np.inf
