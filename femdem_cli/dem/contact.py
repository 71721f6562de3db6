"""Linear spring-dashpot contact with Coulomb friction, and what the contact loop accumulates.

Normal force on j (direction n from i to j): ``f_n = max(0, k_n*delta - c*v_n)`` with
``c = 2*alpha*sqrt(k_n*m_ij)``. Tangential force: a scalar along ``t = (-n_y, n_x)``,
incremented by ``-k_t*v_t*dt`` and capped at ``mu*k_n*delta`` (the Coulomb cap uses the elastic
normal force, so the dashpot cannot open or close the friction cone). Being a scalar in the
contact frame, it rotates with the contact. Pairs that are not touching have their history
reset to zero.

The same loop accumulates the unsymmetrised Love-Weber sum ``sum f (x) l``, the affine cell
stiffness used by the stress servo, and (only when ``measure`` is set) the per-grain
statistics needed by the equilibrium criteria.
"""

from __future__ import annotations

import numpy as np
from numba import njit

SLIDE_TOL = 1.0e-9  # a contact slides when |f_t| >= (1 - SLIDE_TOL) * mu * f_n


@njit(cache=True)
def contact_loop(s, v, w, r, hc, L, pi, pj, ft, cdamp, npair, kn, kt, mu, dt,
                 F, T, fl, stiff, measure, ncont, fmin, stats):
    """One pass over the neighbour pairs.

    Args:
      s, v (n, 2): reduced positions, fluctuating velocities. w, r (n,): spins, radii.
      hc, L (2, 2): cell matrix and velocity gradient.
      pi, pj (cap,) int32, ft (cap,), cdamp (cap,): pair indices, tangential force history,
        dashpot coefficient; first ``npair`` entries used.
      F (n, 2), T (n,): zeroed here and filled with contact forces and torques.
      fl (2, 2): zeroed, filled with sum_c f_a l_b (force on j, branch i->j).
      stiff (6,): zeroed, filled with the affine stiffness sums k (n_a l_a)^2 for xx, yy and
        the shear term, then the dashpot sums c (n_a l_a)^2 for the same three.
      measure: also fill ncont (n,) contacts per grain, fmin (n,) smallest contact-force
        magnitude per grain, and stats[:2] = [contacts, sliding]; stats[2] (always) the largest overlap / centre distance.
    """
    n = s.shape[0]
    for i in range(n):
        F[i, 0] = 0.0
        F[i, 1] = 0.0
        T[i] = 0.0
        if measure:
            ncont[i] = 0
            fmin[i] = np.inf
    # scalar accumulators: the compiler cannot keep array elements in registers (aliasing)
    fl00 = 0.0
    fl01 = 0.0
    fl10 = 0.0
    fl11 = 0.0
    k0 = 0.0
    k1 = 0.0
    k2 = 0.0
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    nc = 0
    nslide = 0
    maxov = 0.0
    h00 = hc[0, 0]
    h01 = hc[0, 1]
    h10 = hc[1, 0]
    h11 = hc[1, 1]
    L00 = L[0, 0]
    L01 = L[0, 1]
    L10 = L[1, 0]
    L11 = L[1, 1]
    for k in range(npair):
        i = pi[k]
        j = pj[k]
        dsx = s[j, 0] - s[i, 0]
        dsy = s[j, 1] - s[i, 1]
        dsx -= np.rint(dsx)
        dsy -= np.rint(dsy)
        lx = h00 * dsx + h01 * dsy
        ly = h10 * dsx + h11 * dsy
        d2 = lx * lx + ly * ly
        R = r[i] + r[j]
        if d2 >= R * R:
            ft[k] = 0.0
            continue
        d = np.sqrt(d2)
        invd = 1.0 / d
        nx = lx * invd
        ny = ly * invd
        tx = -ny
        ty = nx
        delta = R - d
        rw = r[i] * w[i] + r[j] * w[j]
        vrx = v[j, 0] - v[i, 0] + L00 * lx + L01 * ly - rw * tx
        vry = v[j, 1] - v[i, 1] + L10 * lx + L11 * ly - rw * ty
        vn = vrx * nx + vry * ny
        vt = vrx * tx + vry * ty
        fe = kn * delta
        fn = fe - cdamp[k] * vn
        if fn < 0.0:
            fn = 0.0
        f_t = ft[k] - kt * vt * dt
        lim = mu * fe
        slid = False
        if f_t > lim:
            f_t = lim
            slid = True
        elif f_t < -lim:
            f_t = -lim
            slid = True
        ft[k] = f_t
        fx = fn * nx + f_t * tx
        fy = fn * ny + f_t * ty
        F[j, 0] += fx
        F[j, 1] += fy
        F[i, 0] -= fx
        F[i, 1] -= fy
        T[i] -= r[i] * f_t
        T[j] -= r[j] * f_t
        fl00 += fx * lx
        fl01 += fx * ly
        fl10 += fy * lx
        fl11 += fy * ly
        a0 = (nx * lx) ** 2
        a1 = (ny * ly) ** 2
        a2 = (nx * ly) ** 2
        k0 += kn * a0 + kt * (tx * lx) ** 2
        k1 += kn * a1 + kt * (ty * ly) ** 2
        k2 += kn * a2 + kt * (tx * ly) ** 2
        c = cdamp[k]
        c0 += c * a0
        c1 += c * a1
        c2 += c * a2
        ov = delta * invd
        if ov > maxov:
            maxov = ov
        if measure and (fn > 0.0 or f_t != 0.0):
            # only contacts that carry force count (a dashpot can null a touching pair)
            nc += 1
            # a frictionless contact has no sticking state to leave: never counted as sliding
            if lim > 0.0 and (slid or abs(f_t) >= (1.0 - SLIDE_TOL) * lim):
                nslide += 1
            ncont[i] += 1
            ncont[j] += 1
            fm = np.sqrt(fx * fx + fy * fy)
            if fm < fmin[i]:
                fmin[i] = fm
            if fm < fmin[j]:
                fmin[j] = fm
    fl[0, 0] = fl00
    fl[0, 1] = fl01
    fl[1, 0] = fl10
    fl[1, 1] = fl11
    stiff[0] = k0
    stiff[1] = k1
    stiff[2] = k2
    stiff[3] = c0
    stiff[4] = c1
    stiff[5] = c2
    stats[2] = maxov
    if measure:
        stats[0] = nc
        stats[1] = nslide
