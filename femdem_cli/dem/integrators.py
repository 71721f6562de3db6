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

from femdem_cli.dem.codegen import VECTOR_KERNEL

LEAPFROG = 0
GEAR3 = 1
INTEGRATORS = {"verlet": LEAPFROG, "gear3": GEAR3}

# Gear corrector coefficients for a second-order equation, 4 values (x, v, a, b).
G0 = 1.0 / 6.0
G1 = 5.0 / 6.0


@njit(cache=True, nogil=True)
def leapfrog(s, v, w, F, T, inv_m, inv_I, hinv, hc, s_ref, dt, disp2):
    """Kick velocities by dt*F/m, drift positions by dt*v, wrap them into [0, 1).

    Fused with what the next step needs: disp2 (n,), the squared displacement of each grain
    since ``s_ref`` (n, 2), measured in the cell ``hc``, for the neighbour-list check.
    Shapes: s, v, F, s_ref (n, 2); w, T, inv_m, inv_I (n,); hinv, hc (2, 2).
    """
    n = s.shape[0]
    # flat views: constant strides the vectoriser can see (a 2-D array's are run-time values)
    _leapfrog_flat(s.reshape(2 * n), v.reshape(2 * n), w, F.reshape(2 * n), T, inv_m, inv_I,
                   hinv[0, 0], hinv[0, 1], hinv[1, 0], hinv[1, 1],
                   hc[0, 0], hc[0, 1], hc[1, 0], hc[1, 1], s_ref.reshape(2 * n), dt, disp2)


# no FMA contraction here (the integrators never had it): trajectories stay bitwise those of the
# scalar loop this replaces
@njit(**dict(VECTOR_KERNEL, fastmath=False))
def _leapfrog_flat(s, v, w, F, T, inv_m, inv_I, h00, h01, h10, h11, c00, c01, c10, c11,
                   s_ref, dt, disp2):
    """:func:`leapfrog` over flat arrays (grain i at 2i, 2i + 1), branch-free so that it
    vectorises. Every array argument must be its own memory (noalias)."""
    for i in range(w.shape[0]):
        vx = v[2 * i] + dt * F[2 * i] * inv_m[i]
        vy = v[2 * i + 1] + dt * F[2 * i + 1] * inv_m[i]
        v[2 * i] = vx
        v[2 * i + 1] = vy
        wi = w[i] + dt * T[i] * inv_I[i]
        w[i] = wi
        sx = s[2 * i] + dt * (h00 * vx + h01 * vy)
        sy = s[2 * i + 1] + dt * (h10 * vx + h11 * vy)
        # x - floor(x) leaves [0, 1) untouched; the floor of a tiny negative number can round
        # the result up to 1
        sx -= np.floor(sx)
        sy -= np.floor(sy)
        sx = 0.0 if sx >= 1.0 else sx
        sy = 0.0 if sy >= 1.0 else sy
        s[2 * i] = sx
        s[2 * i + 1] = sy
        dx = sx - s_ref[2 * i]
        dy = sy - s_ref[2 * i + 1]
        dx -= np.rint(dx)
        dy -= np.rint(dy)
        ux = c00 * dx + c01 * dy
        uy = c10 * dx + c11 * dy
        disp2[i] = ux * ux + uy * uy


@njit(cache=True, nogil=True)
def max_of(x):
    """Largest entry of x (n,) >= 0 (0 when empty). Non-negative doubles order as their bit
    patterns do, so the max runs over an int64 view: integer compares (1-cycle latency)
    instead of a float max chain (4 cycles), exact, and a NaN (a large pattern) still comes out."""
    b = x.view(np.int64)
    m = 0
    at = -1
    for i in range(b.shape[0]):
        if b[i] > m:
            m = b[i]
            at = i
    return x[at] if at >= 0 else 0.0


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
