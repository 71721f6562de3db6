"""The REV point operation that a Gauss point calls, single and batched.

``rev_point(state, h, material, point) -> (stress, new_state, stats)`` applies the
displacement-gradient increment h (2, 2; full, it carries rotation) to a copy of the state at the
strain rate of the inertial number IN, over n = max(1, ceil(max|h_ij| / (rate dt))) steps (the cell
ends exactly at (I + h) hc_start), then relaxes with the cell fixed until equilibrium level LE,
checked every ``check_every`` steps once ``min_iterations`` steps of the call have run (strain
steps included), or until ``max_iterations`` relaxation steps. The input state is never modified,
so the operation is a pure map and any backend gives the same numbers.

``rev_point_batch`` runs many REVs in one call with ``numba.prange`` over REVs.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit, prange
from numba.typed import List

from femdem_cli import interrupts
from femdem_cli.dem import engine, protocols
from femdem_cli.dem.equilibrium import N_CRIT, criteria_dict
from femdem_cli.dem.kernel_state import kernel_state
from femdem_cli.dem.prepare import inertial_rate
from femdem_cli.dem.state import DemParams, Packed, RevState, dem_params


@dataclasses.dataclass(frozen=True)
class PointParams:
    IN: float = 1.0e-4
    LE: int = 2
    min_iterations: int = 10_000
    max_iterations: int = 200_000
    check_every: int = 100
    # explicit calls (dem/resident.py): the stress returned is the mean over this fraction of
    # the call's last steps (0: the last step's)
    stress_window: float = 0.0
    # explicit calls: the stress without the dashpot forces the cell's imposed rate drives
    rate_free_stress: bool = False


def strain_steps(h: np.ndarray, rate: float, dt: float) -> int:
    return max(1, int(math.ceil(float(np.max(np.abs(h))) / (rate * dt))))


@dataclasses.dataclass
class PointStats:
    status: int
    steps_strain: int
    steps_relax: int
    equilibrium_reached: bool
    criteria: dict

    @property
    def steps(self) -> int:
        return self.steps_strain + self.steps_relax

    @property
    def ok(self) -> bool:
        return self.status == engine.OK

    @property
    def cause(self) -> str:
        return engine.STATUS_TEXT[self.status]


@njit(cache=True, nogil=True)
def _point(st, prm, h, n_strain, level, min_relax, max_relax, check_every, crit, sig):
    status, k1 = protocols.apply_h(st, prm, h, n_strain)
    if status != engine.OK:
        return status, k1, 0, False
    # a fixed cell: no servo, hence no target, gains or tolerance
    fixed = protocols.Hold(mask=np.zeros(4, dtype=np.int64), target=np.zeros((2, 2)), gain=0.0,
                           ki=0.0, max_rate=0.0, level=level, min_steps=min_relax,
                           max_steps=max_relax, check_every=check_every, stress_tol=0.0)
    status, k2, reached = protocols.relax(st, prm, fixed, crit, sig)
    if status == engine.OK and not reached:
        # relaxation ended on max_iterations: report the stress of its last state
        status = protocols.measure(st, prm, crit, sig)
    return status, k1, k2, reached


def rev_point(state: RevState, h: np.ndarray, material: DemParams,
              point: PointParams) -> tuple[np.ndarray, RevState, PointStats]:
    """Apply h to a copy of ``state`` and relax it; return (stress (2, 2), new state, stats)."""
    new = state.copy()
    pk = Packed(new, material)
    rate = inertial_rate(point.IN, new.mean_diameter(), material.density, material.pressure)
    n_strain = strain_steps(h, rate, pk.dt)
    crit = np.zeros(N_CRIT)
    sig = np.zeros((2, 2))
    min_relax = max(1, point.min_iterations - n_strain)
    status, k1, k2, reached = _point(pk.st, pk.prm, np.asarray(h, dtype=np.float64), n_strain,
                                     point.LE, min_relax, point.max_iterations,
                                     point.check_every, crit, sig)
    engine.raise_if_stopped(status)
    pk.sync()
    return sig, new, PointStats(int(status), int(k1), int(k2), bool(reached), criteria_dict(crit))


# ---- batched form -------------------------------------------------------------------------

@njit(cache=True, parallel=True, nogil=True)  # nogil: the signal watcher runs meanwhile
def _batch(s, v, w, acc, jerk, wacc, wjerk, r, hc, pi, pj, ft, npair, off, poff, goff,
           prms, h_all, n_strain, level, min_relax, max_relax, check_every, density, stop,
           crit_all, sig_all, status_all, k1_all, k2_all, reached_all):
    """prange over REVs b: grains off[b]:off[b+1], pair slots poff[b]:poff[b+1], Gear slots
    goff[b]:goff[b+1] (empty for leapfrog), scalar parameters prms[b] (a typed list)."""
    B = off.shape[0] - 1
    for b in prange(B):
        a0, a1 = off[b], off[b + 1]
        p0, p1 = poff[b], poff[b + 1]
        g0, g1 = goff[b], goff[b + 1]
        st = kernel_state(s[a0:a1], v[a0:a1], w[a0:a1], acc[g0:g1], jerk[g0:g1], wacc[g0:g1],
                          wjerk[g0:g1], r[a0:a1], hc[b], pi[p0:p1], pj[p0:p1], ft[p0:p1],
                          npair[b:b + 1], density, stop)
        status, k1, k2, reached = _point(st, prms[np.int64(b)], h_all[b], n_strain[b], level,
                                         min_relax[b], max_relax, check_every, crit_all[b],
                                         sig_all[b])
        status_all[b] = status
        k1_all[b] = k1
        k2_all[b] = k2
        reached_all[b] = reached


def rev_point_batch(states: list[RevState], hs: np.ndarray, material: DemParams,
                    point: PointParams) -> tuple[np.ndarray, list[RevState], list[PointStats]]:
    """rev_point over many REVs at once (numba threads). hs (B, 2, 2); stresses (B, 2, 2)."""
    B = len(states)
    gear = material.integrator == "gear3"
    ns = np.array([st.n for st in states])
    caps = np.array([len(st.pi) for st in states])
    off = np.concatenate([[0], np.cumsum(ns)]).astype(np.int64)
    poff = np.concatenate([[0], np.cumsum(caps)]).astype(np.int64)
    goff = off if gear else np.zeros(B + 1, np.int64)
    cat = lambda xs: np.ascontiguousarray(np.concatenate(xs))
    s = cat([st.s for st in states])
    v = cat([st.v for st in states])
    w = cat([st.w for st in states])
    r = cat([st.radius for st in states])
    pi = cat([st.pi for st in states])
    pj = cat([st.pj for st in states])
    ft = cat([st.ft for st in states])
    hc = np.ascontiguousarray(np.stack([st.hc for st in states]))
    npair = np.array([st.npair for st in states], dtype=np.int64)
    if gear:
        z2 = lambda st, k: getattr(st, k) if getattr(st, k) is not None else np.zeros((st.n, 2))
        z1 = lambda st, k: getattr(st, k) if getattr(st, k) is not None else np.zeros(st.n)
        acc = cat([z2(st, "acc") for st in states])
        jerk = cat([z2(st, "jerk") for st in states])
        wacc = cat([z1(st, "wacc") for st in states])
        wjerk = cat([z1(st, "wjerk") for st in states])
    else:
        acc = jerk = np.zeros((0, 2))
        wacc = wjerk = np.zeros(0)
    params = [dem_params(st, material) for st in states]
    prms = List(params)
    rates = np.array([inertial_rate(point.IN, st.mean_diameter(), material.density,
                                    material.pressure) for st in states])
    hs = np.ascontiguousarray(hs, dtype=np.float64)
    n_strain = np.array([strain_steps(hs[b], rates[b], params[b].dt) for b in range(B)],
                        dtype=np.int64)
    min_relax = np.maximum(1, point.min_iterations - n_strain).astype(np.int64)
    crit = np.zeros((B, N_CRIT))
    sig = np.zeros((B, 2, 2))
    status = np.zeros(B, np.int64)
    k1 = np.zeros(B, np.int64)
    k2 = np.zeros(B, np.int64)
    reached = np.zeros(B, np.bool_)
    _batch(s, v, w, acc, jerk, wacc, wjerk, r, hc, pi, pj, ft, npair, off, poff, goff, prms,
           hs, n_strain, point.LE, min_relax, point.max_iterations, point.check_every,
           material.density, interrupts.STOP, crit, sig, status, k1, k2, reached)
    engine.raise_if_stopped(status)
    new, stats = [], []
    for b, st in enumerate(states):
        a0, a1, p0, p1 = off[b], off[b + 1], poff[b], poff[b + 1]
        ns_ = RevState(radius=st.radius.copy(), s=s[a0:a1].copy(), v=v[a0:a1].copy(),
                       w=w[a0:a1].copy(), hc=hc[b].copy(), pi=pi[p0:p1].copy(),
                       pj=pj[p0:p1].copy(), ft=ft[p0:p1].copy(), npair=int(npair[b]))
        if gear:
            ns_.acc, ns_.jerk = acc[a0:a1].copy(), jerk[a0:a1].copy()
            ns_.wacc, ns_.wjerk = wacc[a0:a1].copy(), wjerk[a0:a1].copy()
        new.append(ns_)
        stats.append(PointStats(int(status[b]), int(k1[b]), int(k2[b]), bool(reached[b]),
                                criteria_dict(crit[b])))
    return sig, new, stats
