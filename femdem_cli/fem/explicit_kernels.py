"""Compiled per-macro-step FE work of the explicit scheme: geometry, residual, step gradients.

The explicit scheme does this work tens of thousands of times per run, between REV calls of
~1 ms, so the einsum chain of ``assembly.py`` (≈ 1.5 ms a step on the 5 × 10 mesh) would be a
third of the run. These are the same formulas over the same arrays (``assembly.py`` is the
reference, and the tests compare the two), written as loops.

Shapes: nn nodes, ne elements of 8 nodes, 4 Gauss points each; m lateral edges of 3 nodes.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def geometry(x, elements, dn, w, grad, dv):
    """∂N_a/∂x at the Gauss points of configuration x (nn, 2) into grad (ne, 4, 8, 2), and the
    Gauss weights × det J into dv (ne, 4). dn (4, 8, 2) reference derivatives, w (4,) weights.
    Returns the smallest det J (≤ 0: an inverted element)."""
    ne = elements.shape[0]
    jmin = np.inf
    for e in range(ne):
        for g in range(4):
            j00 = 0.0
            j01 = 0.0
            j10 = 0.0
            j11 = 0.0
            for a in range(8):
                n = elements[e, a]
                j00 += x[n, 0] * dn[g, a, 0]
                j01 += x[n, 0] * dn[g, a, 1]
                j10 += x[n, 1] * dn[g, a, 0]
                j11 += x[n, 1] * dn[g, a, 1]
            det = j00 * j11 - j01 * j10
            jmin = min(jmin, det)
            inv = 1.0 / det
            i00, i01, i10, i11 = j11 * inv, -j01 * inv, -j10 * inv, j00 * inv
            for a in range(8):
                grad[e, g, a, 0] = dn[g, a, 0] * i00 + dn[g, a, 1] * i10
                grad[e, g, a, 1] = dn[g, a, 0] * i01 + dn[g, a, 1] * i11
            dv[e, g] = det * w[g]
    return jmin


@njit(cache=True)
def residual(x, sig, grad, dv, elements, edges, en, edn, ew, p, r):
    """r (nn·2,) = Σ_g σ·∇N_a dv + p ∫ N_a E x' ds over the lateral edges (``follower.py``).
    sig (ne, 4, 2, 2); en, edn (2, 3) edge shape functions and derivatives at the edge Gauss
    points, ew (2,) their weights."""
    r[:] = 0.0
    ne = elements.shape[0]
    for e in range(ne):
        for g in range(4):
            s00, s01 = sig[e, g, 0, 0], sig[e, g, 0, 1]
            s10, s11 = sig[e, g, 1, 0], sig[e, g, 1, 1]
            d = dv[e, g]
            for a in range(8):
                gx, gy = grad[e, g, a, 0], grad[e, g, a, 1]
                n = elements[e, a]
                r[2 * n] += (s00 * gx + s01 * gy) * d
                r[2 * n + 1] += (s10 * gx + s11 * gy) * d
    for k in range(edges.shape[0]):
        for q in range(2):
            dx = 0.0
            dy = 0.0
            for b in range(3):
                dx += edn[q, b] * x[edges[k, b], 0]
                dy += edn[q, b] * x[edges[k, b], 1]
            # E x' = (x'_y, −x'_x)
            for a in range(3):
                c = p * ew[q] * en[q, a]
                n = edges[k, a]
                r[2 * n] += c * dy
                r[2 * n + 1] -= c * dx


@njit(cache=True)
def step_gradients(du, grad, elements, h):
    """h (ne·4, 2, 2) = Σ_a Δu_a ⊗ ∂N_a/∂x_n of the nodal increments du (nn, 2)."""
    ne = elements.shape[0]
    for e in range(ne):
        for g in range(4):
            h00 = 0.0
            h01 = 0.0
            h10 = 0.0
            h11 = 0.0
            for a in range(8):
                n = elements[e, a]
                gx, gy = grad[e, g, a, 0], grad[e, g, a, 1]
                h00 += du[n, 0] * gx
                h01 += du[n, 0] * gy
                h10 += du[n, 1] * gx
                h11 += du[n, 1] * gy
            k = 4 * e + g
            h[k, 0, 0] = h00
            h[k, 0, 1] = h01
            h[k, 1, 0] = h10
            h[k, 1, 1] = h11
