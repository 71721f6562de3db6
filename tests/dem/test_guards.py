"""Guards of the engine: the minimum image at neighbour rebuilds, the binned neighbour list
against the all-pairs definition, and the servo's own stiffness for each driven component."""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.dem import engine
from femdem_cli.dem.rev import PointParams, rev_point
from femdem_cli.dem.servo import servo_rates
from femdem_cli.dem.state import Packed

from .conftest import KN, contact_loop, lattice, pair_geometry, params


def sheared(st, gamma):
    """The same reduced positions in the cell sheared by gamma (x += gamma y)."""
    out = st.copy()
    out.hc = np.array([[1.0, gamma], [0.0, 1.0]]) @ st.hc
    return out


def critical_shear(st, p):
    """Shear at which 2 (2 r_max + skin) reaches the smaller height of a rectangular cell."""
    reach = 2.0 * st.radius.max() + p.skin_factor * st.mean_diameter()
    assert st.hc[0, 1] == 0.0 and st.hc[1, 0] == 0.0 and st.hc[0, 0] <= st.hc[1, 1] * 1.2
    # the heights of [[lx, g ly], [0, ly]] are lx / sqrt(1 + g^2) and ly
    return np.sqrt((st.hc[0, 0] / (2.0 * reach)) ** 2 - 1.0)


def test_minimum_image_guard_at_rebuild(dense):
    """A 40-disk REV loses the minimum image at a shear of about 2 (2.13 for this one): the
    rebuild refuses with a status just past it and accepts just before."""
    st, p = dense
    g = critical_shear(st, p)
    assert 1.5 < g < 2.5
    for gamma, expected in ((0.98 * g, engine.OK), (1.02 * g, engine.MIN_IMAGE)):
        pk = Packed(sheared(st, gamma), p)
        assert engine.force_rebuild(pk.ks, pk.prm) == expected, gamma
    # the point operation reports it as a failed call, not as wrong stresses
    _, _, stats = rev_point(sheared(st, 1.02 * g), np.zeros((2, 2)), p,
                            PointParams(min_iterations=10, max_iterations=10))
    assert stats.status == engine.MIN_IMAGE and not stats.ok
    assert "minimum image" in stats.cause


@pytest.mark.parametrize("gamma", [0.0, 0.7, -1.3])
def test_binned_list_is_the_all_pairs_list(dense, gamma):
    """The binned rebuild finds exactly the pairs within reach of an all-pairs numpy pass, in
    (i, j) order, with the history of the pairs that were already listed."""
    st, p = dense
    st = sheared(st, gamma)
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.ks, pk.prm) == engine.OK
    n = st.n
    i, j = np.triu_indices(n, 1)
    _, d, _ = pair_geometry(st.s, st.hc, st.radius, i, j)
    within = d < st.radius[i] + st.radius[j] + pk.prm.skin
    npair = int(pk.npair[0])
    assert np.array_equal(st.pi[:npair], i[within]) and np.array_equal(st.pj[:npair], j[within])
    # history survives a second rebuild of the same list
    st.ft[:npair] = np.arange(npair) + 1.0
    assert engine.force_rebuild(pk.ks, pk.prm) == engine.OK
    assert np.array_equal(st.ft[:npair], np.arange(npair) + 1.0)


def test_binned_list_on_a_large_lattice():
    """A 30 x 30 lattice (many bins a side), touching neighbours only: 2 pairs a grain."""
    st = lattice(30, 30, 0.999, 0.999)
    p = params()
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.ks, pk.prm) == engine.OK
    assert int(pk.npair[0]) == 2 * st.n
    pi, pj = st.pi[:2 * st.n].astype(int), st.pj[:2 * st.n].astype(int)
    assert np.all(pi < pj) and np.all(np.diff(pi * st.n + pj) > 0)


def test_stiffness_sums_of_each_component():
    """Contacts along x (n = (1, 0), l = (d, 0)): a shear L_yx slides them tangentially
    (stiffness k_t d^2 each), a shear L_xy does not move them at first order (0); xx is
    k_n d^2 each."""
    st = lattice(4, 1, 0.99, 5.0)       # a ring of 4 disks along x, far apart along y
    kt = 0.4 * KN
    p = params(kt=kt)
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.ks, pk.prm) == engine.OK
    contact_loop(pk.ks, L=np.zeros((2, 2)), kn=KN, kt=kt, mu=0.5, dt=pk.dt, measure=False)
    stiff = pk.ks.stiff
    d = 0.99
    nc = 4
    assert int(np.sum(pair_geometry(st.s, st.hc, st.radius, st.pi[:pk.npair[0]],
                                    st.pj[:pk.npair[0]])[2] > 0)) == nc
    assert stiff[0] == pytest.approx(nc * KN * d * d, rel=1e-12)   # xx
    assert stiff[1] == 0.0 and stiff[2] == 0.0                     # yy, xy
    assert stiff[6] == pytest.approx(nc * kt * d * d, rel=1e-12)   # yx


def test_servo_uses_the_driven_components_own_stiffness():
    """servo_rates on yx divides the error by the yx sum (slot 6), not by the xy one."""
    stiff = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 4.0])
    sig = np.zeros((2, 2))
    target = np.zeros((2, 2))
    target[1, 0] = 1e-3
    out = {}
    for comp, mask in (("xy", [0, 0, 1, 0]), ("yx", [0, 0, 0, 1])):
        L = np.zeros((2, 2))
        t = target if comp == "yx" else target.T
        servo_rates(sig, stiff, 1.0, np.array(mask), t, 1.0, 0.0, 1e9, 1e-3, np.zeros(4), L)
        out[comp] = L[1, 0] if comp == "yx" else L[0, 1]
    assert out["xy"] == pytest.approx(1e-3 / 1.0 / 1e-3)
    assert out["yx"] == pytest.approx(1e-3 / 4.0 / 1e-3)
