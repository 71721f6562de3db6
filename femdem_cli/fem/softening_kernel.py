"""Compiled step of the softening law (``softening.py`` gives the formulas): per point, the
co-rotational pull-back and polar decomposition (``corotation.py``), the radial return and the
push-forward, in one loop.

Why compiled: the explicit scheme calls it every macro step; in numpy the same work took
4.8 ms on 12 800 points (40 × 80), 60 % of a macro step (cProfile).

Shapes: n points; h, rot, sig_l, ep (n, 2, 2); szz, kappa, f (n,). Outputs are filled in place:
the new global and local stresses, σ_zz, plastic strain, κ, rotation, and what the operator
needs: the trial deviator s (n, 3) as (s_xx, s_yy, s_xy) with s_zz (n,), q_tr, Δκ (n,), and the
flags plastic, residual (past κ_r) and bad (h not finite or det(I + h) ≤ 0: h taken as 0, the
stress NaN).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def advance(h, rot, sig_l, szz, ep, kappa, f, lam, G, sy0, S, sr, kappa_r,
            o_sig, o_sig_l, o_szz, o_ep, o_kappa, o_rot, o_s, o_szz_dev, o_q, o_dk,
            o_plastic, o_residual, o_bad):
    n = h.shape[0]
    for i in range(n):
        a00, a01, a10, a11 = 1.0 + h[i, 0, 0], h[i, 0, 1], h[i, 1, 0], 1.0 + h[i, 1, 1]
        finite = (math.isfinite(a00) and math.isfinite(a01) and math.isfinite(a10)
                  and math.isfinite(a11))
        bad = not finite or not (a00 * a11 - a01 * a10 > 0.0)
        if bad:
            a00, a01, a10, a11 = 1.0, 0.0, 0.0, 1.0
        o_bad[i] = bad
        # F_r = R_nᵀ (I + h) R_n
        c, s = rot[i, 0, 0], rot[i, 1, 0]
        cc, ss, cs = c * c, s * s, c * s
        f00 = cc * a00 + cs * (a01 + a10) + ss * a11
        f01 = -cs * (a00 - a11) + cc * a01 - ss * a10
        f10 = -cs * (a00 - a11) + cc * a10 - ss * a01
        f11 = ss * a00 - cs * (a01 + a10) + cc * a11
        # polar: F_r = R_Δ U
        th = math.atan2(f10 - f01, f00 + f11)
        cd, sd = math.cos(th), math.sin(th)
        e00 = cd * f00 + sd * f10 - 1.0
        e11 = -sd * f01 + cd * f11 - 1.0
        e01 = 0.5 * ((cd * f01 + sd * f11) + (-sd * f00 + cd * f10))
        # radial return in the local frame
        tr = e00 + e11
        t00 = sig_l[i, 0, 0] + lam * tr + 2.0 * G * e00
        t11 = sig_l[i, 1, 1] + lam * tr + 2.0 * G * e11
        t01 = sig_l[i, 0, 1] + 2.0 * G * e01
        tzz = szz[i] + lam * tr
        p = (t00 + t11 + tzz) / 3.0
        d00, d11, dzz = t00 - p, t11 - p, tzz - p
        q = math.sqrt(1.5 * (d00 * d00 + d11 * d11 + 2.0 * t01 * t01 + dzz * dzz))
        k = kappa[i]
        fi = f[i]
        plastic = q > fi * max(sy0 - S * k, sr)
        dk = 0.0
        residual = False
        if plastic:
            dk = (q - fi * (sy0 - S * k)) / (3.0 * G - fi * S)
            residual = k + dk > kappa_r
            if residual:
                dk = (q - fi * sr) / (3.0 * G)
        ratio = dk / q if plastic else 0.0
        m = 3.0 * G * ratio
        l00, l11, l01 = t00 - m * d00, t11 - m * d11, t01 - m * t01
        o_sig_l[i, 0, 0], o_sig_l[i, 1, 1] = l00, l11
        o_sig_l[i, 0, 1] = o_sig_l[i, 1, 0] = l01
        o_szz[i] = tzz - m * dzz
        o_ep[i, 0, 0] = ep[i, 0, 0] + 1.5 * ratio * d00
        o_ep[i, 1, 1] = ep[i, 1, 1] + 1.5 * ratio * d11
        o_ep[i, 0, 1] = o_ep[i, 1, 0] = ep[i, 0, 1] + 1.5 * ratio * t01
        o_kappa[i] = k + dk
        # R_{n+1} = R_n R_Δ and σ = R_{n+1} σ_r R_{n+1}ᵀ
        c1, s1 = c * cd - s * sd, s * cd + c * sd
        o_rot[i, 0, 0], o_rot[i, 0, 1], o_rot[i, 1, 0], o_rot[i, 1, 1] = c1, -s1, s1, c1
        if bad:
            o_sig[i, 0, 0] = o_sig[i, 0, 1] = o_sig[i, 1, 0] = o_sig[i, 1, 1] = np.nan
        else:
            cc, ss, cs = c1 * c1, s1 * s1, c1 * s1
            o_sig[i, 0, 0] = cc * l00 - 2.0 * cs * l01 + ss * l11
            o_sig[i, 1, 1] = ss * l00 + 2.0 * cs * l01 + cc * l11
            o_sig[i, 0, 1] = o_sig[i, 1, 0] = cs * (l00 - l11) + (cc - ss) * l01
        o_s[i, 0], o_s[i, 1], o_s[i, 2] = d00, d11, t01
        o_szz_dev[i] = dzz
        o_q[i] = q
        o_dk[i] = dk
        o_plastic[i] = plastic
        o_residual[i] = residual
