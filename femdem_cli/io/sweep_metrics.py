"""The measures in sweep.h5's summary columns (SPEC §11): curve errors and the Pareto front.

Pure functions over arrays; the sweep runner and the plots share them.
"""

from __future__ import annotations

import numpy as np

N_COMMON = 401  # samples of the common strain range: finer than any stored curve's spacing


def curve_error(ea_ref, q_ref, ea, q, n: int = N_COMMON) -> tuple[float, float, float]:
    """(RMS, peak, end) of q - q_ref over the common axial-strain range.

    Both curves are interpolated linearly onto ``n`` equally spaced strains between the larger
    of their first and the smaller of their last strains, so unevenly sampled curves (adaptive
    FE steps, DEM samples) weigh each strain alike. ``peak`` is the largest absolute
    difference there; ``end`` is the upper end of that range. NaN for all three when the
    curves share no range (one of them has fewer than two points or they do not overlap).

    ea_ref, q_ref: (k,) reference curve; ea, q: (m,) compared curve; strains increasing.
    """
    ea_ref, q_ref = np.asarray(ea_ref, float), np.asarray(q_ref, float)
    ea, q = np.asarray(ea, float), np.asarray(q, float)
    ok_r, ok = np.isfinite(ea_ref) & np.isfinite(q_ref), np.isfinite(ea) & np.isfinite(q)
    ea_ref, q_ref, ea, q = ea_ref[ok_r], q_ref[ok_r], ea[ok], q[ok]
    if len(ea_ref) < 2 or len(ea) < 2:
        return np.nan, np.nan, np.nan
    lo, hi = max(ea_ref[0], ea[0]), min(ea_ref[-1], ea[-1])
    if not hi > lo:
        return np.nan, np.nan, np.nan
    x = np.linspace(lo, hi, n)
    d = np.interp(x, ea, q) - np.interp(x, ea_ref, q_ref)
    return float(np.sqrt(np.mean(d * d))), float(np.max(np.abs(d))), float(hi)


def pareto_front(cost, error, finished) -> np.ndarray:
    """(n,) bool: finished runs that no other finished run dominates, i.e. none has both cost
    <= and error <= with one of them strictly lower (SPEC §11). Runs with a NaN cost or error
    are never on the front and dominate nothing."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    ok = np.asarray(finished, bool) & np.isfinite(cost) & np.isfinite(error)
    front = ok.copy()
    for i in np.flatnonzero(ok):
        others = ok.copy()
        others[i] = False
        dominated = (others & (cost <= cost[i]) & (error <= error[i])
                     & ((cost < cost[i]) | (error < error[i])))
        front[i] = not dominated.any()
    return front
