"""Linear spring-dashpot contact with Coulomb friction, and what the contact loop accumulates.

Normal force on j (direction n from i to j): ``f_n = max(0, k_n*delta - c*v_n)`` with
``c = 2*alpha*sqrt(k_n*m_ij)``. Tangential force: a scalar along ``t = (-n_y, n_x)``,
incremented by ``-k_t*v_t*dt`` and capped at ``mu*k_n*delta`` (the Coulomb cap uses the elastic
normal force, so the dashpot cannot open or close the friction cone). Being a scalar in the
contact frame, it rotates with the contact. Pairs that are not touching have their history
reset to zero.

The same loop accumulates the unsymmetrised Love-Weber sum ``sum f (x) l``, on request the
affine cell stiffness used by the stress servo, and (only when ``measure`` is set) the
per-grain statistics needed by the equilibrium criteria.

Speed notes (this loop is most of the DEM cost): the grain data a pair reads is first copied
into one array of 8 doubles per grain (one cache line, one base pointer: fewer registers
spilled), forces are summed in registers while the first grain of the sorted pairs does not
change, and FMA contraction is allowed (``fastmath`` without reassociation or no-NaN
assumptions, so sums keep their order and instabilities still show as NaN).
"""

from __future__ import annotations

import numpy as np
from numba import njit

SLIDE_TOL = 1.0e-9  # a contact slides when |f_t| >= (1 - SLIDE_TOL) * mu * f_n
FASTMATH = {"contract", "arcp", "nsz"}


@njit(cache=True, fastmath=FASTMATH)
def contact_loop(s, v, w, r, hc, L, pi, pj, ft, cdamp, npair, kn, kt, mu, dt,
                 F, T, fl, stiff, want_stiff, measure, ncont, fmin, stats):
    """One pass over the neighbour pairs.

    Args:
      s, v (n, 2): reduced positions, fluctuating velocities. w, r (n,): spins, radii.
      hc, L (2, 2): cell matrix and velocity gradient.
      pi, pj (cap,) uint32, ft (cap,), cdamp (cap,): pair indices (sorted by pi), tangential
        force history, dashpot coefficient; first ``npair`` entries used.
      F (n, 2), T (n,): overwritten with contact forces and torques.
      fl (2, 2): overwritten with sum_c f_a l_b (force on j, branch i->j).
      stiff (6,): with ``want_stiff``, the affine stiffness sums k (n_a l_a)^2 for xx, yy and
        the shear term, then the dashpot sums c (n_a l_a)^2 for the same three (else zeros).
      measure: also fill ncont (n,) contacts per grain, fmin (n,) smallest contact-force
        magnitude per grain, stats[:2] = [contacts, sliding] and stats[3] the elastic energy
        (normal and tangential springs); stats[2] (always) the largest overlap / centre distance.

    Spins ``w`` are fluctuations about the affine spin (L_yx - L_xy)/2, as velocities are
    about the affine velocity; the torque lever arms reach the contact point, r - delta/2.
    """
    n = s.shape[0]
    # AoS copy of what a pair reads: one cache line per grain, one base pointer
    P = np.empty((n, 8))
    for a in range(n):
        P[a, 0] = s[a, 0]
        P[a, 1] = s[a, 1]
        P[a, 2] = v[a, 0]
        P[a, 3] = v[a, 1]
        P[a, 4] = w[a]
        P[a, 5] = r[a]
        P[a, 6] = 0.0
        P[a, 7] = 0.0
    Q = np.zeros((n, 4))  # fx, fy, torque, padding
    if measure:
        for a in range(n):
            ncont[a] = 0
            fmin[a] = np.inf
    # scalar accumulators: the compiler cannot keep array elements in registers (aliasing)
    fl00 = fl01 = fl10 = fl11 = 0.0
    k0 = k1 = k2 = c0 = c1 = c2 = 0.0
    nc = 0
    nslide = 0
    maxov = 0.0
    h00, h01, h10, h11 = hc[0, 0], hc[0, 1], hc[1, 0], hc[1, 1]
    L00, L01, L10, L11 = L[0, 0], L[0, 1], L[1, 0], L[1, 1]
    wa = 0.5 * (L10 - L01)  # spin of the affine field
    eel = 0.0
    # pairs come sorted by i: grain i's force is summed in registers until i changes
    cur = -1
    ax = ay = at = 0.0
    for k in range(npair):
        i = pi[k]
        j = pj[k]
        if i != cur:
            if cur >= 0:
                Q[cur, 0] += ax
                Q[cur, 1] += ay
                Q[cur, 2] += at
            cur = i
            ax = ay = at = 0.0
        dsx = P[j, 0] - P[i, 0]
        dsy = P[j, 1] - P[i, 1]
        dsx -= np.rint(dsx)
        dsy -= np.rint(dsy)
        lx = h00 * dsx + h01 * dsy
        ly = h10 * dsx + h11 * dsy
        d2 = lx * lx + ly * ly
        ri = P[i, 5]
        rj = P[j, 5]
        R = ri + rj
        if d2 >= R * R:
            ft[k] = 0.0
            continue
        d = np.sqrt(d2)
        invd = 1.0 / d
        nx = lx * invd
        ny = ly * invd
        delta = R - d
        # lever arms to the contact point (they add up to |l|) and spins about the affine
        # spin: a pair turning rigidly with the cell does not slip (objectivity)
        ai = ri - 0.5 * delta
        aj = rj - 0.5 * delta
        rw = ai * (P[i, 4] + wa) + aj * (P[j, 4] + wa)
        vrx = P[j, 2] - P[i, 2] + L00 * lx + L01 * ly + rw * ny
        vry = P[j, 3] - P[i, 3] + L10 * lx + L11 * ly - rw * nx
        vn = vrx * nx + vry * ny
        vt = vry * nx - vrx * ny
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
        fx = fn * nx - f_t * ny
        fy = fn * ny + f_t * nx
        Q[j, 0] += fx
        Q[j, 1] += fy
        Q[j, 2] -= aj * f_t
        ax -= fx
        ay -= fy
        at -= ai * f_t
        fl00 += fx * lx
        fl01 += fx * ly
        fl10 += fy * lx
        fl11 += fy * ly
        if want_stiff:
            # affine stiffness sums (t = (-n_y, n_x)): kn (n_a l_b)^2 + kt (t_a l_b)^2
            a0 = nx * lx
            a0 *= a0
            a1 = ny * ly
            a1 *= a1
            a2 = nx * ly
            a2 *= a2
            b0 = ny * lx
            b0 *= b0
            # (t_y l_y)^2 = (n_x l_y)^2 = a2 and (t_x l_y)^2 = (n_y l_y)^2 = a1
            k0 += kn * a0 + kt * b0
            k1 += kn * a1 + kt * a2
            k2 += kn * a2 + kt * a1
            c = cdamp[k]
            c0 += c * a0
            c1 += c * a1
            c2 += c * a2
        ov = delta * invd
        if ov > maxov:
            maxov = ov
        if measure:
            eel += 0.5 * fe * delta + (0.5 * f_t * f_t / kt if kt > 0.0 else 0.0)
        if measure and (fn > 0.0 or f_t != 0.0):
            nc += 1
            if lim > 0.0 and (slid or abs(f_t) >= (1.0 - SLIDE_TOL) * lim):
                nslide += 1
            ncont[i] += 1
            ncont[j] += 1
            fm = np.sqrt(fx * fx + fy * fy)
            if fm < fmin[i]:
                fmin[i] = fm
            if fm < fmin[j]:
                fmin[j] = fm
    if cur >= 0:
        Q[cur, 0] += ax
        Q[cur, 1] += ay
        Q[cur, 2] += at
    for a in range(n):
        F[a, 0] = Q[a, 0]
        F[a, 1] = Q[a, 1]
        T[a] = Q[a, 2]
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
        stats[3] = eel
