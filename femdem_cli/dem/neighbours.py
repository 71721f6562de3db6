"""Verlet neighbour list with a skin, keeping per-pair history across rebuilds.

For a few hundred disks an O(N^2) rebuild is cheap (it runs rarely), so there is no cell list.
Pairs are generated in lexicographic (i, j) order, i < j, which lets a rebuild carry the
tangential history over by a merge walk.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.cell import image_norm2


@njit(cache=True)
def rebuild(s, r, m, hc, skin, kn, alpha, pi, pj, ft, cdamp, npair):
    """Rebuild the pair list in place; return the new pair count, or -1 if capacity is exceeded.

    Args:
      s (n, 2), r (n,), m (n,): reduced positions, radii, masses.
      hc (2, 2): cell. skin: extra reach beyond touching.
      pi, pj (cap,) uint32, ft (cap,), cdamp (cap,): pair arrays, first npair valid on entry.
    """
    n = s.shape[0]
    cap = pi.shape[0]
    old_i = pi[:npair].copy()
    old_j = pj[:npair].copy()
    old_ft = ft[:npair].copy()
    cnt = 0
    k_old = 0
    for i in range(n):
        for j in range(i + 1, n):
            reach = r[i] + r[j] + skin
            if image_norm2(s[j, 0] - s[i, 0], s[j, 1] - s[i, 1], hc) < reach * reach:
                if cnt >= cap:
                    return -1
                # advance the old list to (i, j) and carry the history over when present
                while k_old < npair and (old_i[k_old] < i or (old_i[k_old] == i and old_j[k_old] < j)):
                    k_old += 1
                h = 0.0
                if k_old < npair and old_i[k_old] == i and old_j[k_old] == j:
                    h = old_ft[k_old]
                pi[cnt] = i
                pj[cnt] = j
                ft[cnt] = h
                cdamp[cnt] = 2.0 * alpha * np.sqrt(kn * m[i] * m[j] / (m[i] + m[j]))
                cnt += 1
    return cnt


@njit(cache=True)
def affine_reach(hc, hc_ref, reach_max):
    """Largest change of a pair separation caused by the cell deformation since the rebuild:
    ||hc hc_ref^-1 - I|| (Frobenius, bounds the spectral norm) times the largest pair reach."""
    det = hc_ref[0, 0] * hc_ref[1, 1] - hc_ref[0, 1] * hc_ref[1, 0]
    g00 = (hc[0, 0] * hc_ref[1, 1] - hc[0, 1] * hc_ref[1, 0]) / det - 1.0
    g01 = (-hc[0, 0] * hc_ref[0, 1] + hc[0, 1] * hc_ref[0, 0]) / det
    g10 = (hc[1, 0] * hc_ref[1, 1] - hc[1, 1] * hc_ref[1, 0]) / det
    g11 = (-hc[1, 0] * hc_ref[0, 1] + hc[1, 1] * hc_ref[0, 0]) / det - 1.0
    return np.sqrt(g00 * g00 + g01 * g01 + g10 * g10 + g11 * g11) * reach_max


@njit(cache=True)
def reach_used(s, s_ref, hc, hc_ref, reach_max):
    """How much of the skin has been used since the last rebuild.

    Returns twice the largest fluctuating displacement plus :func:`affine_reach`.
    """
    n = s.shape[0]
    dmax = 0.0
    for i in range(n):
        d2 = image_norm2(s[i, 0] - s_ref[i, 0], s[i, 1] - s_ref[i, 1], hc)
        if d2 > dmax:
            dmax = d2
    return 2.0 * np.sqrt(dmax) + affine_reach(hc, hc_ref, reach_max)
