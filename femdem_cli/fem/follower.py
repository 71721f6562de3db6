"""Follower pressure on the lateral faces and its load stiffness.

A pressure p acts on the *current* faces: traction t = −p n. For a quadratic edge
x(s) = Σ_b N_b(s) x_b traversed counter-clockwise, n ds = E x'(s) ds with E = [[0, 1], [−1, 0]],
so the residual (internal − external) gets

    R_a = + p ∫ N_a E x' ds,       K_p[a i, b m] = ∂R_ai/∂x_bm = p ∫ N_a N_b' E_im ds,

which is linear in x, hence K_p is constant and non-symmetric. The integrand is cubic in s,
so 2-point Gauss is exact.
"""

from __future__ import annotations

import numpy as np

from femdem_cli.fem.element_q8 import edge_shape
from femdem_cli.fem.quadrature import gauss_1d

_E = np.array([[0.0, 1.0], [-1.0, 0.0]])


def _edge_rule():
    s, w = gauss_1d(2)
    n, dn = edge_shape(s)
    return n, dn, w


def follower_residual(x: np.ndarray, edges: np.ndarray, p: float) -> np.ndarray:
    """Residual contribution (m, 3, 2) of pressure p on edges (m, 3) in configuration x (nn, 2)."""
    n, dn, w = _edge_rule()
    xe = x[edges]                                           # (m, 3, 2)
    dx = np.einsum("gb,mbi->mgi", dn, xe)                   # x'(s_g)
    normal = dx @ _E.T                                      # E x'
    return p * np.einsum("g,ga,mgi->mai", w, n, normal)


def follower_stiffness(n_edges: int, p: float) -> np.ndarray:
    """Load stiffness per edge (m, 6, 6), local dof 2·a + i; the same for every edge."""
    n, dn, w = _edge_rule()
    k = p * np.einsum("g,ga,gb,im->aibm", w, n, dn, _E).reshape(6, 6)
    return np.broadcast_to(k, (n_edges, 6, 6))
