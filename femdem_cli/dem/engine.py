"""One DEM time step over a REV's kernel state, and the status codes every kernel returns.

The state travels through numba as one named tuple (``kernel_state.KernelState``), the scalar
parameters as another (``prm``, a ``scalars.DemScalars``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli import interrupts
from femdem_cli.dem.cell import area, inverse, wrap
from femdem_cli.dem.contact import contact_forces, finite_sum
from femdem_cli.dem.integrators import GEAR3, gear_correct, gear_predict, leapfrog, max_of
from femdem_cli.dem.neighbours import MIN_IMAGE_LOST, affine_reach, reach_used, rebuild

# status codes
OK = 0
PAIR_OVERFLOW = 1
NOT_FINITE = 2
OVERLAP_BLOWUP = 3
KINETIC_BLOWUP = 4
ENERGY_GROWTH = 5
MIN_IMAGE = 6
STOPPED = 7  # SIGINT or SIGTERM (interrupts.STOP): never a result, see raise_if_stopped
STATUS_TEXT = {
    OK: "ok",
    PAIR_OVERFLOW: "neighbour list capacity exceeded",
    NOT_FINITE: "non-finite forces or positions (unstable time step?)",
    OVERLAP_BLOWUP: "overlap blow-up (unstable time step or too fast loading)",
    KINETIC_BLOWUP: "kinetic energy blow-up (unstable time step or too fast loading)",
    ENERGY_GROWTH: "mechanical energy grows in a fixed cell (unstable time step)",
    MIN_IMAGE: "cell too sheared for the minimum image (2 r_max + skin >= half a cell height)",
    STOPPED: "stopped by a signal",
}


def raise_if_stopped(status) -> None:
    """Raise the signal's KeyboardInterrupt or Terminated when a kernel (or any REV of a
    batch: ``status`` a code or an array of them) stopped on ``interrupts.STOP``: the state is
    half-way through a call, so the caller must not record it as a result or a failure."""
    if np.any(np.asarray(status) == STOPPED):
        interrupts.raise_stopped()


@njit(cache=True)
def force_rebuild(ks, prm):
    """Rebuild the neighbour list now (at the start of every kernel call); returns a status."""
    np_ = rebuild(ks, prm.skin, prm.reach, prm.kn, prm.alpha)
    if np_ == MIN_IMAGE_LOST:
        return MIN_IMAGE
    if np_ < 0:
        return PAIR_OVERFLOW
    ks.npair[0] = np_
    ks.s_ref[:, :] = ks.s
    ks.hc_ref[:, :] = ks.hc
    return OK


# compiled without numba's reference counting (_nrt=False): reading a field of the ~40-array
# kernel state costs an atomic incref and decref, ~80 a step (0.7 us of 9.4, measured). Safe
# because nothing here allocates or receives an array: numba refuses to compile either in such a
# function (tried). tests/dem/test_memory.py counts allocations against frees around it.
@njit(cache=True, _nrt=False)
def step(ks, prm, L, measure, want_stiff, want_stress):
    """Advance one time step with cell velocity gradient L (2, 2); returns a status code.

    Forces are evaluated at the step's start (with ``measure`` the per-grain statistics too),
    then particles are integrated, wrapped, the cell is moved by ``dt*L@hc`` and the neighbour
    list is rebuilt when the skin is used up. ``want_stiff``: also the servo's stiffness sums;
    ``want_stress``: also the stress sums (``stress_of`` reads them; else they are NaN).
    Returns STOPPED, before moving anything, once a signal has set ``ks.stop`` (every time
    loop returns on a status that is not OK, so each stops within a step).
    """
    if ks.stop[0] != 0:
        return STOPPED
    s, v, w, hc, hinv = ks.s, ks.v, ks.w, ks.hc, ks.hinv
    dt = prm.dt
    gear = prm.integrator == GEAR3
    inverse(hc, hinv)
    if gear:
        gear_predict(s, v, w, ks.acc, ks.jerk, ks.wacc, ks.wjerk, hinv, dt)
    nbig = contact_forces(ks, L, prm.kn, prm.kt, prm.mu, dt, prm.overlap_max, want_stiff,
                          measure, want_stress)
    fl = ks.fl
    if want_stress or measure:
        # the sum over every pair of f (x) l: NaN or inf in any force or branch vector
        if not np.isfinite(fl[0, 0] + fl[1, 1] + fl[0, 1] + fl[1, 0]):
            return NOT_FINITE
    elif not np.isfinite(finite_sum(ks.F.reshape(2 * ks.F.shape[0]))):
        # without the stress sums: a force of a blow-up is infinite or NaN (positions, hence
        # branch vectors, only become NaN through such a force)
        return NOT_FINITE
    if nbig > 0:
        return OVERLAP_BLOWUP
    if gear:
        gear_correct(s, v, w, ks.acc, ks.jerk, ks.wacc, ks.wjerk, ks.F, ks.T, ks.inv_m,
                     ks.inv_I, hinv, dt)
        wrap(s)
    else:
        leapfrog(s, v, w, ks.F, ks.T, ks.inv_m, ks.inv_I, hinv, hc, ks.s_ref, dt, ks.disp2)
        dmax2 = max_of(ks.disp2)
    h00 = hc[0, 0] + dt * (L[0, 0] * hc[0, 0] + L[0, 1] * hc[1, 0])
    h01 = hc[0, 1] + dt * (L[0, 0] * hc[0, 1] + L[0, 1] * hc[1, 1])
    h10 = hc[1, 0] + dt * (L[1, 0] * hc[0, 0] + L[1, 1] * hc[1, 0])
    h11 = hc[1, 1] + dt * (L[1, 0] * hc[0, 1] + L[1, 1] * hc[1, 1])
    hc[0, 0] = h00
    hc[0, 1] = h01
    hc[1, 0] = h10
    hc[1, 1] = h11
    if gear:
        used = reach_used(s, ks.s_ref, hc, ks.hc_ref, prm.reach)
    else:
        used = 2.0 * np.sqrt(dmax2) + affine_reach(hc, ks.hc_ref, prm.reach)
    if used > prm.skin:
        return force_rebuild(ks, prm)
    return OK


@njit(cache=True, _nrt=False)  # read every step: no reference counts (see step)
def stress_of(ks, out):
    """Homogenised Cauchy stress of the last force evaluation, tension positive, into out (2, 2)."""
    fl = ks.fl
    a = area(ks.hc)
    for i in range(2):
        for j in range(2):
            out[i, j] = -fl[i, j] / a


@njit(cache=True)
def kinetic_estar(ks, prm):
    """Kinetic energies of the last measured step, in units of P d^2 per grain.

    Returns (E*, n_c, E_all): E* = sum(m v^2/2 + I w^2/2) / (n_c P d^2) over the n_c grains
    with a contact (infinite when no grain has one: a gas is no equilibrium), and E_all the
    same over all grains (what a blow-up check needs: rattlers and flying grains included).
    """
    v, w, m, inv_I, ncont = ks.v, ks.w, ks.m, ks.inv_I, ks.ncont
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
    scale = prm.pressure * prm.dmean ** 2
    e_all /= n * scale
    if nc == 0:
        return np.inf, 0, e_all
    return e / (nc * scale), nc, e_all
