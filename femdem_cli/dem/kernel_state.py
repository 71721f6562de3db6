"""The state the compiled kernels pass around: one named tuple, built in one place.

A :class:`KernelState` holds a REV's arrays (views of its :class:`~femdem_cli.dem.state.RevState`,
so kernels mutate the state in place), the arrays derived from them (masses, inverse masses and
inertias) and the scratch the contact loop and the neighbour list write. numba compiles a named
tuple to a struct, so ``ks.hc`` costs what ``st[13]`` did. :func:`kernel_state` builds it, both
from Python (``Packed``) and inside the batched prange loop, so the two paths cannot drift apart.

Shapes: n grains, cap pair slots, g = n with the Gear integrator and 0 with the leapfrog.
Every array is its own allocation (no two fields are views of one buffer): the vectorised
contact kernel marks its arguments ``noalias`` (see ``codegen.py``).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

FIELDS = (
    # grains
    "s",        # (n, 2) reduced positions in [0, 1)
    "v",        # (n, 2) fluctuating velocities
    "w",        # (n,) spins about the affine spin
    "acc",      # (g, 2) Gear: accelerations
    "jerk",     # (g, 2) Gear: third derivatives
    "wacc",     # (g,)
    "wjerk",    # (g,)
    "r",        # (n,) radii
    "m",        # (n,) masses
    "inv_m",    # (n,)
    "inv_I",    # (n,) inverse moments of inertia
    "F",        # (n, 2) contact forces of the last evaluation
    "T",        # (n,) contact torques
    "ncont",    # (n,) int64 contacts per grain (measuring steps)
    "fmin",     # (n,) smallest contact-force magnitude per grain (measuring steps)
    "s_ref",    # (n, 2) positions at the last neighbour rebuild
    "disp2",    # (n,) squared displacement since the last rebuild (leapfrog scratch)
    # cell
    "hc",       # (2, 2) cell, columns are the cell vectors
    "hc_ref",   # (2, 2) cell at the last rebuild
    "hinv",     # (2, 2) inverse cell (scratch)
    "fl",       # (2, 2) sum_c f_a l_b of the last evaluation (force on j, branch i -> j)
    "stiff",    # (7,) servo stiffness sums: k for xx, yy, xy; c for xx, yy, shear; k for yx
    "stats",    # (N_STATS,) see the ST_* indices
    # pairs (first npair[0] slots used, sorted by (pi, pj), pi < pj)
    "pi",       # (cap,) uint32
    "pj",       # (cap,) uint32
    "ft",       # (cap,) tangential force history
    "cdamp",    # (cap,) dashpot coefficient 2 alpha sqrt(k_n m_ij)
    "pri",      # (cap,) radius of pi (set at rebuild: contiguous, no gather)
    "prj",      # (cap,) radius of pj
    "npair",    # (1,) int64
    # per-pair results of the vectorised passes, read by the scatter pass
    "pfx",      # (cap,) force on j, x
    "pfy",      # (cap,) force on j, y
    "pti",      # (cap,) torque magnitude (r_i - delta/2) f_t: grain i gets -pti
    "ptj",      # (cap,) the same for j
    "plx",      # (cap,) branch vector i -> j, x
    "ply",      # (cap,) branch vector, y
    "pdl",      # (cap,) overlap delta of a touching pair, else 0
    "pinvd",    # (cap,) 1 / centre distance
    "pfn",      # (cap,) normal force (0 when not touching)
    # the process's interrupts.STOP (1,) int64, shared by every REV: non-zero stops each step
    "stop",
)
KernelState = namedtuple("KernelState", FIELDS)

# stats indices
ST_CONTACTS = 0   # contacts carrying force (measuring steps)
ST_SLIDING = 1    # of which sliding (measuring steps)
ST_OVERLAP = 2    # largest overlap / centre distance (measuring steps)
ST_ELASTIC = 3    # elastic energy of the normal and tangential springs (measuring steps)
N_STATS = 4
N_STIFF = 7  # see contact.stiffness_sums


@njit(cache=True)
def kernel_state(s, v, w, acc, jerk, wacc, wjerk, r, hc, pi, pj, ft, npair, density, stop):
    """Assemble the kernel state of one REV from its own arrays (used in place, not copied).

    s, v (n, 2), w, r (n,), hc (2, 2), pi, pj (cap,) uint32, ft (cap,), npair (1,) int64;
    acc, jerk (g, 2), wacc, wjerk (g,) with g = n for gear3, 0 for the leapfrog. Derives the
    masses (density pi r^2, unit thickness) and allocates the scratch. stop: interrupts.STOP.
    """
    n = s.shape[0]
    cap = pi.shape[0]
    m = density * np.pi * r ** 2
    inv_m = 1.0 / m
    inv_I = 1.0 / (0.5 * m * r ** 2)
    return KernelState(
        s, v, w, acc, jerk, wacc, wjerk, r, m, inv_m, inv_I,
        np.zeros((n, 2)), np.zeros(n), np.zeros(n, np.int64), np.zeros(n), s.copy(), np.zeros(n),
        hc, hc.copy(), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(N_STIFF), np.zeros(N_STATS),
        pi, pj, ft, np.zeros(cap), np.zeros(cap), np.zeros(cap), npair,
        np.zeros(cap), np.zeros(cap), np.zeros(cap), np.zeros(cap), np.zeros(cap),
        np.zeros(cap), np.zeros(cap), np.zeros(cap), np.zeros(cap), stop)
