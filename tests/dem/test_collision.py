"""Two-disk normal collision against the analytic restitution of the linear spring-dashpot.

With the no-tension condition the contact ends when the total normal force vanishes, and
(Schwager & Poeschel 2007) e depends on the damping ratio alone: e(0.95) = 0.1448,
e(0.3) = 0.4510, e(0) = 1. The engine's dashpot is c = 2 alpha sqrt(k_n m_ij) with m_ij the
reduced mass, so zeta = alpha whatever the two masses.

Discretisation: the dashpot is evaluated with the half-step-old velocity and the first touch
falls anywhere inside a step, so the error is first order in dt. It also depends on where in a
step the touch falls, so every check takes the worst of 8 entry phases. Measured (leapfrog,
zeta 0.95): worst relative error 4.5e-2, 1.9e-2, 9.4e-3 at f_dt = 0.02, 0.01, 0.005, i.e.
about 1.9 f_dt; gear3 6.7e-3 at 0.005. The bound used is 3 f_dt (50% margin over the worst
measured constant).
"""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import collide, e_analytic, params

PHASES = np.linspace(0.0, 1.0, 8, endpoint=False)


def worst_error(zeta, f_dt, integrator="verlet", **kw):
    p = params(damping=zeta, f_dt=f_dt, integrator=integrator, friction=0.5)
    ea = e_analytic(zeta)
    return max(abs(collide(p, ph, **kw)[0] - ea) for ph in PHASES) / ea


def test_analytic_values():
    # the closed form itself, against the values quoted by the brief / the literature
    assert e_analytic(0.95) == pytest.approx(0.1448, abs=1e-4)
    assert e_analytic(0.0) == 1.0
    # continuity across zeta = 1/sqrt(2), where the two branches meet (e = exp(-pi/2))
    z = 1.0 / np.sqrt(2.0)
    assert e_analytic(z - 1e-9) == pytest.approx(e_analytic(z + 1e-9), rel=1e-6)
    assert e_analytic(z + 1e-9) == pytest.approx(np.exp(-np.pi / 2.0), rel=1e-6)


@pytest.mark.parametrize("integrator", ["verlet", "gear3"])
@pytest.mark.parametrize("zeta", [0.95, 0.3])
def test_restitution_matches_analytic(integrator, zeta):
    f_dt = 0.005
    err = worst_error(zeta, f_dt, integrator)
    assert err <= 3.0 * f_dt, (integrator, zeta, err)


def test_restitution_converges_first_order():
    # halving dt must shrink the worst error: first order gives 0.5; 0.7 leaves room for the
    # phase sampling, and a dt-independent (modelling) error would give ~1
    e1 = worst_error(0.95, 0.01)
    e2 = worst_error(0.95, 0.005)
    assert e2 < 0.7 * e1, (e1, e2)


def test_restitution_uses_reduced_mass():
    # unequal disks (mass ratio 2.8): e is the same function of zeta only if the dashpot uses
    # m_ij = m_i m_j / (m_i + m_j); the mass of the lighter disk instead would make the
    # effective zeta 1.11 (overdamped, e = 0.118, 18% off), of the heavier one zeta 1.85
    p = params(damping=0.95, f_dt=0.005)
    ea = e_analytic(0.95)
    for ph in PHASES[::2]:
        e, _, _ = collide(p, ph, r1=0.3, r2=0.5)
        assert abs(e - ea) / ea <= 3.0 * 0.005


@pytest.mark.parametrize("integrator", ["verlet", "gear3"])
def test_undamped_collision_is_elastic(integrator):
    # zeta = 0: e = 1; measured worst |e - 1| = 5e-6 (verlet) and 6e-6 (gear3) at f_dt 0.005
    p = params(damping=0.0, f_dt=0.005, integrator=integrator)
    for ph in PHASES:
        e, _, _ = collide(p, ph)
        assert abs(e - 1.0) < 1e-4


def test_head_on_collision_is_purely_normal():
    # with friction on, a head-on impact has no tangential slip: no spin, no transverse
    # velocity, and the momentum (zero here, unequal masses) is kept to round-off
    p = params(damping=0.95, f_dt=0.01, friction=0.5)
    e, st, p0 = collide(p, 0.3, r1=0.3, r2=0.5)
    m = np.pi * st.radius ** 2
    assert np.all(st.w == 0.0)
    assert np.all(st.v[:, 1] == 0.0)
    assert np.allclose(m @ st.v, p0, rtol=0, atol=1e-15)
    assert 0.0 < e < 1.0
