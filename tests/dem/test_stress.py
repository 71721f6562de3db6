"""Homogenised stress sigma = -(1/A) sum_c f_c (x) l_c (f on j, branch i -> j), tension positive,
on a constructed lattice; invariance of forces under re-wrapping of reduced coordinates; and
objectivity under a rigid rotation of the cell."""

from __future__ import annotations

import numpy as np
import pytest

from .conftest import KN, lattice, measure, overlaps, params


def test_rectangular_lattice_stress_by_hand():
    # 4 x 4 disks of radius 1/2 at spacings ax, ay: every disk touches 4 neighbours, overlaps
    # 2r - ax along x and 2r - ay along y, no diagonal contact. Per cell there are 16 x-contacts
    # with f (x) l = k (2r - ax) ax e_x (x) e_x, same along y, and A = 16 ax ay, so
    #   sigma_xx = -k (2r - ax) / ay,   sigma_yy = -k (2r - ay) / ax,   sigma_xy = sigma_yx = 0.
    ax, ay = 0.99, 0.995
    st = lattice(4, 4, ax, ay)
    F, T, sig, crit, _ = measure(st, params(friction=0.5, damping=0.95))
    expected = np.diag([-KN * (1.0 - ax) / ay, -KN * (1.0 - ay) / ax])
    assert sig == pytest.approx(expected, rel=1e-10, abs=1e-10)
    assert sig[0, 0] < sig[1, 1] < 0.0          # compressed: negative, more so along x
    assert crit[4] == 32                          # 2 contacts per disk
    # every disk is balanced: the resultants vanish to round-off
    assert np.abs(F).max() < 1e-9 * KN * (1.0 - ax)
    assert np.all(T == 0.0)


def test_lattice_stress_vanishes_at_touch_and_scales_with_overlap():
    # no overlap at all (spacing 1.0 = 2r: touching) -> zero stress; the stress is linear in
    # the overlap at fixed geometry
    st = lattice(4, 4, 1.0 + 1e-12, 1.0 + 1e-12)
    assert np.all(measure(st, params())[2] == 0.0)
    s1 = measure(lattice(4, 4, 0.999, 0.999), params())[2]
    s2 = measure(lattice(4, 4, 0.998, 0.998), params())[2]
    # sigma = -k (1 - a) / a: ratio 2 * 0.999 / 0.998
    assert s2[0, 0] / s1[0, 0] == pytest.approx(2.0 * 0.999 / 0.998, rel=1e-9)


def stirred(dense, seed=5):
    """The dense REV with random velocities, spins and tangential history (some beyond the
    cap, so the cap is exercised), friction 0.5 and damping on: every force term present."""
    st, mat = dense
    rng = np.random.default_rng(seed)
    st.v[:] = 1e-2 * rng.normal(size=st.v.shape)
    st.w[:] = 1e-1 * rng.normal(size=st.n)
    p = mat.with_(friction=0.5, damping=0.95)
    _, _, _, _, new = measure(st, p)   # the pair list of this state
    st.pi, st.pj, st.npair = new.pi.copy(), new.pj.copy(), new.npair
    st.ft = 1.2 * p.friction * KN * 2e-3 * rng.uniform(-1.0, 1.0, size=len(new.ft))
    st.ft[st.npair:] = 0.0
    return st, p


def test_forces_unchanged_by_rewrapping(dense):
    st, p = stirred(dense)
    F0, T0, sig0, crit0, _ = measure(st, p)
    scale = np.abs(F0).max()
    assert scale > 0.0 and np.abs(T0).max() > 0.0
    rng = np.random.default_rng(11)
    # (a) reduced coordinates shifted by whole cells (s outside [0, 1)); (b) the whole packing
    # translated by a reduced offset and wrapped, so many contacts straddle the boundary.
    shifted = st.copy()
    shifted.s = st.s + rng.integers(-1, 2, size=st.s.shape)
    moved = st.copy()
    moved.s = (st.s + np.array([0.37, 0.81])) % 1.0
    assert (overlaps(st) > 0).sum() == crit0[4]
    # (b) really moves contacts across the boundary: count those whose raw reduced
    # difference needs the minimum image
    i, j = np.triu_indices(st.n, 1)
    raw = moved.s[j] - moved.s[i]
    straddling = (overlaps(moved) > 0) & (np.abs(raw) > 0.5).any(axis=1)
    assert straddling.sum() >= 5
    for other in (shifted, moved):
        F, T, sig, crit, _ = measure(other, p)
        # the shift perturbs a reduced difference by ~ulp(1) ~ 2e-16, i.e. a distance by
        # ~2e-16 |hc| ~ 1.5e-15 and a force by k * 1.5e-15 = 1.5e-12; 1e-10 of the largest force
        assert np.abs(F - F0).max() <= 1e-10 * scale
        assert np.abs(T - T0).max() <= 1e-10 * scale
        assert np.abs(sig - sig0).max() <= 1e-10 * np.abs(sig0).max()
        assert np.array_equal(crit[[1, 2, 4, 5, 6]], crit0[[1, 2, 4, 5, 6]])


@pytest.mark.parametrize("theta", [0.3, np.pi / 2, -2.0])
def test_stress_objective_under_rigid_rotation(dense, theta):
    st, p = stirred(dense)
    F0, T0, sig0, crit0, _ = measure(st, p)
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s], [s, c]])
    rot = st.copy()
    rot.hc = R @ st.hc         # reduced coordinates unchanged: x -> R x
    rot.v = st.v @ R.T         # lab-frame fluctuating velocities rotate too; spins do not
    F, T, sig, crit, _ = measure(rot, p)
    # relative round-off of the rotated geometry (a few ulps) times the force: 1e-12
    assert np.abs(sig - R @ sig0 @ R.T).max() <= 1e-12 * np.abs(sig0).max()
    assert np.abs(F - F0 @ R.T).max() <= 1e-12 * np.abs(F0).max()
    assert np.abs(T - T0).max() <= 1e-12 * np.abs(T0).max()
    # the stress of a stirred frictional packing is not isotropic, so the test has teeth:
    # a non-objective sum would not give R sigma R^T
    assert np.abs(sig0 - sig0[0, 0] * np.eye(2)).max() > 1e-3
