"""Stability limits of the two integrators against the linear analysis of the schemes as
implemented (SPEC section 10: where methods fail).

A compressed square lattice of equal disks (mu = 0) has its fastest mode at the zone boundary:
neighbouring columns moving in opposition, w0 = 2 sqrt(k_n / m) and, with the pair dashpot
c = 2 alpha sqrt(k_n m / 2), damping ratio zeta = alpha sqrt(2) (1.34 at alpha = 0.95). The
step is dt = f_dt sqrt(m / k_n), so w0 dt = 2 f_dt. For the linear mode x'' = -w0^2 x -
2 zeta w0 x' the amplification matrix of one step is built below for

* leapfrog (kick-drift, the force uses the velocity of the previous half step), and
* gear3 (predict x, v, a, b; force at the predicted state; correct with 1/6, 5/6, 1, 1/3),

and its spectral radius gives the critical f_dt: leapfrog 1.0 undamped, 0.3313 damped;
gear3 0.7071 (1/sqrt 2) undamped, 0.0995 damped. So gear3 at the default f_dt 0.1 with
damping 0.95 is (just) unstable on this mode. Measured here: the engine follows the analysis
to within 3 % either side. The damped instability saturates instead of blowing up, so it
stays below the overlap / kinetic blow-up thresholds and is not reported as a failure
(leapfrog: amplitude x600 at f_dt 0.34, x3000 at 0.5; a blow-up is reported from about 0.7).
"""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.dem import engine
from femdem_cli.dem.state import Packed

from .conftest import lattice, params, step

A0 = 1e-6      # initial amplitude of the zone-boundary mode (overlaps are 1e-2)
AX = 0.99      # lattice spacing: overlap 0.01


def leapfrog_map(wdt, zeta):
    M = np.zeros((2, 2))
    for col in range(2):
        x, v = np.eye(2)[col]
        v2 = v + (-wdt * wdt * x - 2.0 * zeta * wdt * v)
        M[:, col] = [x + v2, v2]
    return M


def gear3_map(wdt, zeta):
    M = np.zeros((4, 4))
    for col in range(4):
        x, v, a, b = np.eye(4)[col]
        xp = x + v + a / 2.0 + b / 6.0
        vp = v + a + b / 2.0
        ap = a + b
        da = (-wdt * wdt * xp - 2.0 * zeta * wdt * vp) - ap
        M[:, col] = [xp + da / 12.0, vp + 5.0 / 12.0 * da, ap + da, b + da]
    return M


def critical_f_dt(integrator, alpha):
    """Smallest f_dt whose step map has spectral radius > 1 (bisection on w0 dt = 2 f_dt)."""
    zeta = alpha * np.sqrt(2.0)
    amap = leapfrog_map if integrator == "verlet" else gear3_map

    def unstable(f):
        return max(abs(np.linalg.eigvals(amap(2.0 * f, zeta)))) > 1.0 + 1e-12

    lo, hi = 1e-3, 2.0
    assert not unstable(lo) and unstable(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def mode_amplitude(f_dt, integrator, alpha, n_steps=3000):
    """Largest amplitude of the zone-boundary mode over n_steps, relative to A0; None if the
    engine reported a failure."""
    st = lattice(4, 4, AX, AX)
    col = np.arange(16) // 4           # lattice() orders grains column by column
    sign = (-1.0) ** col
    home = (col + 0.5) * AX
    st.s[:, 0] += A0 * sign / st.hc[0, 0]
    p = params(friction=0.0, damping=alpha, f_dt=f_dt, integrator=integrator)
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.st, pk.prm) == engine.OK
    L = np.zeros((2, 2))
    worst = 0.0
    for k in range(n_steps):
        if step(pk, L) != engine.OK:
            return None
        if k >= n_steps - 200 or alpha == 0.0:
            dx = st.s[:, 0] * st.hc[0, 0] - home
            dx -= np.rint(dx / st.hc[0, 0]) * st.hc[0, 0]
            worst = max(worst, abs(sign @ dx) / 16.0)
    return worst / A0


def test_linear_analysis_values():
    assert critical_f_dt("verlet", 0.0) == pytest.approx(1.0, rel=1e-6)      # w dt < 2
    assert critical_f_dt("verlet", 0.95) == pytest.approx(0.3313, abs=5e-4)
    assert critical_f_dt("gear3", 0.0) == pytest.approx(1.0 / np.sqrt(2.0), rel=1e-6)
    assert critical_f_dt("gear3", 0.95) == pytest.approx(0.0995, abs=5e-4)


@pytest.mark.parametrize("integrator", ["verlet", "gear3"])
@pytest.mark.parametrize("alpha", [0.0, 0.95])
def test_stability_limit_matches_linear_analysis(integrator, alpha):
    fc = critical_f_dt(integrator, alpha)
    below = mode_amplitude(0.97 * fc, integrator, alpha)
    above = mode_amplitude(1.03 * fc, integrator, alpha)
    if alpha > 0.0:
        # damped and stable: the mode has decayed (it is overdamped, zeta 1.34) over 3000 steps
        assert below is not None and below < 1e-2, below
    else:
        # undamped and stable: bounded; the leapfrog's x-amplitude peaks at
        # 1 / sqrt(1 - (w dt / 2)^2) = 4.1 at 0.97 of the limit, gear3 slightly dissipates
        assert below is not None and below < 10.0, below
    # 3 % beyond the limit the mode grows (or the engine reports a blow-up). Measured x600
    # (leapfrog damped), x2860 (gear3 undamped), reported (leapfrog undamped), and x36 for
    # gear3 damped, whose growth saturates early; stable damped cases decay to 1e-10
    assert above is None or above > 20.0, above
