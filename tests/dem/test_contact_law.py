"""The contact law: incremental tangential spring, Coulomb cap, torques, history.

The engine caps |f_t| at mu k_n delta (the elastic normal force: the dashpot neither opens nor
closes the friction cone; a documented choice, see contact.py) and counts a contact as sliding
when |f_t| >= (1 - 1e-9) mu k_n delta.
"""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.dem import engine
from femdem_cli.dem.kernel_state import ST_CONTACTS, ST_SLIDING
from femdem_cli.dem.state import Packed, RevState

from .conftest import KN, contact_loop, pair_geometry, params, step


class Pair:
    """Two disks along x in a 10 x 10 cell, i at the left, overlap delta, one pair;
    contact_loop called directly (no motion), so every increment is exact arithmetic."""

    def __init__(self, delta=0.01, r=(0.5, 0.5), mu=0.5, kt=KN, dt=1e-3, damping=0.0):
        self.r = np.array(r, dtype=float)
        d = self.r.sum() - delta
        self.hc = np.diag([10.0, 10.0])
        s = np.array([[0.4, 0.5], [0.4 + d / 10.0, 0.5]])
        self.state = RevState.new(self.r, s, self.hc)
        self.pk = Packed(self.state, params(kt=kt, friction=mu, damping=damping))
        assert engine.force_rebuild(self.pk.ks, self.pk.prm) == engine.OK
        assert self.pk.npair[0] == 1
        ks = self.pk.ks
        self.s, self.v, self.w, self.ft, self.cdamp = ks.s, ks.v, ks.w, ks.ft, ks.cdamp
        self.F, self.T, self.fl, self.stiff, self.stats = ks.F, ks.T, ks.fl, ks.stiff, ks.stats
        self.ncont, self.fmin = ks.ncont, ks.fmin
        self.pi, self.pj = ks.pi[:1], ks.pj[:1]
        self.mu, self.kt, self.dt = mu, kt, dt
        self.delta = float(pair_geometry(s, self.hc, self.r, self.pi, self.pj)[2][0])

    def call(self, L=None):
        L = np.zeros((2, 2)) if L is None else L
        contact_loop(self.pk.ks, L=L, kn=KN, kt=self.kt, mu=self.mu, dt=self.dt, measure=True)
        return self.ft[0]


def test_tangential_spring_then_coulomb_cap():
    c = Pair(delta=0.01)
    vt = 0.5
    c.v[1] = [0.0, vt]                     # j slides along t = (-n_y, n_x) = (0, 1)
    inc = KN * vt * c.dt                   # 0.5 per call
    cap = c.mu * KN * c.delta              # 5.0: reached after 10 calls
    history = [c.call() for _ in range(15)]
    for k, ft in enumerate(history, start=1):
        expected = -min(k * inc, cap)      # opposes the slip, then saturates
        assert ft == pytest.approx(expected, rel=1e-12)
        assert abs(ft) <= cap * (1.0 + 1e-15)
    # the last call is sliding, counted by the measuring loop; an earlier one was not
    assert c.stats[1] == 1 and c.stats[0] == 1
    c2 = Pair(delta=0.01)
    c2.v[1] = [0.0, vt]
    for _ in range(5):
        c2.call()
    assert c2.stats[1] == 0                # half-way up the spring: sticking


def test_forces_and_torques_of_a_sheared_contact():
    c = Pair(delta=0.01, r=(0.3, 0.5))
    c.v[1] = [0.0, 0.2]
    ft = c.call()
    fn = KN * c.delta
    # force on j: f_n n + f_t t with n = (1, 0), t = (0, 1); equal and opposite on i
    assert c.F[1] == pytest.approx([fn, ft], rel=1e-12)
    assert c.F[0] == pytest.approx([-fn, -ft], rel=1e-12)
    # torque about each centre: -a f_t on both, a = r - delta/2 the lever arm to the contact
    # point (at -a_j n from j, +a_i n from i), so a spin-free pair is spun in the same sense
    a = c.r - 0.5 * c.delta
    assert c.T == pytest.approx([-a[0] * ft, -a[1] * ft], rel=1e-12)
    # Love-Weber sum f (x) l with l = (d, 0)
    d = c.r.sum() - c.delta
    assert c.fl == pytest.approx(np.array([[fn * d, 0.0], [ft * d, 0.0]]), rel=1e-12, abs=1e-12)


def test_rolling_without_slip_adds_no_tangential_force():
    # opposite spins with a_i w_i = -a_j w_j (lever arms a = r - delta/2 to the contact
    # point): the surfaces roll on each other, no slip
    c = Pair(delta=0.01, r=(0.3, 0.5))
    a = c.r - 0.5 * c.delta
    c.w[:] = [1.0 / a[0], -1.0 / a[1]]
    for _ in range(5):
        # zero to round-off (the engine may contract r w sums to FMA: ~1e-17 here)
        assert abs(c.call()) <= 1e-12 * KN * c.delta
    # equal spins (meshing gears) slip at -(a_i w_i + a_j w_j) = -|l| w: the spring loads
    c = Pair(delta=0.01, r=(0.3, 0.5))
    c.w[:] = [1.0, 1.0]
    assert c.call() == pytest.approx(KN * (0.8 - c.delta) * c.dt, rel=1e-12)


def test_affine_shear_loads_the_contact():
    # no fluctuating velocity; the cell's velocity gradient L_yx = 0.1 carries j along t at
    # 0.1 d. Half of this simple shear is rotation: the grains (zero spin fluctuation) turn with
    # the affine spin (L_yx - L_xy)/2 = 0.05, so the surfaces slip at (0.1 - 0.05) d
    c = Pair(delta=0.01)
    L = np.zeros((2, 2))
    L[1, 0] = 0.1
    d = c.r.sum() - c.delta
    assert c.call(L) == pytest.approx(-KN * 0.05 * d * c.dt, rel=1e-12)


def test_cap_follows_unloading_and_history_resets_on_separation():
    c = Pair(delta=0.01)
    c.v[1] = [0.0, 1.0]
    for _ in range(20):
        c.call()
    assert c.ft[0] == pytest.approx(-c.mu * KN * 0.01, rel=1e-12)
    # unload the normal overlap to 0.004: the cap drops and the spring force with it
    c.s[1, 0] += 0.006 / 10.0
    c.v[1] = 0.0
    delta = float(pair_geometry(c.s, c.hc, c.r, c.pi, c.pj)[2][0])
    assert delta == pytest.approx(0.004, rel=1e-9)
    assert c.call() == pytest.approx(-c.mu * KN * delta, rel=1e-12)
    # separate: no force, and the history is gone when they touch again
    c.s[1, 0] += 0.01 / 10.0
    assert c.call() == 0.0 and c.F[1, 0] == 0.0
    c.s[1, 0] -= 0.01 / 10.0
    assert c.call() == 0.0


@pytest.mark.parametrize("r", [(0.5, 0.5), (0.3, 0.5)])
def test_rigid_rotation_of_a_pair_does_not_slip(r):
    # cell spinning at Omega (velocity gradient Omega [[0, -1], [1, 0]]), grains spinning with
    # it (their spins are fluctuations about the affine spin Omega, so w = 0), no fluctuating
    # velocity: the pair turns as a rigid body, no point of one surface moves relative to the
    # other and the tangential spring must stay unloaded (to round-off)
    c = Pair(delta=0.01, r=r)
    omega = 0.1
    L = omega * np.array([[0.0, -1.0], [1.0, 0.0]])
    c.w[:] = 0.0
    for _ in range(10):
        c.call(L)
    assert abs(c.ft[0]) <= 1e-12 * KN * c.delta, c.ft[0]
    # an extra spin of the grains relative to the cell does slip: the check can fail
    c.w[:] = omega
    c.call(L)
    assert abs(c.ft[0]) > 1e-6 * KN * c.delta


def test_normal_force_never_tensile():
    # a fast separation: k delta - c v_n < 0 is clipped to zero (no cohesion)
    c = Pair(delta=0.001, damping=0.95)
    c.v[1] = [1.0, 0.0]
    c.call()
    assert c.F[1, 0] == 0.0 and c.F[0, 0] == 0.0
    # approaching, the dashpot adds to the spring
    c.v[1] = [-1.0, 0.0]
    c.call()
    assert c.F[1, 0] == pytest.approx(KN * c.delta + c.cdamp[0] * 1.0, rel=1e-12)


def test_coulomb_cap_holds_in_a_sheared_dense_packing(dense):
    """Shear the cell of a dense REV (friction 0.5): at every step every pair satisfies
    |f_t| <= mu k_n delta (delta at the positions the step's forces were evaluated at), many
    contacts reach the cap, and the measuring loop counts exactly those as sliding."""
    st, mat = dense
    p = mat.with_(friction=0.5, damping=0.95)
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.st, pk.prm) == engine.OK
    L = np.zeros((2, 2))
    L[0, 1] = 2e-2        # simple shear; strain 2e-2 * 400 dt ~ 1.3e-2 >> mu delta / d
    sliding_seen = 0
    for k in range(400):
        s0, hc0 = st.s.copy(), st.hc.copy()
        assert step(pk, L, True) == engine.OK
        npair = int(pk.npair[0])
        i, j = st.pi[:npair], st.pj[:npair]
        ft = st.ft[:npair]
        delta = pair_geometry(s0, hc0, st.radius, i, j)[2]
        lim = p.friction * p.kn * np.maximum(delta, 0.0)
        # the cap, to round-off: this delta and the engine's differ by a few ulps of a
        # distance (~1e-15 absolute, the engine may contract to FMA), i.e. mu k 1e-15 ~ 1e-12
        slack = p.friction * p.kn * 1e-14
        assert np.all(np.abs(ft) <= lim * (1.0 + 1e-12) + slack)
        assert np.all(np.abs(ft[delta <= 0.0]) <= slack)  # no history on an open pair
        slide = (delta > 0.0) & (np.abs(ft) >= (1.0 - 1e-9) * lim) & (lim > 0.0)
        assert abs(int(pk.ks.stats[ST_SLIDING]) - int(slide.sum())) <= 0, k
        sliding_seen = max(sliding_seen, int(slide.sum()))
    print("sliding", sliding_seen, "of", int(pk.ks.stats[ST_CONTACTS]))
    # shearing by far more than mu delta / d makes many contacts slide (measured: up to 25 of
    # the ~64 contacts at once)
    assert sliding_seen >= 5


@pytest.mark.parametrize("seed", [0, 1])
def test_scatter_without_sums_adds_the_same_forces_as_with_them(seed):
    """``_scatter_forces`` (the steps that read no stress) repeats ``scatter``'s force and
    torque sums without the Love-Weber sums: on the same pairs (sorted by i, as the neighbour
    list keeps them; grains shared between pairs) both give the same bits, and both agree with
    an unordered np.add.at reference to round-off (1e-12 relative: a few additions of O(1)
    terms). With sums, fl is sum f (x) l; without, NaN (never a stale stress)."""
    from femdem_cli.dem.contact import scatter

    rng = np.random.default_rng(seed)
    n, m = 30, 120
    pairs = sorted({(int(a), int(b)) for a, b in rng.integers(0, n, (2 * m, 2)) if a < b})[:m]
    pi = np.array([p[0] for p in pairs], np.int32)
    pj = np.array([p[1] for p in pairs], np.int32)
    k = len(pairs)
    pfx, pfy, pti, ptj, plx, ply = (rng.standard_normal(k) for _ in range(6))
    out = {}
    for sums in (True, False):
        F, T, fl = np.full(2 * n, 7.0), np.full(n, 7.0), np.zeros((2, 2))   # stale values
        scatter(pi, pj, pfx, pfy, pti, ptj, plx, ply, k, F, T, fl, sums)
        out[sums] = (F, T, fl)
    assert np.array_equal(out[True][0], out[False][0])
    assert np.array_equal(out[True][1], out[False][1])
    Fr, Tr = np.zeros((n, 2)), np.zeros(n)
    np.add.at(Fr, pj, np.stack([pfx, pfy], 1))
    np.add.at(Fr, pi, -np.stack([pfx, pfy], 1))
    np.add.at(Tr, pj, -ptj)
    np.add.at(Tr, pi, -pti)
    np.testing.assert_allclose(out[False][0], Fr.ravel(), rtol=0, atol=1e-12 * np.abs(Fr).max())
    np.testing.assert_allclose(out[False][1], Tr, rtol=0, atol=1e-12 * np.abs(Tr).max())
    fl_ref = np.stack([pfx, pfy], 1).T @ np.stack([plx, ply], 1)
    np.testing.assert_allclose(out[True][2], fl_ref, rtol=1e-12, atol=1e-12)
    assert np.all(np.isnan(out[False][2]))
