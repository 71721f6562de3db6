"""Verlet neighbour list with a skin, built by binning (O(N)), keeping per-pair history.

A rebuild bins the grains on a grid in reduced coordinates whose bins are at least one pair
reach (2 r_max + skin) wide in the cell's *heights* (the distance between opposite faces), so
every pair within reach lies in neighbouring bins however the cell is sheared. For each grain
i, in index order, the candidates j > i of the 9 bins around it are tested and appended in
increasing j: the list comes out in lexicographic (i, j) order, the same list an all-pairs
pass gives, so a rebuild carries the tangential history over by a merge walk. Cells too small
for three bins a side use the all-pairs pass.

Minimum image: branch vectors are taken as the nearest image in reduced coordinates, which is
the nearest image in space only while the reach is below half the smallest cell height. A
rebuild checks it and refuses (a status, never wrong pairs) when the cell has been sheared
that far (a 40-disk REV at a shear of about 1.8).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.cell import image_norm2

OVERFLOW = -1         # rebuild return: pair capacity exceeded
MIN_IMAGE_LOST = -2   # rebuild return: reach >= half the smallest cell height


@njit(cache=True)
def heights(hc):
    """Distances between opposite cell faces: (along the first reduced axis, the second)."""
    a = abs(hc[0, 0] * hc[1, 1] - hc[0, 1] * hc[1, 0])
    return (a / np.sqrt(hc[0, 1] ** 2 + hc[1, 1] ** 2),
            a / np.sqrt(hc[0, 0] ** 2 + hc[1, 0] ** 2))


@njit(cache=True)
def min_image_valid(hc, reach):
    """True while a pair reach is below half the smallest cell height."""
    h0, h1 = heights(hc)
    return 2.0 * reach < min(h0, h1)


@njit(cache=True)
def _carry_history(pi, pj, ft, cnt, old_i, old_j, old_ft):
    """ft[:cnt] of the new list (pi, pj) from the old one: a merge walk of two sorted lists."""
    k_old = 0
    nold = old_i.shape[0]
    for k in range(cnt):
        i = np.int64(pi[k])
        j = np.int64(pj[k])
        while k_old < nold and (old_i[k_old] < i or (old_i[k_old] == i and old_j[k_old] < j)):
            k_old += 1
        h = 0.0
        if k_old < nold and old_i[k_old] == i and old_j[k_old] == j:
            h = old_ft[k_old]
        ft[k] = h


@njit(cache=True)
def _pair_constants(pi, pj, r, m, kn, alpha, cnt, pri, prj, cdamp):
    """Radii and dashpot coefficient 2 alpha sqrt(k_n m_ij) of the pairs (contiguous, so the
    contact law reads them without a gather)."""
    for k in range(cnt):
        i = pi[k]
        j = pj[k]
        pri[k] = r[i]
        prj[k] = r[j]
        cdamp[k] = 2.0 * alpha * np.sqrt(kn * m[i] * m[j] / (m[i] + m[j]))


@njit(cache=True, inline="always")
def _wrap_bin(b, nb):
    """b in [-1, nb] wrapped into [0, nb) without an integer division (a slow instruction)."""
    if b < 0:
        return b + nb
    if b >= nb:
        return b - nb
    return b


@njit(cache=True)
def rebuild(ks, skin, reach_max, kn, alpha):
    """Rebuild the pair list of kernel state ``ks`` in place.

    Returns the new pair count, or OVERFLOW, or MIN_IMAGE_LOST (the list is then untouched).
    ``reach_max``: 2 r_max + skin, the largest pair reach.
    """
    s, r, m, hc = ks.s, ks.r, ks.m, ks.hc
    pi, pj, ft, pri, prj, cdamp = ks.pi, ks.pj, ks.ft, ks.pri, ks.prj, ks.cdamp
    npair = ks.npair[0]
    if not min_image_valid(hc, reach_max):
        return MIN_IMAGE_LOST
    old_i = pi[:npair].astype(np.int64)
    old_j = pj[:npair].astype(np.int64)
    old_ft = ft[:npair].copy()
    h0, h1 = heights(hc)
    nb0 = int(h0 / reach_max)
    nb1 = int(h1 / reach_max)
    if nb0 < 3 or nb1 < 3:
        cnt = _all_pairs(s, r, hc, skin, pi, pj)
    else:
        cnt = _binned_pairs(s, r, hc, skin, nb0, nb1, pi, pj)
    if cnt < 0:
        return cnt
    _carry_history(pi, pj, ft, cnt, old_i, old_j, old_ft)
    _pair_constants(pi, pj, r, m, kn, alpha, cnt, pri, prj, cdamp)
    return cnt


@njit(cache=True)
def _all_pairs(s, r, hc, skin, pi, pj):
    """Pairs within reach by testing all of them (cells under three bins a side)."""
    n = s.shape[0]
    cap = pi.shape[0]
    cnt = 0
    for i in range(n):
        for j in range(i + 1, n):
            reach = r[i] + r[j] + skin
            if image_norm2(s[j, 0] - s[i, 0], s[j, 1] - s[i, 1], hc) < reach * reach:
                if cnt >= cap:
                    return OVERFLOW
                pi[cnt] = i
                pj[cnt] = j
                cnt += 1
    return cnt


@njit(cache=True)
def _binned_pairs(s, r, hc, skin, nb0, nb1, pi, pj):
    """Pairs within reach from the 9 bins around each grain, in (i, j) order."""
    n = s.shape[0]
    cap = pi.shape[0]
    cnt = 0
    # counting sort of the grains into bins; bin members in increasing index
    nbin = nb0 * nb1
    gbin = np.empty(n, np.int64)
    start = np.zeros(nbin + 1, np.int64)
    gb0 = np.empty(n, np.int64)
    gb1 = np.empty(n, np.int64)
    for a in range(n):
        # positions may lie outside [0, 1) (a caller's whole-cell shift): bin their wrap
        b0 = min(int((s[a, 0] - np.floor(s[a, 0])) * nb0), nb0 - 1)
        b1 = min(int((s[a, 1] - np.floor(s[a, 1])) * nb1), nb1 - 1)
        gb0[a] = b0
        gb1[a] = b1
        gbin[a] = b0 * nb1 + b1
        start[gbin[a] + 1] += 1
    for b in range(nbin):
        start[b + 1] += start[b]
    fill = start[:nbin].copy()
    members = np.empty(n, np.int64)
    for a in range(n):
        members[fill[gbin[a]]] = a
        fill[gbin[a]] += 1
    cand = np.empty(n, np.int64)
    for i in range(n):
        nc = 0
        for d0 in range(-1, 2):
            c0 = _wrap_bin(gb0[i] + d0, nb0)
            for d1 in range(-1, 2):
                c = c0 * nb1 + _wrap_bin(gb1[i] + d1, nb1)
                for q in range(start[c], start[c + 1]):
                    j = members[q]
                    if j <= i:
                        continue
                    reach = r[i] + r[j] + skin
                    if image_norm2(s[j, 0] - s[i, 0], s[j, 1] - s[i, 1], hc) < reach * reach:
                        # insertion in increasing j (a handful of candidates)
                        p = nc
                        while p > 0 and cand[p - 1] > j:
                            cand[p] = cand[p - 1]
                            p -= 1
                        cand[p] = j
                        nc += 1
        if cnt + nc > cap:
            return OVERFLOW
        for q in range(nc):
            pi[cnt] = i
            pj[cnt] = cand[q]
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
