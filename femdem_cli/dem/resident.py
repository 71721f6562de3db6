"""REVs kept resident as kernel states and strained in place (the explicit scheme's REV call).

The implicit scheme reruns every REV from its committed state (``rev.py``): each call copies
and packs the states, rebuilds every neighbour list and relaxes. The explicit scheme instead
advances each REV once along its own path, a few tens of DEM steps a call, so a call must
cost little more than its DEM steps. A :class:`ResidentBatch` therefore holds, for m REVs,

* their :class:`~femdem_cli.dem.state.RevState` (the arrays the kernels mutate in place),
* their kernel states (``kernel_state.KernelState``, views of those arrays plus the derived and
  scratch arrays) in one numba typed list, built once,
* their scalar parameters (``scalars.DemScalars``, a typed list) and the strain rates of
  ``dem.IN`` (m,),

and :meth:`ResidentBatch.advance` strains every REV b through its increment h_b (2, 2) in
max(1, ceil(ε_b / (rate_b dt_b))) steps, ε_b its major compressive principal strain (see
``_ceil_steps``), in one compiled call over ``prange``. Nothing is copied, packed or allocated
per REV.

Decision (the rate rule): the implicit scheme's calls (``rev.strain_steps``) bound every
component of h by the rate of dem.IN. Past the peak a dilating REV's lateral extension runs
1.5–2 times faster than its axial compression (measured: 1.6 on RS-A), so that rule strains the
REV at an axial inertial number 1.6–2 times below dem.IN and costs as much more than the pure
DEM test it is compared with (measured: 1.84 times the particle-steps of one DEM test per Gauss
point to 8 % on a 1 × 2 RS-A specimen). The explicit scheme uses the DEM test's own rule: the
major compressive strain rate is the rate of dem.IN, extension may run up to
``EXTENSION_ALLOWANCE`` times faster (the DEM test does not bound it at all).

Neighbour lists: a call does not rebuild them (``step`` rebuilds when the Verlet skin is used
up), except when ``rebuild`` is asked. The driver asks at fixed points of the run (its first
call and the first call after every output row), so a run restored from a checkpoint written at
a row rebuilds exactly where the uninterrupted run did: resume is bitwise.

Pair capacity: a call that overflows an REV's neighbour list cannot be rerun (the REV has
moved on), so it ends the run as unstable with that cause; the capacity (8 pairs a grain) is
about 3 times what the paper's dense REVs use (983 pairs for 400 grains).

Stress: the homogenised stress of the force evaluation of the call's last step (dashpots
included, as the pure DEM biaxial test samples it; with ``rate_free``, less the normal dashpot
forces the cell's imposed strain rate drives — ``protocols.strain_through``), in the REV's
own frame — or, with
``stress_window`` w > 0, the mean over the call's last ceil(w n) force evaluations (meant to
damp the stress noise the FE sees; measured, its lag makes the macro answer worse:
docs/explicit.md); with ``measure`` the last step also counts contacts, for the coordination
number.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit, prange
from numba.typed import List

from femdem_cli import interrupts
from femdem_cli.dem.engine import raise_if_stopped
from femdem_cli.dem.equilibrium import coordination_number
from femdem_cli.dem.kernel_state import kernel_state
from femdem_cli.dem.prepare import inertial_rate
from femdem_cli.dem.protocols import strain_through
from femdem_cli.dem.state import DemParams, RevState, dem_params


@njit(cache=True, parallel=True, nogil=True)  # nogil: the signal watcher runs meanwhile
def _advance(kss, prms, h_all, n_all, rebuild_all, measure, window, rate_free, sig_all,
             status_all, steps_all, contacts_all, grains_all):
    m = h_all.shape[0]
    for b in prange(m):
        if n_all[b] == 0:        # a point left out of this call (lazy): not touched
            continue
        mean_steps = max(1, int(np.ceil(window * n_all[b]))) if window > 0.0 else 1
        status, k, c, g = strain_through(kss[np.int64(b)], prms[np.int64(b)], h_all[b],
                                         n_all[b], rebuild_all[b], measure, mean_steps, rate_free,
                                         sig_all[b])
        status_all[b] = status
        steps_all[b] = k
        contacts_all[b] = c
        grains_all[b] = g


# extension may run this many times faster than the rate of dem.IN before it bounds the call
EXTENSION_ALLOWANCE = 2.0


@njit(cache=True)
def _ceil_steps(h_all, rate, dt):
    """DEM steps (m,) of the increments h_all (m, 2, 2): max(1, ceil(ε / (rate_b dt_b))) with
    ε the major compressive principal strain of sym(h) — the pure DEM biaxial test's rule, whose
    axial (major compressive) rate is the rate of dem.IN while its lateral rate is free — or
    the major extension over ``EXTENSION_ALLOWANCE`` when that is larger."""
    m = h_all.shape[0]
    out = np.empty(m, np.int64)
    for b in range(m):
        a = h_all[b, 0, 0]
        d = h_all[b, 1, 1]
        c = 0.5 * (h_all[b, 0, 1] + h_all[b, 1, 0])
        mean = 0.5 * (a + d)
        rad = np.sqrt(0.25 * (a - d) ** 2 + c * c)
        big = max(rad - mean, (mean + rad) / EXTENSION_ALLOWANCE, 0.0)
        out[b] = max(1, int(np.ceil(big / (rate[b] * dt[b]))))
    return out


class ResidentBatch:
    """m REVs strained in place; see the module docstring. ``states`` are adopted (not copied:
    the batch owns them from now on)."""

    def __init__(self, states: list[RevState], material: DemParams, IN: float,
                 stress_window: float = 0.0, rate_free: bool = False):
        if material.integrator == "gear3":
            raise ValueError("the resident REV batch runs the leapfrog (verlet) integrator only")
        self.states = states
        self.material = material
        self.stress_window = float(stress_window)
        self.rate_free = bool(rate_free)
        params = [dem_params(st, material) for st in states]
        self.prm = List(params)
        self.dt = np.array([p.dt for p in params])
        self.rate = np.array([inertial_rate(IN, st.mean_diameter(), material.density,
                                            material.pressure) for st in states])
        self.npair = [np.array([st.npair], np.int64) for st in states]
        empty2, empty1 = np.zeros((0, 2)), np.zeros(0)
        kss = List()
        # signals held while numba boxes kernel states (see state.Packed)
        with interrupts.deferred():
            for st, npair in zip(states, self.npair):
                kss.append(kernel_state(st.s, st.v, st.w, empty2, empty2.copy(), empty1,
                                        empty1.copy(), st.radius, st.hc, st.pi, st.pj, st.ft,
                                        npair, material.density, interrupts.STOP))
        self.kss = kss

    def steps_for(self, hs: np.ndarray) -> np.ndarray:
        """DEM steps (m,) the increments hs (m, 2, 2) will take."""
        return _ceil_steps(np.ascontiguousarray(hs, dtype=np.float64), self.rate, self.dt)

    def advance(self, hs: np.ndarray, rebuild=False, measure: bool = False,
                active: np.ndarray | None = None) -> dict:
        """Strain REV b by hs[b] (m, 2, 2) in place -> stress (m, 2, 2) in the REV frames,
        status, steps (m,) int64, and with ``measure`` cn (m,) (else NaN). ``rebuild``: bool,
        or (m,) bool per REV; ``active`` (m,) bool: the REVs this call strains (the others
        take no step and return a zero stress; None: all)."""
        m = len(self.states)
        hs = np.ascontiguousarray(hs, dtype=np.float64)
        n = _ceil_steps(hs, self.rate, self.dt)
        if active is not None:
            n[~np.asarray(active, dtype=bool)] = 0
        rebuild = np.ascontiguousarray(np.broadcast_to(np.asarray(rebuild, dtype=np.bool_), (m,)))
        sig = np.zeros((m, 2, 2))
        status = np.zeros(m, np.int64)
        steps = np.zeros(m, np.int64)
        contacts = np.zeros(m)
        grains = np.zeros(m)
        t0 = time.perf_counter()
        _advance(self.kss, self.prm, hs, n, rebuild, bool(measure), self.stress_window,
                 self.rate_free, sig, status, steps, contacts, grains)
        kernel = time.perf_counter() - t0
        raise_if_stopped(status)
        cn = coordination_number(contacts, grains) if measure else np.full(m, np.nan)
        if active is not None and measure:
            cn[n == 0] = np.nan
        # the kernel's wall time spread over the points, so that summing over points (and
        # shards) gives the time spent in compiled DEM code (the bench's overhead fraction)
        return {"stress": sig, "status": status, "steps": steps, "cn": np.atleast_1d(cn),
                "kernel_s": np.full(m, kernel / m)}

    def sync_pair_counts(self) -> list[RevState]:
        """The current states (not copies), their pair counts brought back from the kernels
        (the kernels keep them in their own arrays)."""
        for st, npair in zip(self.states, self.npair):
            st.npair = int(npair[0])
        return self.states
