"""Conservation laws of the time loop in a fixed periodic cell.

* Linear momentum: contact forces are applied pairwise, equal and opposite, so the total
  sum m v changes only by round-off, with friction and damping on.
* Energy: with no damping and no friction, kinetic + elastic energy (1/2 k_n delta^2 per
  contact) is conserved by the symplectic leapfrog up to a bounded O(dt^2) error over many
  collisions; gear3 (not symplectic) conserves it roughly; damping dissipates it.

The kinetic energy of the leapfrog is taken at full steps, v_n = (v_{n-1/2} + v_{n+1/2}) / 2,
with the elastic energy at the positions x_n the forces of that step were evaluated at; gear3
carries positions and velocities at the same time.
"""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.dem import engine
from femdem_cli.dem.kernel_state import ST_SLIDING
from femdem_cli.dem.state import Packed, time_step

from .conftest import KN, elastic_energy, gas, params, step


def total_momentum(st):
    m = np.pi * st.radius ** 2
    return m @ st.v


def test_momentum_conserved_dense_friction_damping(dense):
    st, mat = dense
    rng = np.random.default_rng(3)
    # a strong random stir plus a uniform drift: collisions everywhere, sliding contacts
    st.v[:] = 0.05 * rng.normal(size=st.v.shape) + np.array([0.02, -0.01])
    st.w[:] = 0.5 * rng.normal(size=st.n)
    p0 = total_momentum(st)
    scale = float(np.sum(np.pi * st.radius ** 2 * np.linalg.norm(st.v, axis=1)))
    p = mat.with_(friction=0.5, damping=0.95)
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.st, pk.prm) == engine.OK
    L = np.zeros((2, 2))
    worst = 0.0
    slid = 0
    for k in range(3000):
        assert step(pk, L, k % 100 == 0) == engine.OK
        if k % 100 == 0:
            slid += int(pk.ks.stats[ST_SLIDING])
        worst = max(worst, float(np.abs(total_momentum(st) - p0).max()))
    assert slid > 0  # friction really was exercised
    # round-off: each step adds ~1e-16 relative of the sum of |F| dt; after 3000 steps the
    # accumulated error is below 1e-13 of the momentum scale (measured ~1e-16)
    print(f"momentum drift {worst:.2e} of scale {scale:.2e}")
    assert worst <= 1e-12 * scale, (worst, scale)
    # the forces were large: the damped packing lost most of the stirring velocity, so the
    # momentum stayed put while the velocities changed completely
    assert np.abs(st.v - np.array([0.02, -0.01])).std() < 0.5 * 0.05


def _prepared(st, p):
    """(packed state, masses, moments of inertia) of a state ready to step."""
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.st, pk.prm) == engine.OK
    m = p.density * np.pi * st.radius ** 2
    return pk, m, 0.5 * m * st.radius ** 2


def synced_energy_leapfrog(st, p, n_steps):
    """Kinetic + elastic energy at full steps of a leapfrog run of n_steps."""
    pk, m, inertia = _prepared(st, p)
    L = np.zeros((2, 2))
    e = np.empty(n_steps)
    contacts = 0
    for k in range(n_steps):
        el = elastic_energy(st, p.kn)      # at x_n, where this step's forces are evaluated
        contacts += el > 0.0
        v_old, w_old = st.v.copy(), st.w.copy()
        assert step(pk, L) == engine.OK
        vn = 0.5 * (v_old + st.v)
        wn = 0.5 * (w_old + st.w)
        e[k] = 0.5 * np.sum(m * np.sum(vn * vn, axis=1)) + 0.5 * np.sum(inertia * wn * wn) + el
    return e, contacts


def energy_gear(st, p, n_steps):
    pk, m, inertia = _prepared(st, p)
    L = np.zeros((2, 2))
    e = np.empty(n_steps)
    for k in range(n_steps):
        assert step(pk, L) == engine.OK
        e[k] = (0.5 * np.sum(m * np.sum(st.v * st.v, axis=1)) + 0.5 * np.sum(inertia * st.w ** 2)
                + elastic_energy(st, p.kn))
    return e


DURATION = 15.0  # ~600 collisions of the 40-disk gas: about 40 steps each at f_dt 0.1


def max_energy_error(f_dt, integrator="verlet"):
    st = gas()
    p = params(friction=0.0, damping=0.0, f_dt=f_dt, integrator=integrator)
    n = int(DURATION / time_step(st.radius, p))
    if integrator == "verlet":
        e, contacts = synced_energy_leapfrog(st, p, n)
        assert contacts > 0.5 * n  # collisions were going on most of the time
    else:
        e = energy_gear(st, p, n)
    err = float(np.max(np.abs(e - e[0])) / e[0])
    print(f"energy error {integrator} f_dt {f_dt}: {err:.2e}")
    return err


def test_energy_conserved_leapfrog_second_order():
    # measured: 7.6e-4 at f_dt 0.1, 1.4e-4 at 0.05 (ratio 5.4: second order, bounded). The bound
    # 0.2 f_dt^2 (2e-3 at 0.1) leaves a factor 2.6; the ratio test separates O(dt^2) (4) from
    # a first-order (2) or secular (growing with the step count) error
    e1 = max_energy_error(0.1)
    e2 = max_energy_error(0.05)
    assert e1 <= 0.2 * 0.1 ** 2, e1
    assert e2 <= 0.2 * 0.05 ** 2, e2
    assert e1 / e2 > 3.0, (e1, e2)


def test_energy_roughly_conserved_gear3():
    # gear3 is not symplectic; measured 1.1e-3 at f_dt 0.1 over ~600 collisions
    assert max_energy_error(0.1, "gear3") <= 0.2 * 0.1 ** 2


def test_energy_dissipated_with_damping():
    st = gas()
    p = params(friction=0.0, damping=0.3, f_dt=0.1)
    n = int(0.5 * DURATION / time_step(st.radius, p))
    e, _ = synced_energy_leapfrog(st, p, n)
    # e = 0.45 per collision (80% of the normal relative energy lost): after ~300 collisions
    # little is left (measured 4%); and the energy never rises above its start
    assert e[-1] < 0.2 * e[0]
    assert e.max() <= e[0] * (1.0 + 1e-12)


def test_spin_untouched_without_friction():
    # mu = 0: no tangential force, so spins stay exactly as given through collisions
    st = gas()
    st.w[:] = np.linspace(-1.0, 1.0, st.n)
    w0 = st.w.copy()
    p = params(friction=0.0, damping=0.0, f_dt=0.1)
    synced_energy_leapfrog(st, p, 2000)
    assert np.array_equal(st.w, w0)


def test_kn_sets_the_elastic_energy():
    # sanity of the energy helper itself: two disks overlapping by delta store k delta^2 / 2
    from femdem_cli.dem.state import RevState

    st = RevState.new(np.array([0.5, 0.5]), np.array([[0.4, 0.5], [0.49, 0.5]]),
                      np.diag([10.0, 10.0]))
    assert elastic_energy(st, KN) == pytest.approx(0.5 * KN * 0.1 ** 2, rel=1e-12)
