"""Stress servos of cell components.

``servo_rates`` (the preparation's hold, any subset of components): the controlled strain
increment per step is the stress error divided by the cell's current affine contact stiffness
(as YADE's PeriTriaxController does) plus its dashpot stiffness over dt: the dashpots answer a
strain rate at once, and a servo blind to them feeds back through them and chatters. The gain
is then dimensionless (at most the fraction of the error corrected per step), and the rate is
capped by the rate the inertial number allows. An integral term (gain ``ki`` per step,
anti-windup at the cap) removes the steady offset a proportional law leaves while the other
components are being strained.

``predictive_rate`` (the biaxial test's lateral servo, one component): a model-based law for a
plant with direct feedthrough. The stress of step k is S_k + C u_k: the dashpots answer that
step's strain increment u_k at once (C = dashpot sum / (A dt)), and S_k, the rest, is known after
the step as sigma_k - C u_k. The law predicts the next S = S_k + K u_k (affine spring response)
+ d (the recent disturbance S_k - S_{k-1} - K u_{k-1}, filtered: axial coupling, rearrangement)
+ the stress of the contacts that close at the coming force evaluation (``contact_onsets``:
positions are already known then), and picks u_{k+1} so that the predicted stress hits the
target. Without that onset term the error of a step is the jump of a grain striking another
(its dashpot force c v_n appears at once): up to 2% of sigma0 on the paper REVs after the peak.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# component index -> (row, col, spring stiffness slot, dashpot slot) of contact.stiffness_sums;
# yx has its own spring sum (its tangential term differs from xy's), the dashpot sum is shared
_COMP = ((0, 0, 0, 3), (1, 1, 1, 4), (0, 1, 2, 5), (1, 0, 6, 5))


@njit(cache=True)
def servo_rates(sig, stiff, area_, mask, target, gain, ki, max_rate, dt, integ, L):
    """Set L[a, b] for the servo-controlled components.

    Args:
      sig (2, 2): current stress. stiff (7,): contact-loop stiffness and dashpot sums
        (``contact.stiffness_sums``); area_: cell area.
      mask (4,) int: controlled components in the order xx, yy, xy, yx.
      target (2, 2): target stress. gain, ki: proportional and integral gains per step.
      max_rate: cap on |L_ab|. integ (4,): integral state (strain units), updated.
      L (2, 2): written for the masked components only.
    """
    for c in range(4):
        if mask[c] == 0:
            continue
        a, b, k, kc = _COMP[c]
        K = (stiff[k] + stiff[kc] / dt) / area_
        err = target[a, b] - sig[a, b]
        if K > 0.0:
            de = err / K
        else:
            de = max_rate * dt * (1.0 if err > 0.0 else -1.0)
        integ[c] += ki * de
        cap = max_rate * dt
        if integ[c] > cap:
            integ[c] = cap
        elif integ[c] < -cap:
            integ[c] = -cap
        rate = (gain * de + integ[c]) / dt
        if rate > max_rate:
            rate = max_rate
        elif rate < -max_rate:
            rate = -max_rate
        L[a, b] = rate


# predictive_rate's state (N_STATE,): the increment of the last step, the spring part of the
# evaluation before, the disturbance estimate, a started flag, the spring stiffness and the
# increment of the step before, the onset stress predicted for the last step
N_STATE = 7
# weight of the old disturbance estimate per step: 0.5 halves the step-to-step noise it feeds
# back; 0 (the last disturbance only) and 0.5 gave the same maxima on the paper REVs
DISTURBANCE_MEMORY = 0.5


@njit(cache=True, _nrt=False)  # every biaxial step: no reference counts (engine.step)
def contact_onsets(ks, L, a, b, hc_last, dt, relisted, kn, out):
    """Stress sigma_ab of the pairs that touch at the coming force evaluation but did not at
    the last one (normal force only, at L_ab = 0), into out[0], and their dashpot sum
    sum c (n_a l_b)^2 (the sigma_ab answer to L_ab, times A), into out[1].

    Leapfrog only: its drift has written the coming evaluation's positions and velocities
    (ks.s, ks.v) already. Whether a pair touched at the last evaluation: its overlap there
    (ks.pdl, 0 when not touching) while the pair list is the one it was made on; after a
    neighbour rebuild (``relisted``: the slots are new) it is recomputed from the state, as the
    drift moved each grain by dt inv(hc_last) v in reduced coordinates, hc_last being the cell
    of the last evaluation (a full pass, only on rebuild steps).
    """
    s, v, r, hc = ks.s, ks.v, ks.r, ks.hc
    pi, pj, cd, pdl = ks.pi, ks.pj, ks.cdamp, ks.pdl
    # the driven component's own rate is the unknown: its answer is out[1]
    l00 = 0.0 if a == 0 and b == 0 else L[0, 0]
    l01 = 0.0 if a == 0 and b == 1 else L[0, 1]
    l10 = 0.0 if a == 1 and b == 0 else L[1, 0]
    l11 = 0.0 if a == 1 and b == 1 else L[1, 1]
    det = hc_last[0, 0] * hc_last[1, 1] - hc_last[0, 1] * hc_last[1, 0]
    g00 = dt * hc_last[1, 1] / det  # dt inv(hc_last)
    g01 = -dt * hc_last[0, 1] / det
    g10 = -dt * hc_last[1, 0] / det
    g11 = dt * hc_last[0, 0] / det
    sab = 0.0
    cab = 0.0
    for k in range(ks.npair[0]):
        if not relisted and pdl[k] > 0.0:
            continue
        i = pi[k]
        j = pj[k]
        dsx = s[j, 0] - s[i, 0]
        dsy = s[j, 1] - s[i, 1]
        dsx -= np.rint(dsx)
        dsy -= np.rint(dsy)
        lx = hc[0, 0] * dsx + hc[0, 1] * dsy
        ly = hc[1, 0] * dsx + hc[1, 1] * dsy
        d2 = lx * lx + ly * ly
        R = r[i] + r[j]
        if d2 >= R * R:
            continue
        dvx = v[j, 0] - v[i, 0]
        dvy = v[j, 1] - v[i, 1]
        if relisted:
            px = dsx - (g00 * dvx + g01 * dvy)
            py = dsy - (g10 * dvx + g11 * dvy)
            px -= np.rint(px)
            py -= np.rint(py)
            qx = hc_last[0, 0] * px + hc_last[0, 1] * py
            qy = hc_last[1, 0] * px + hc_last[1, 1] * py
            if qx * qx + qy * qy < R * R:  # touched at the last evaluation already
                continue
        d = np.sqrt(d2)
        nx = lx / d
        ny = ly / d
        # the contact law's normal relative velocity (spins add none along n)
        vn = (dvx + l00 * lx + l01 * ly) * nx + (dvy + l10 * lx + l11 * ly) * ny
        fn = max(kn * (R - d) - cd[k] * vn, 0.0)
        na = nx if a == 0 else ny
        lb = lx if b == 0 else ly
        sab -= fn * na * lb
        cab += cd[k] * (na * lb) ** 2
    A = abs(hc[0, 0] * hc[1, 1] - hc[0, 1] * hc[1, 0])
    out[0] = sab / A
    out[1] = cab


@njit(cache=True)
def predictive_rate(sig, stiff, area_, comp, target, gain, max_rate, dt, onset, state, L):
    """Set L[a, b] of component ``comp`` (0..3: xx, yy, xy, yx) for the coming step.

    Args:
      sig (2, 2): stress of the last evaluation, which ran at the increment state[0].
      stiff (7,): that evaluation's stiffness sums (``contact.stiffness_sums``); area_: cell
        area. target (2, 2). gain: fraction of the predicted error removed (1: all of it).
      max_rate: cap on |L_ab|. onset (2,): ``contact_onsets`` for the coming evaluation.
      state (N_STATE,): zeros before the first call, updated.
    """
    a, b, k, kc = _COMP[comp]
    C = (stiff[kc] + onset[1]) / (area_ * dt)
    K = stiff[k] / area_
    u = state[0]
    S = sig[a, b] - stiff[kc] / (area_ * dt) * u
    if state[3] > 0.0:
        d = S - state[1] - state[4] * state[5] - state[6]
        state[2] = DISTURBANCE_MEMORY * state[2] + (1.0 - DISTURBANCE_MEMORY) * d
    state[1] = S
    state[3] = 1.0
    state[4] = K
    state[5] = u
    state[6] = onset[0]
    # the stress the coming step would show at the last increment
    err = target[a, b] - (S + K * u + state[2] + onset[0] + C * u)
    cap = max_rate * dt
    if C > 0.0:
        un = u + gain * err / C
    else:  # no contact: no stress to answer the rate
        un = cap if err > 0.0 else -cap
    un = min(max(un, -cap), cap)
    state[0] = un
    L[a, b] = un / dt
