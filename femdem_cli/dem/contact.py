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

It runs in passes over contiguous per-pair arrays (this is most of the DEM cost):

1. :func:`pair_geometry`, vectorised: gathers the two grains' positions, writes branch vectors,
   overlaps and inverse distances;
2. :func:`pair_law`, vectorised: gathers velocities and spins, evaluates the law branch-free (a
   pair that does not touch is masked, not skipped) and writes per-pair forces and torques — no
   scatter, no reduction, so LLVM vectorises both (see ``codegen.py``: noalias arguments, IEEE
   division, 512-bit vectors where the CPU has them). Grain data are read from the flat state
   arrays: on CPUs without fast gathers (AMD Zen 3: LLVM emulates a gather with scalar loads)
   a per-grain record cost a copy per step and saved nothing;
3. :func:`scatter`, over pairs, scalar: adds the per-pair forces to the grains (the first
   grain's sum kept in registers while it does not change: pairs are sorted by it), in pair
   order;
4. the cell sums (Love-Weber, largest overlap, the servo's stiffness), on the steps that read
   them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.codegen import FASTMATH, VECTOR_KERNEL
from femdem_cli.dem.kernel_state import ST_CONTACTS, ST_ELASTIC, ST_OVERLAP, ST_SLIDING

SLIDE_TOL = 1.0e-9  # a contact slides when |f_t| >= (1 - SLIDE_TOL) * mu * f_n


@njit(**VECTOR_KERNEL)
def pair_geometry(s, pi, pj, pri, prj, npair, h00, h01, h10, h11, plx, ply, pdl, pinvd):
    """First pass of the contact law: branch vectors, overlaps and inverse distances.

    Args:
      s (2 n,): reduced positions, grain a at 2a (flat: a gather's address is a shift, not a
        multiply by a run-time stride).
      pi, pj (cap,) uint32, pri, prj (cap,): pair grains and their radii.
      h00..h11: the cell matrix, entry by entry.
      Outputs (cap,): branch vector i -> j (plx, ply), overlap delta (pdl; 0 when not
        touching), 1 / centre distance (pinvd).

    The law runs in two passes because one pass's dependency chain (gathers, square root,
    divide, then the forces) is longer than the out-of-order window holds: two shorter loops
    overlap more iterations (measured 5.0 against 5.6 us on 981 pairs, AVX2). Every array
    argument must be its own memory (they are marked noalias).
    """
    for k in range(npair):
        i = 2 * np.int64(pi[k])
        j = 2 * np.int64(pj[k])
        dsx = s[j] - s[i]
        dsy = s[j + 1] - s[i + 1]
        dsx -= np.rint(dsx)
        dsy -= np.rint(dsy)
        lx = h00 * dsx + h01 * dsy
        ly = h10 * dsx + h11 * dsy
        d = np.sqrt(lx * lx + ly * ly)
        plx[k] = lx
        ply[k] = ly
        # max, not a masked store in pass 2 (masked stores are slow on AMD's cores)
        pdl[k] = max(pri[k] + prj[k] - d, 0.0)
        pinvd[k] = 1.0 / d


@njit(**VECTOR_KERNEL)
def pair_law(v, w, pi, pj, pri, prj, ft, cdamp, npair, L00, L01, L10, L11,
             kn, kt, mu, dt, omax, measure, plx, ply, pinvd, pdl, pfx, pfy, pti, ptj, pfn):
    """Second pass: the contact law of every pair from :func:`pair_geometry`'s results, no
    scatter; returns how many touching pairs overlap by more than ``omax`` of their centre
    distance (an integer sum vectorises, a max would not).

    Args:
      v (2 n,), w (n,): fluctuating velocities (flat) and spins.
      pi, pj, pri, prj: as :func:`pair_geometry`.
      ft (cap,): tangential history, updated. cdamp (cap,): dashpot coefficients.
      L00..L11: the velocity gradient, entry by entry.
      plx, ply, pinvd, pdl (cap,): from :func:`pair_geometry`.
      Outputs (cap,): force on j (pfx, pfy), the torque magnitudes (r - delta/2) f_t on i and
      j (pti, ptj: i gets -pti, j gets -ptj); with ``measure`` the normal force pfn (what the
      measuring pass reads: skipped on plain steps).

    Every array argument must be its own memory (they are marked noalias).
    """
    wa = 0.5 * (L10 - L01)  # spin of the affine field
    nbig = 0
    for k in range(npair):
        i = np.int64(pi[k])
        j = np.int64(pj[k])
        lx = plx[k]
        ly = ply[k]
        invd = pinvd[k]
        delta = pdl[k]
        touch = delta > 0.0
        nx = lx * invd
        ny = ly * invd
        # lever arms to the contact point (they add up to |l|) and spins about the affine
        # spin: a pair turning rigidly with the cell does not slip (objectivity)
        ai = pri[k] - 0.5 * delta
        aj = prj[k] - 0.5 * delta
        rw = ai * (w[i] + wa) + aj * (w[j] + wa)
        vrx = v[2 * j] - v[2 * i] + L00 * lx + L01 * ly + rw * ny
        vry = v[2 * j + 1] - v[2 * i + 1] + L10 * lx + L11 * ly - rw * nx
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
        pti[k] = ai * f_t
        ptj[k] = aj * f_t
        if measure:  # loop-invariant: LLVM unswitches it into two vector loops
            pfn[k] = fn
        nbig += 1 if touch and delta * invd > omax else 0
    return nbig


@njit(cache=True, nogil=True)
def cell_rate_dashpot_sum(ks, L, kn, out):
    """out (2, 2) = sum over touching pairs of (f_n - f_n°) n (x) l, f_n° the normal force
    without the dashpot's response to the cell's affine velocity (L l).n: the part of the
    Love-Weber sum of the *next* force evaluation (from the grains' current positions and
    velocities, the pair list of that evaluation) that the imposed strain rate drives. The
    grains' fluctuating motion keeps its dashpots. Writes the pair geometry scratch arrays,
    which the force evaluation rewrites from the same positions."""
    hc = ks.hc
    npair = ks.npair[0]
    n = ks.w.shape[0]
    pair_geometry(ks.s.reshape(2 * n), ks.pi, ks.pj, ks.pri, ks.prj, npair, hc[0, 0], hc[0, 1],
                  hc[1, 0], hc[1, 1], ks.plx, ks.ply, ks.pdl, ks.pinvd)
    v = ks.v.reshape(2 * n)
    s00 = s01 = s10 = s11 = 0.0
    for k in range(npair):
        delta = ks.pdl[k]
        if delta <= 0.0:
            continue
        i = np.int64(ks.pi[k])
        j = np.int64(ks.pj[k])
        lx = ks.plx[k]
        ly = ks.ply[k]
        nx = lx * ks.pinvd[k]
        ny = ly * ks.pinvd[k]
        v_fluct = (v[2 * j] - v[2 * i]) * nx + (v[2 * j + 1] - v[2 * i + 1]) * ny
        v_cell = (L[0, 0] * lx + L[0, 1] * ly) * nx + (L[1, 0] * lx + L[1, 1] * ly) * ny
        fe = kn * delta
        c = ks.cdamp[k]
        d = max(fe - c * (v_fluct + v_cell), 0.0) - max(fe - c * v_fluct, 0.0)
        s00 += d * nx * lx
        s01 += d * nx * ly
        s10 += d * ny * lx
        s11 += d * ny * ly
    out[0, 0] = s00
    out[0, 1] = s01
    out[1, 0] = s10
    out[1, 1] = s11


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def scatter(pi, pj, pfx, pfy, pti, ptj, plx, ply, npair, F, T, fl, sums):
    """Add the per-pair forces and torques of :func:`pair_law` to the grains, F (2 n,) flat
    (grain a at 2a: a constant stride, no multiply per access) and T (n,), and with ``sums``
    make the Love-Weber sum fl (2, 2) = sum f_a l_b (force on j, branch i -> j); without, fl is
    set to NaN (no stale stress can pass for a current one).

    Scalar (two pairs may share a grain). Pairs are sorted by i, so grain i's sum is kept in
    registers until i changes. Every sum runs in pair order, whatever the vector width.
    """
    for a in range(T.shape[0]):
        F[2 * a] = 0.0
        F[2 * a + 1] = 0.0
        T[a] = 0.0
    if not sums:
        _scatter_forces(pi, pj, pfx, pfy, pti, ptj, npair, F, T)
        fl[:, :] = np.nan
        return
    fl00 = fl01 = fl10 = fl11 = 0.0
    cur = -1
    ax = ay = at = 0.0
    for k in range(npair):
        i = np.int64(pi[k])
        j = np.int64(pj[k])
        if i != cur:
            if cur >= 0:
                F[2 * cur] += ax
                F[2 * cur + 1] += ay
                T[cur] += at
            cur = i
            ax = ay = at = 0.0
        fx = pfx[k]
        fy = pfy[k]
        F[2 * j] += fx
        F[2 * j + 1] += fy
        T[j] -= ptj[k]
        ax -= fx
        ay -= fy
        at -= pti[k]
        lx = plx[k]
        ly = ply[k]
        fl00 += fx * lx
        fl01 += fx * ly
        fl10 += fy * lx
        fl11 += fy * ly
    if cur >= 0:
        F[2 * cur] += ax
        F[2 * cur + 1] += ay
        T[cur] += at
    fl[0, 0] = fl00
    fl[0, 1] = fl01
    fl[1, 0] = fl10
    fl[1, 1] = fl11


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _scatter_forces(pi, pj, pfx, pfy, pti, ptj, npair, F, T):
    """:func:`scatter` without the Love-Weber sums (their 4-cycle add chains cost ~1 us a step
    on 1000 pairs): for the steps on which no stress is read."""
    cur = -1
    ax = ay = at = 0.0
    for k in range(npair):
        i = np.int64(pi[k])
        j = np.int64(pj[k])
        if i != cur:
            if cur >= 0:
                F[2 * cur] += ax
                F[2 * cur + 1] += ay
                T[cur] += at
            cur = i
            ax = ay = at = 0.0
        fx = pfx[k]
        fy = pfy[k]
        F[2 * j] += fx
        F[2 * j + 1] += fy
        T[j] -= ptj[k]
        ax -= fx
        ay -= fy
        at -= pti[k]
    if cur >= 0:
        F[2 * cur] += ax
        F[2 * cur + 1] += ay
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
    In pair order, one sequential sum each (the same bits whatever the vector width); checked
    slot by slot against a ring of contacts' closed form in tests/dem/test_guards.py."""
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
def contact_loop(ks, L, kn, kt, mu, dt, omax, want_stiff, measure):
    """One force evaluation of the kernel state ``ks`` under the velocity gradient L (2, 2):
    :func:`contact_forces` (see there), the stress sums made."""
    return contact_forces(ks, L, kn, kt, mu, dt, omax, want_stiff, measure, True)


# without reference counting, as engine.step (see there)
@njit(cache=True, nogil=True, _nrt=False)
def contact_forces(ks, L, kn, kt, mu, dt, omax, want_stiff, measure, want_stress):
    """One force evaluation from the grains' current positions, velocities and spins.

    Overwrites ks.F, ks.T, ks.fl (the Love-Weber sum with ``want_stress`` or ``measure``, else
    NaN), ks.stiff (the servo's sums only with ``want_stiff``, else zeros) and, with
    ``measure``, ks.ncont, ks.fmin and ks.stats. Updates the tangential history
    ks.ft. Returns the number of pairs overlapping by more than ``omax`` of their distance.

    Spins are fluctuations about the affine spin (L_yx - L_xy)/2, as velocities are about the
    affine velocity; the torque lever arms reach the contact point, r - delta/2.
    """
    hc = ks.hc
    npair = ks.npair[0]
    n = ks.w.shape[0]
    pair_geometry(ks.s.reshape(2 * n), ks.pi, ks.pj, ks.pri, ks.prj, npair, hc[0, 0], hc[0, 1],
                  hc[1, 0], hc[1, 1], ks.plx, ks.ply, ks.pdl, ks.pinvd)
    nbig = pair_law(ks.v.reshape(2 * n), ks.w, ks.pi, ks.pj, ks.pri, ks.prj, ks.ft, ks.cdamp,
                    npair, L[0, 0], L[0, 1], L[1, 0], L[1, 1], kn, kt, mu, dt, omax, measure,
                    ks.plx, ks.ply, ks.pinvd, ks.pdl, ks.pfx, ks.pfy, ks.pti, ks.ptj, ks.pfn)
    sums = want_stress or measure
    scatter(ks.pi, ks.pj, ks.pfx, ks.pfy, ks.pti, ks.ptj, ks.plx, ks.ply, npair,
            ks.F.reshape(2 * n), ks.T, ks.fl, sums)
    if want_stiff:
        stiffness_sums(ks.plx, ks.ply, ks.pdl, ks.pinvd, ks.cdamp, npair, kn, kt, ks.stiff)
    else:
        ks.stiff[:] = 0.0
    if measure:
        _measure(ks, npair, kn, kt, mu)
    return nbig
