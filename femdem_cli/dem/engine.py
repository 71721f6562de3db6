"""One DEM time step over a packed REV state, and the status codes every kernel returns.

The state travels through numba as a tuple of arrays (structure of arrays, see
:func:`femdem_cli.dem.state.RevState.pack`); scalar parameters as one float array ``prm``
indexed by the constants below.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.cell import area, inverse, wrap
from femdem_cli.dem.contact import contact_loop
from femdem_cli.dem.integrators import GEAR3, gear_correct, gear_predict, leapfrog
from femdem_cli.dem.neighbours import affine_reach, reach_used, rebuild

# prm indices
KN, KT, MU, ALPHA, DT, SKIN, INTEG, REACH, PRESSURE, DMEAN, OVERLAP_MAX, ESTAR_MAX = range(12)
N_PRM = 12

# status codes
OK = 0
PAIR_OVERFLOW = 1
NOT_FINITE = 2
OVERLAP_BLOWUP = 3
KINETIC_BLOWUP = 4
ENERGY_GROWTH = 5
STATUS_TEXT = {
    OK: "ok",
    PAIR_OVERFLOW: "neighbour list capacity exceeded",
    NOT_FINITE: "non-finite forces or positions (unstable time step?)",
    OVERLAP_BLOWUP: "overlap blow-up (unstable time step or too fast loading)",
    KINETIC_BLOWUP: "kinetic energy blow-up (unstable time step or too fast loading)",
    ENERGY_GROWTH: "mechanical energy grows in a fixed cell (unstable time step)",
}


@njit(cache=True)
def force_rebuild(st, prm):
    """Rebuild the neighbour list now (at the start of every kernel call); returns a status."""
    (s, v, w, acc, jerk, wacc, wjerk, F, T, r, m, inv_m, inv_I, hc, pi, pj, ft, cdamp, npair,
     s_ref, hc_ref, fl, stiff, ncont, fmin, stats, hinv) = st
    np_ = rebuild(s, r, m, hc, prm[SKIN], prm[KN], prm[ALPHA], pi, pj, ft, cdamp, npair[0])
    if np_ < 0:
        return PAIR_OVERFLOW
    npair[0] = np_
    s_ref[:, :] = s
    hc_ref[:, :] = hc
    return OK


@njit(cache=True)
def step(st, prm, L, measure, want_stiff):
    """Advance one time step with cell velocity gradient L (2, 2); returns a status code.

    Forces are evaluated at the step's start (with ``measure`` the per-grain statistics too),
    then particles are integrated, wrapped, the cell is moved by ``dt*L@hc`` and the neighbour
    list is rebuilt when the skin is used up. ``want_stiff``: also the servo's stiffness sums.
    """
    (s, v, w, acc, jerk, wacc, wjerk, F, T, r, m, inv_m, inv_I, hc, pi, pj, ft, cdamp, npair,
     s_ref, hc_ref, fl, stiff, ncont, fmin, stats, hinv) = st
    dt = prm[DT]
    gear = int(prm[INTEG]) == GEAR3
    inverse(hc, hinv)
    if gear:
        gear_predict(s, v, w, acc, jerk, wacc, wjerk, hinv, dt)
    contact_loop(s, v, w, r, hc, L, pi, pj, ft, cdamp, npair[0], prm[KN], prm[KT], prm[MU], dt,
                 F, T, fl, stiff, want_stiff, measure, ncont, fmin, stats)
    if not np.isfinite(fl[0, 0] + fl[1, 1] + fl[0, 1] + fl[1, 0]):
        return NOT_FINITE
    if stats[2] > prm[OVERLAP_MAX]:
        return OVERLAP_BLOWUP
    if gear:
        gear_correct(s, v, w, acc, jerk, wacc, wjerk, F, T, inv_m, inv_I, hinv, dt)
        wrap(s)
    else:
        dmax2 = leapfrog(s, v, w, F, T, inv_m, inv_I, hinv, hc, s_ref, dt)
    h00 = hc[0, 0] + dt * (L[0, 0] * hc[0, 0] + L[0, 1] * hc[1, 0])
    h01 = hc[0, 1] + dt * (L[0, 0] * hc[0, 1] + L[0, 1] * hc[1, 1])
    h10 = hc[1, 0] + dt * (L[1, 0] * hc[0, 0] + L[1, 1] * hc[1, 0])
    h11 = hc[1, 1] + dt * (L[1, 0] * hc[0, 1] + L[1, 1] * hc[1, 1])
    hc[0, 0] = h00
    hc[0, 1] = h01
    hc[1, 0] = h10
    hc[1, 1] = h11
    if gear:
        used = reach_used(s, s_ref, hc, hc_ref, prm[REACH])
    else:
        used = 2.0 * np.sqrt(dmax2) + affine_reach(hc, hc_ref, prm[REACH])
    if used > prm[SKIN]:
        return force_rebuild(st, prm)
    return OK


@njit(cache=True)
def stress_of(st, out):
    """Homogenised Cauchy stress of the last force evaluation, tension positive, into out (2, 2)."""
    fl = st[21]
    hc = st[13]
    a = area(hc)
    for i in range(2):
        for j in range(2):
            out[i, j] = -fl[i, j] / a


@njit(cache=True)
def kinetic_estar(st, prm):
    """Kinetic energies of the last measured step, in units of P d^2 per grain.

    Returns (E*, n_c, E_all): E* = sum(m v^2/2 + I w^2/2) / (n_c P d^2) over the n_c grains
    with a contact (infinite when no grain has one: a gas is no equilibrium), and E_all the
    same over all grains (what a blow-up check needs: rattlers and flying grains included).
    """
    v = st[1]
    w = st[2]
    m = st[10]
    inv_I = st[12]
    ncont = st[23]
    e = 0.0
    e_all = 0.0
    nc = 0
    n = v.shape[0]
    for i in range(n):
        ek = 0.5 * m[i] * (v[i, 0] ** 2 + v[i, 1] ** 2) + 0.5 * w[i] ** 2 / inv_I[i]
        e_all += ek
        if ncont[i] > 0:
            e += ek
            nc += 1
    scale = prm[PRESSURE] * prm[DMEAN] ** 2
    e_all /= n * scale
    if nc == 0:
        return np.inf, 0, e_all
    return e / (nc * scale), nc, e_all
