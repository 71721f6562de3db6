"""The REV point operation rev_point(state, h, material, point) and its batched form: a pure
map (input untouched, repeatable, the same batched or not), the cell ends at (I + h) hc_start,
and an unstable time step is reported, never returned as a result.

Stability of the leapfrog with the explicit dashpot (velocity half a step old): a single
contact of frequency w = sqrt(k / m_ij) and damping ratio zeta is stable for
w dt < 2 (sqrt(1 + zeta^2) - zeta) = 0.859 at zeta = 0.95 (2 at zeta = 0), i.e. f_dt < 0.61 for
two of the smallest disks; a dense packing's highest mode is faster. Measured on the smoke REVs
(h = diag(1e-4, -2e-4), IN 1e-4): f_dt <= 0.3 agrees with f_dt = 0.1; 0.5 - 0.7 never settles
(E* ~ 1e-4 - 1e-2, 'not reached'); 0.75 - 0.8 blow up on some REVs; >= 0.9 every REV blows
up (overlap) within ~30 steps. gear3 (its own linear limit: w dt < 0.277 at zeta = 0.95,
f_dt < 0.196 for a smallest pair) never settles from f_dt 0.2 and blows up from 0.35.
"""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.dem import engine
from femdem_cli.dem.rev import PointParams, rev_point, rev_point_batch

from .conftest import FAILED

H = np.array([[1.0e-4, 3.0e-5], [-2.0e-5, -2.0e-4]])   # full gradient: carries a rotation
QUICK = PointParams(IN=1e-3, LE=2, min_iterations=500, max_iterations=5000, check_every=100)


def arrays(st):
    return {k: np.array(v, copy=True) for k, v in st.to_arrays().items()}


def same(a, b):
    """Bitwise equality of two to_arrays() dicts."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_rev_point_pure_and_cell_exact(smoke_revs):
    name, st, mat, _ = smoke_revs[0]
    before = arrays(st)
    hc0 = st.hc.copy()
    sig, new, stats = rev_point(st, H, mat, QUICK)
    assert stats.ok and stats.steps_strain >= 1
    assert same(arrays(st), before)                  # the input state is untouched
    assert new is not st and not np.shares_memory(new.s, st.s)
    # the cell ends exactly at (I + h) hc_start: to the round-off of one 2x2 product
    expected = hc0 + H @ hc0
    assert np.abs(new.hc - expected).max() <= 4 * np.finfo(float).eps * np.abs(hc0).max()
    assert np.allclose(new.hc, (np.eye(2) + H) @ hc0, rtol=0, atol=1e-14 * np.abs(hc0).max())
    # a second call with the same inputs is bitwise the same
    sig2, new2, stats2 = rev_point(st, H, mat, QUICK)
    assert np.array_equal(sig, sig2) and same(arrays(new), arrays(new2)) and stats == stats2
    # the strain steps follow n = ceil(max|h| / (rate dt)) with rate = IN / (d sqrt(rho / P))
    from femdem_cli.dem.state import time_step

    rate = QUICK.IN / (st.mean_diameter() * np.sqrt(mat.density / mat.pressure))
    n = int(np.ceil(np.abs(H).max() / (rate * time_step(st.radius, mat))))
    assert stats.steps_strain == n


@pytest.mark.parametrize("eps", [1e-4, 1e-3])
def test_rev_point_compression_follows_the_contact_stiffness(smoke_revs, eps):
    """An isotropic compression h = -eps I raises the mean pressure by the REV's bulk stiffness.
    The statically condensed contact operator (dem/stiffness.py) is the exact tangent of the
    contact network: measured on the six smoke REVs the secant rise matches it to 0.1 % at
    eps 1e-4 and to 0.1-1.6 % at 1e-3 (new contacts form); 3 % bounds that. The affine
    (Voigt) operator ignores the grains' relaxation and is an upper bound (measured 7-11 %
    stiffer)."""
    from femdem_cli.dem.stiffness import contact_operator

    name, st, mat, attrs = smoke_revs[1]
    p0 = -0.5 * np.trace(attrs["stress"])
    sig, _, stats = rev_point(st, -eps * np.eye(2), mat, QUICK)
    assert stats.ok
    dp = -0.5 * np.trace(sig) - p0

    def bulk(c):  # dp / eps of dp = -tr(C : h) / 2 with h = -eps I
        return 0.5 * (c[0, 0] + c[0, 3] + c[3, 0] + c[3, 3])

    secant = dp / eps
    assert secant == pytest.approx(bulk(contact_operator(st, mat, condensed=True)), rel=0.03)
    assert secant < bulk(contact_operator(st, mat, condensed=False))


def test_rev_point_objective_under_rigid_rotation(smoke_revs):
    # five rotations of 0.02 (h = R - I: the final cell is exactly hc rotated; the straight
    # path stretches by theta^2 / 8 = 5e-5 on the way) against the same five relaxations with
    # h = 0. Measured (mu = 0.5): 1.9e-4 P, the equilibrium noise of LE-relaxed states (with
    # radii as lever arms it was 2-5e-3 P); the rotation itself moves the stress by 3.2e-2 P
    # here, so 1.5e-3 P separates objective from not
    name, st, mat, _ = smoke_revs[4]
    theta, calls = 0.02, 5
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    a = b = st
    for _ in range(calls):
        sig_a, a, sa = rev_point(a, R - np.eye(2), mat, QUICK)
        sig_b, b, sb = rev_point(b, np.zeros((2, 2)), mat, QUICK)
        assert sa.ok and sb.ok
    Rt = np.linalg.matrix_power(R, calls)
    assert np.abs(a.hc - Rt @ st.hc).max() <= 1e-14 * np.abs(st.hc).max()
    assert np.abs(sig_a - sig_b).max() > 1e-2          # the rotation did rotate the stress
    assert np.abs(sig_a - Rt @ sig_b @ Rt.T).max() <= 1.5e-3


@pytest.mark.parametrize("integrator", ["verlet", "gear3"])
def test_batch_bitwise_equal_to_single(smoke_revs, integrator):
    revs = smoke_revs[:3]
    hs = np.stack([H, -0.5 * H, np.array([[0.0, 1e-4], [1e-4, 0.0]])])
    mat = revs[0][2].with_(integrator=integrator, f_dt=0.05)
    sigs, news, stats = rev_point_batch([r[1] for r in revs], hs, mat, QUICK)
    for b, (name, st, _, _) in enumerate(revs):
        sig, new, st1 = rev_point(st, hs[b], mat, QUICK)
        assert np.array_equal(sigs[b], sig), name
        assert same(arrays(news[b]), arrays(new)), name
        assert stats[b] == st1, name


@pytest.mark.parametrize("integrator,f_dt", [("verlet", 1.0), ("verlet", 1.5), ("verlet", 2.0),
                                             ("gear3", 0.5), ("gear3", 1.5)])
def test_unstable_time_step_is_reported(smoke_revs, integrator, f_dt):
    states = [r[1] for r in smoke_revs]
    mat = smoke_revs[0][2].with_(integrator=integrator, f_dt=f_dt)
    for name, st, _, _ in smoke_revs:
        sig, new, stats = rev_point(st, H, mat, QUICK)
        assert stats.status in FAILED, (name, stats)
        assert not stats.ok and not stats.equilibrium_reached
        assert stats.cause == engine.STATUS_TEXT[stats.status]
    _, _, bstats = rev_point_batch(states, np.stack([H] * len(states)), mat, QUICK)
    assert all(s.status in FAILED for s in bstats)


REF = PointParams(IN=1e-4, LE=2, min_iterations=2000, max_iterations=20000, check_every=100)


def reference(smoke_revs):
    mat = smoke_revs[0][2]
    out = []
    for name, st, _, _ in smoke_revs:
        sig, _, stats = rev_point(st, H, mat.with_(f_dt=0.1), REF)
        assert stats.ok and stats.equilibrium_reached
        out.append(sig)
    return out


def test_stable_time_steps_agree(smoke_revs):
    # f_dt 0.05 and 0.2 against 0.1: measured differences <= 7e-4 P (the relaxed state is
    # only defined up to E* <= 1e-8); 5e-3 P flags a dt-dependent answer
    ref = reference(smoke_revs)
    mat = smoke_revs[0][2]
    for f_dt in (0.05, 0.2):
        for (name, st, _, _), r in zip(smoke_revs, ref):
            sig, _, stats = rev_point(st, H, mat.with_(f_dt=f_dt), REF)
            assert stats.ok and stats.equilibrium_reached, (name, f_dt)
            assert np.abs(sig - r).max() <= 5e-3, (name, f_dt, sig, r)


def test_moving_grains_without_contacts_are_not_an_equilibrium(smoke_revs):
    # the dense REV dilated by 5 % (every contact opens, gaps ~0.05 d) with random velocities
    # ~1e-3 sqrt(P / rho): E* over all grains ~ 4e-7 >> 1e-8, the grains are far from rest and
    # collide again after ~3e4 steps. The point operation must not call it an equilibrium
    # (a failure status or 'not reached' both do)
    name, st, mat, _ = smoke_revs[0]
    gas = st.copy()
    gas.hc = 1.05 * st.hc
    rng = np.random.default_rng(2)
    gas.v[:] = 1e-3 * rng.normal(size=gas.v.shape)
    gas.v -= gas.v.mean(axis=0)
    sig, new, stats = rev_point(gas, np.zeros((2, 2)), mat, REF)
    assert not (stats.ok and stats.equilibrium_reached), (stats, sig)
