"""Time integrators over fluctuating velocities in the periodic cell.

* ``leapfrog`` (velocity Verlet in kick-drift form, the default): velocities live at half
  steps, forces at full steps; symplectic, so energy is conserved without damping.
* ``gear3``: the third-order Gear predictor-corrector used by the paper's code (4-value
  Nordsieck form for a second-order ODE, corrector coefficients 1/6, 5/6, 1, 1/3).

Positions are reduced coordinates: a physical displacement dx moves s by ``inv(hc) @ dx``.
The affine motion of the cell carries the particles with it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from femdem_cli.dem.cell import image_norm2

LEAPFROG = 0
GEAR3 = 1
INTEGRATORS = {"verlet": LEAPFROG, "gear3": GEAR3}

# Gear corrector coefficients for a second-order equation, 4 values (x, v, a, b).
G0 = 1.0 / 6.0
G1 = 5.0 / 6.0


@njit(cache=True)
def leapfrog(s, v, w, F, T, inv_m, inv_I, hinv, hc, s_ref, dt):
    """Kick velocities by dt*F/m, drift positions by dt*v, wrap them into [0, 1).

    Fused with the neighbour-list bookkeeping (one pass over the grains): returns the largest
    squared displacement since ``s_ref`` (n, 2), measured in the cell ``hc``.
    """
    dmax = 0.0
    for i in range(s.shape[0]):
        vx = v[i, 0] + dt * F[i, 0] * inv_m[i]
        vy = v[i, 1] + dt * F[i, 1] * inv_m[i]
        v[i, 0] = vx
        v[i, 1] = vy
        w[i] += dt * T[i] * inv_I[i]
        sx = s[i, 0] + dt * (hinv[0, 0] * vx + hinv[0, 1] * vy)
        sy = s[i, 1] + dt * (hinv[1, 0] * vx + hinv[1, 1] * vy)
        if sx < 0.0 or sx >= 1.0:
            sx -= np.floor(sx)
            if sx >= 1.0:  # floor of a tiny negative number rounds up to 1
                sx = 0.0
        if sy < 0.0 or sy >= 1.0:
            sy -= np.floor(sy)
            if sy >= 1.0:
                sy = 0.0
        s[i, 0] = sx
        s[i, 1] = sy
        d2 = image_norm2(sx - s_ref[i, 0], sy - s_ref[i, 1], hc)
        if d2 > dmax:
            dmax = d2
    return dmax


@njit(cache=True)
def gear_predict(s, v, w, acc, jerk, wacc, wjerk, hinv, dt):
    """Taylor predictor of positions, velocities, accelerations (before forces are computed)."""
    h2 = 0.5 * dt * dt
    h3 = dt * dt * dt / 6.0
    for i in range(s.shape[0]):
        dx = dt * v[i, 0] + h2 * acc[i, 0] + h3 * jerk[i, 0]
        dy = dt * v[i, 1] + h2 * acc[i, 1] + h3 * jerk[i, 1]
        s[i, 0] += hinv[0, 0] * dx + hinv[0, 1] * dy
        s[i, 1] += hinv[1, 0] * dx + hinv[1, 1] * dy
        for a in range(2):
            v[i, a] += dt * acc[i, a] + h2 * jerk[i, a]
            acc[i, a] += dt * jerk[i, a]
        w[i] += dt * wacc[i] + h2 * wjerk[i]
        wacc[i] += dt * wjerk[i]


@njit(cache=True)
def gear_correct(s, v, w, acc, jerk, wacc, wjerk, F, T, inv_m, inv_I, hinv, dt):
    """Correct the predicted values with the force error at the predicted state."""
    h2 = 0.5 * dt * dt
    for i in range(s.shape[0]):
        dax = F[i, 0] * inv_m[i] - acc[i, 0]
        day = F[i, 1] * inv_m[i] - acc[i, 1]
        dx = G0 * h2 * dax
        dy = G0 * h2 * day
        s[i, 0] += hinv[0, 0] * dx + hinv[0, 1] * dy
        s[i, 1] += hinv[1, 0] * dx + hinv[1, 1] * dy
        v[i, 0] += G1 * 0.5 * dt * dax
        v[i, 1] += G1 * 0.5 * dt * day
        acc[i, 0] += dax
        acc[i, 1] += day
        jerk[i, 0] += dax / dt
        jerk[i, 1] += day / dt
        dw = T[i] * inv_I[i] - wacc[i]
        w[i] += G1 * 0.5 * dt * dw
        wacc[i] += dw
        wjerk[i] += dw / dt
