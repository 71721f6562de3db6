"""Stress servo on any subset of cell components.

The controlled strain increment per step is the stress error divided by the cell's current
affine contact stiffness (as YADE's PeriTriaxController does) plus its dashpot stiffness over
dt: the dashpots answer a strain rate at once, and a servo blind to them feeds back through
them and chatters. The gain is then dimensionless (at most the fraction of the error corrected
per step), and the rate is capped by the rate the inertial number allows. An integral term
(gain ``ki`` per step, anti-windup at the cap) removes the steady offset a proportional law
leaves while the other components are being strained.
"""

from __future__ import annotations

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
