"""Linear spring-dashpot contact with Coulomb friction, and what the contact loop accumulates.

Normal force on j (direction n from i to j): ``f_n = max(0, k_n*delta - c*v_n)`` with
``c = 2*alpha*sqrt(k_n*m_ij)``. Tangential force: a scalar along ``t = (-n_y, n_x)``,
incremented by ``-k_t*v_t*dt`` and capped at ``mu*k_n*delta`` (the Coulomb cap uses the elastic
normal force, so the dashpot cannot open or close the friction cone). Being a scalar in the
contact frame, it rotates with the contact. Pairs that are not touching have their history
reset to zero.

The loop also accumulates the unsymmetrised Love-Weber sum ``sum f (x) l``, on request the
affine cell stiffness used by the stress servo, and (only when ``measure`` is set) the
per-grain statistics needed by the equilibrium criteria.

It runs in two passes (this is most of the DEM cost):

1. :func:`pair_law`, over pairs, vectorised: it gathers the two grains' records, evaluates the
   law branch-free (a pair that does not touch is masked, not skipped) and writes per-pair
   results — no scatter, no reduction, so LLVM vectorises it (see ``codegen.py``: noalias
   arguments, IEEE division, 512-bit vectors where the CPU has them);
2. :func:`scatter`, over pairs, scalar: adds the per-pair forces to the grains (the first
   grain's sum kept in registers while it does not change: pairs are sorted by it), in pair
   order, as the single-pass loop it replaces did;
3. the cell sums (Love-Weber, largest overlap, the servo's stiffness), vectorised reductions.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.codegen import FASTMATH, VECTOR_KERNEL
from femdem_cli.dem.kernel_state import ST_CONTACTS, ST_ELASTIC, ST_OVERLAP, ST_SLIDING

SLIDE_TOL = 1.0e-9  # a contact slides when |f_t| >= (1 - SLIDE_TOL) * mu * f_n


@njit(**VECTOR_KERNEL)
def pair_law(rec, pi, pj, pri, prj, ft, cdamp, npair, h00, h01, h10, h11, L00, L01, L10, L11,
             kn, kt, mu, dt, omax, full, pfx, pfy, plx, ply, pdl, pinvd, pfn):
    """The contact law of every pair, one pass, no scatter; returns how many touching pairs
    overlap by more than ``omax`` of their centre distance (an integer sum vectorises, a max
    would not).

    Args:
      rec (n, 8): per grain s_x, s_y, v_x, v_y, w (fluctuating spin), padding.
      pi, pj (cap,) uint32, pri, prj (cap,): pair grains and their radii.
      ft (cap,): tangential history, updated. cdamp (cap,): dashpot coefficients.
      h00..h11, L00..L11: the cell matrix and the velocity gradient, entry by entry.
      Outputs (cap,): force on j (pfx, pfy), branch vector i -> j, overlap (0 if not
      touching); with ``full`` also 1 / distance and the normal force (what the stiffness sums
      and the measuring pass read: skipped on plain steps).

    Every array argument must be its own memory (they are marked noalias).
    """
    wa = 0.5 * (L10 - L01)  # spin of the affine field
    nbig = 0
    for k in range(npair):
        i = pi[k]
        j = pj[k]
        dsx = rec[j, 0] - rec[i, 0]
        dsy = rec[j, 1] - rec[i, 1]
        dsx -= np.rint(dsx)
        dsy -= np.rint(dsy)
        lx = h00 * dsx + h01 * dsy
        ly = h10 * dsx + h11 * dsy
        d2 = lx * lx + ly * ly
        ri = pri[k]
        rj = prj[k]
        R = ri + rj
        touch = d2 < R * R
        d = np.sqrt(d2)
        invd = 1.0 / d
        nx = lx * invd
        ny = ly * invd
        delta = R - d
        # lever arms to the contact point (they add up to |l|) and spins about the affine
        # spin: a pair turning rigidly with the cell does not slip (objectivity)
        ai = ri - 0.5 * delta
        aj = rj - 0.5 * delta
        rw = ai * (rec[i, 4] + wa) + aj * (rec[j, 4] + wa)
        vrx = rec[j, 2] - rec[i, 2] + L00 * lx + L01 * ly + rw * ny
        vry = rec[j, 3] - rec[i, 3] + L10 * lx + L11 * ly - rw * nx
        vn = vrx * nx + vry * ny
        vt = vry * nx - vrx * ny
        fe = kn * delta
        fn = max(fe - cdamp[k] * vn, 0.0)
        lim = mu * fe
        f_t = min(max(ft[k] - kt * vt * dt, -lim), lim)
        # masks, not branches: the loop stays one vector stream
        fn = fn if touch else 0.0
        f_t = f_t if touch else 0.0
        ft[k] = f_t
        pfx[k] = fn * nx - f_t * ny
        pfy[k] = fn * ny + f_t * nx
        plx[k] = lx
        ply[k] = ly
        pdl[k] = delta if touch else 0.0
        if full:  # loop-invariant: LLVM unswitches it into two vector loops
            pinvd[k] = invd
            pfn[k] = fn
        nbig += 1 if touch and delta * invd > omax else 0
    return nbig


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def scatter(pi, pj, pfx, pfy, plx, ply, pri, prj, pdl, ft, npair, F, T, fl, sums):
    """Add the per-pair forces and torques of :func:`pair_law` to the grains, F (n, 2) and
    T (n,), and with ``sums`` make the Love-Weber sum fl (2, 2) = sum f_a l_b (force on j,
    branch i -> j); without, fl is set to NaN (no stale stress can pass for a current one).

    Scalar (two pairs may share a grain). Pairs are sorted by i, so grain i's sum is kept in
    registers until i changes. Every sum runs in pair order and the torques are formed here
    from the lever arms (r - delta/2) and f_t as the single-pass loop did (a fused
    multiply-subtract): the results are bitwise those of that loop, whatever the vector width.
    """
    n = F.shape[0]
    for a in range(n):
        F[a, 0] = 0.0
        F[a, 1] = 0.0
        T[a] = 0.0
    if not sums:
        _scatter_forces(pi, pj, pfx, pfy, pri, prj, pdl, ft, npair, F, T)
        fl[:, :] = np.nan
        return
    fl00 = fl01 = fl10 = fl11 = 0.0
    cur = -1
    ax = ay = at = 0.0
    for k in range(npair):
        i = pi[k]
        j = pj[k]
        if i != cur:
            if cur >= 0:
                F[cur, 0] += ax
                F[cur, 1] += ay
                T[cur] += at
            cur = i
            ax = ay = at = 0.0
        fx = pfx[k]
        fy = pfy[k]
        f_t = ft[k]
        half = 0.5 * pdl[k]
        F[j, 0] += fx
        F[j, 1] += fy
        T[j] -= (prj[k] - half) * f_t
        ax -= fx
        ay -= fy
        at -= (pri[k] - half) * f_t
        lx = plx[k]
        ly = ply[k]
        fl00 += fx * lx
        fl01 += fx * ly
        fl10 += fy * lx
        fl11 += fy * ly
    if cur >= 0:
        F[cur, 0] += ax
        F[cur, 1] += ay
        T[cur] += at
    fl[0, 0] = fl00
    fl[0, 1] = fl01
    fl[1, 0] = fl10
    fl[1, 1] = fl11


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _scatter_forces(pi, pj, pfx, pfy, pri, prj, pdl, ft, npair, F, T):
    """:func:`scatter` without the Love-Weber sums (their 4-cycle add chains cost ~1 us a step
    on 1000 pairs): for the steps on which no stress is read."""
    cur = -1
    ax = ay = at = 0.0
    for k in range(npair):
        i = pi[k]
        j = pj[k]
        if i != cur:
            if cur >= 0:
                F[cur, 0] += ax
                F[cur, 1] += ay
                T[cur] += at
            cur = i
            ax = ay = at = 0.0
        fx = pfx[k]
        fy = pfy[k]
        f_t = ft[k]
        half = 0.5 * pdl[k]
        F[j, 0] += fx
        F[j, 1] += fy
        T[j] -= (prj[k] - half) * f_t
        ax -= fx
        ay -= fy
        at -= (pri[k] - half) * f_t
    if cur >= 0:
        F[cur, 0] += ax
        F[cur, 1] += ay
        T[cur] += at


@njit(**dict(VECTOR_KERNEL, fastmath=FASTMATH | {"reassoc"}))
def finite_sum(x):
    """Sum of x (m,), in any order (reassociation lets it vectorise): only its finiteness is
    used — a NaN or an infinity anywhere makes it non-finite whatever the order."""
    t = 0.0
    for i in range(x.shape[0]):
        t += x[i]
    return t


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def stiffness_sums(plx, ply, pdl, pinvd, cdamp, npair, kn, kt, out):
    """The servo's affine stiffness sums over touching pairs, into out (7,), for a component ab
    driven by L_ab: kn (n_a l_b)^2 + kt (t_a l_b)^2 for xx, yy, xy (slots 0-2), the dashpot sums
    c (n_a l_b)^2 for xx, yy and the shear pair (3-5; equal for xy and yx), and yx (slot 6).
    In pair order, with the single-pass loop's arithmetic (bitwise its results)."""
    k0 = k1 = k2 = k3 = c0 = c1 = c2 = 0.0
    for k in range(npair):
        if pdl[k] <= 0.0:
            continue
        lx = plx[k]
        ly = ply[k]
        invd = pinvd[k]
        nx = lx * invd
        ny = ly * invd
        # t = (-n_y, n_x): kn (n_a l_b)^2 + kt (t_a l_b)^2, with (t_y l_y)^2 = (n_x l_y)^2 = a2
        # and (t_x l_y)^2 = (n_y l_y)^2 = a1
        a0 = nx * lx
        a0 *= a0
        a1 = ny * ly
        a1 *= a1
        a2 = nx * ly
        a2 *= a2
        b0 = ny * lx
        b0 *= b0
        k0 += kn * a0 + kt * b0
        k1 += kn * a1 + kt * a2
        k2 += kn * a2 + kt * a1
        k3 += kn * b0 + kt * a0  # yx: (n_y l_x)^2 and (t_y l_x)^2 = (n_x l_x)^2
        c = cdamp[k]
        c0 += c * a0
        c1 += c * a1
        c2 += c * a2
    out[0] = k0
    out[1] = k1
    out[2] = k2
    out[3] = c0
    out[4] = c1
    out[5] = c2
    out[6] = k3


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _measure(ks, npair, kn, kt, mu):
    """Per-grain contact counts and smallest contact forces, contacts, sliding contacts and
    the elastic energy, from the per-pair results (measuring steps only)."""
    ncont, fmin, stats = ks.ncont, ks.fmin, ks.stats
    pi, pj, ft, pdl, pfn, pfx, pfy = ks.pi, ks.pj, ks.ft, ks.pdl, ks.pfn, ks.pfx, ks.pfy
    for a in range(ncont.shape[0]):
        ncont[a] = 0
        fmin[a] = np.inf
    nc = 0
    nslide = 0
    eel = 0.0
    maxov = 0.0
    for k in range(npair):
        delta = pdl[k]
        if delta <= 0.0:
            continue
        maxov = max(maxov, delta * ks.pinvd[k])
        f_t = ft[k]
        fe = kn * delta
        eel += 0.5 * fe * delta + (0.5 * f_t * f_t / kt if kt > 0.0 else 0.0)
        if pfn[k] > 0.0 or f_t != 0.0:
            lim = mu * fe
            nc += 1
            if lim > 0.0 and abs(f_t) >= (1.0 - SLIDE_TOL) * lim:
                nslide += 1
            i = pi[k]
            j = pj[k]
            ncont[i] += 1
            ncont[j] += 1
            fx = pfx[k]
            fy = pfy[k]
            fm = np.sqrt(fx * fx + fy * fy)
            if fm < fmin[i]:
                fmin[i] = fm
            if fm < fmin[j]:
                fmin[j] = fm
    stats[ST_CONTACTS] = nc
    stats[ST_SLIDING] = nslide
    stats[ST_ELASTIC] = eel
    stats[ST_OVERLAP] = maxov


@njit(cache=True, nogil=True)
def gather_records(ks):
    """Copy what a pair reads of each grain into ks.rec (n, 8): one cache line per grain."""
    rec, s, v, w = ks.rec, ks.s, ks.v, ks.w
    for a in range(s.shape[0]):
        rec[a, 0] = s[a, 0]
        rec[a, 1] = s[a, 1]
        rec[a, 2] = v[a, 0]
        rec[a, 3] = v[a, 1]
        rec[a, 4] = w[a]


@njit(cache=True, nogil=True)
def contact_loop(ks, L, kn, kt, mu, dt, omax, want_stiff, measure):
    """One force evaluation of the kernel state ``ks`` under the velocity gradient L (2, 2):
    :func:`gather_records` then :func:`contact_forces` (see there), the stress sums made."""
    gather_records(ks)
    return contact_forces(ks, L, kn, kt, mu, dt, omax, want_stiff, measure, True)


@njit(cache=True, nogil=True)
def contact_forces(ks, L, kn, kt, mu, dt, omax, want_stiff, measure, want_stress):
    """One force evaluation from the grain records ks.rec (which must be current).

    Overwrites ks.F, ks.T, ks.fl (the Love-Weber sum with ``want_stress`` or ``measure``, else
    NaN), ks.stiff (the servo's sums only with ``want_stiff``, else zeros) and, with
    ``measure``, ks.ncont, ks.fmin and ks.stats. Updates the tangential history
    ks.ft. Returns the number of pairs overlapping by more than ``omax`` of their distance.

    Spins are fluctuations about the affine spin (L_yx - L_xy)/2, as velocities are about the
    affine velocity; the torque lever arms reach the contact point, r - delta/2.
    """
    hc = ks.hc
    npair = ks.npair[0]
    full = want_stiff or measure
    nbig = pair_law(ks.rec, ks.pi, ks.pj, ks.pri, ks.prj, ks.ft, ks.cdamp, npair,
                    hc[0, 0], hc[0, 1], hc[1, 0], hc[1, 1], L[0, 0], L[0, 1], L[1, 0], L[1, 1],
                    kn, kt, mu, dt, omax, full, ks.pfx, ks.pfy, ks.plx, ks.ply, ks.pdl,
                    ks.pinvd, ks.pfn)
    sums = want_stress or measure
    scatter(ks.pi, ks.pj, ks.pfx, ks.pfy, ks.plx, ks.ply, ks.pri, ks.prj, ks.pdl, ks.ft, npair,
            ks.F, ks.T, ks.fl, sums)
    if want_stiff:
        stiffness_sums(ks.plx, ks.ply, ks.pdl, ks.pinvd, ks.cdamp, npair, kn, kt, ks.stiff)
    else:
        ks.stiff[:] = 0.0
    if measure:
        _measure(ks, npair, kn, kt, mu)
    return nbig
