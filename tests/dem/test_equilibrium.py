"""Equilibrium criteria on constructed states and the levels of paper Table I.

Definitions (equilibrium.py, SPEC section 3): E* = sum(m v^2/2 + I w^2/2) / (n_c P dbar^2)
over the n_c grains with a contact (dbar the mean diameter of all grains); sliding fraction
among contacts carrying force; single-contact fraction of all grains; force ratio = max over
grains with >= 2 contacts of |resultant| / smallest contact-force magnitude.
"""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.dem.equilibrium import CRITERIA, LEVELS, N_CRIT, level_met
from femdem_cli.dem.state import RevState

from .conftest import KN, lattice, measure, params

# paper Table I, typed from the paper: max E*, max sliding, max single contact, max ratio
TABLE_I = {
    0: (1.0e-2, 0.10, 0.10, 1.0e-2),
    1: (1.0e-5, 0.10, 0.10, 1.0e-2),
    2: (1.0e-8, 0.10, 0.10, 1.0e-2),
    3: (1.0e-8, 0.10, 0.10, 1.0e-2),
    4: (1.0e-8, 0.01, 0.01, 1.0e-2),
    5: (1.0e-8, 0.00, 0.00, 1.0e-6),
}


def chain(d1=0.01, d2=0.006, friction=0.0):
    """A - B - C in a row along x with overlaps d1 (A-B), d2 (B-C), and a free grain D."""
    r = np.array([0.5, 0.4, 0.3, 0.35])
    xa = 2.0
    xb = xa + r[0] + r[1] - d1
    xc = xb + r[1] + r[2] - d2
    s = np.array([[xa, 5.0], [xb, 5.0], [xc, 5.0], [7.0, 8.0]]) / 10.0
    return RevState.new(r, s, np.diag([10.0, 10.0]))


def test_levels_are_table_I_exactly():
    assert LEVELS.shape == (6, 4)
    for level, row in TABLE_I.items():
        assert tuple(LEVELS[level]) == row
    assert CRITERIA[:4] == ("kinetic_energy", "sliding_fraction", "single_contact_fraction",
                            "force_ratio")


@pytest.mark.parametrize("level", range(6))
def test_level_thresholds_inclusive_and_each_criterion_binding(level):
    lim = np.array(TABLE_I[level])
    crit = np.zeros(N_CRIT)
    crit[:4] = lim
    assert level_met(crit, level)                   # at the limits: met (<=)
    for c in range(4):
        worse = crit.copy()
        worse[c] = lim[c] * (1.0 + 1e-9) if lim[c] > 0 else 1e-300
        assert not level_met(worse, level), (level, CRITERIA[c])
    # meeting a level means meeting every lower one (Table I is nested)
    for lower in range(level):
        assert level_met(crit, lower)


def test_chain_criteria_by_hand():
    st = chain(0.01, 0.006)
    vA = np.array([0.0, 0.03])
    st.v[0] = vA            # A moves across the contact normal (no friction: no effect)
    st.w[1] = 0.7           # B spins
    st.v[3] = [0.5, 0.2]    # the free grain D: a rattler, not counted in E*
    p = params(friction=0.0, damping=0.0, pressure=2.0)
    F, T, sig, crit, _ = measure(st, p)
    c = dict(zip(CRITERIA, crit))
    m = np.pi * st.radius ** 2
    inertia = 0.5 * m * st.radius ** 2
    dbar = 2.0 * st.radius.mean()
    e = 0.5 * m[0] * vA @ vA + 0.5 * inertia[1] * 0.7 ** 2
    assert c["kinetic_energy"] == pytest.approx(e / (3 * 2.0 * dbar ** 2), rel=1e-12)
    assert c["contacts"] == 2 and c["grains_in_contact"] == 3 and c["rattlers"] == 1
    assert c["single_contact_fraction"] == pytest.approx(2 / 4)   # A and C, of all 4 grains
    # only B has two contacts: |k (d1 - d2)| / (k d2)
    assert c["force_ratio"] == pytest.approx((0.01 - 0.006) / 0.006, rel=1e-9)
    assert c["sliding_fraction"] == 0.0       # mu = 0: nothing to slide against
    assert not level_met(crit, 0)             # single fraction 0.5 > 0.1


def test_kinetic_energy_scaling():
    st = chain()
    st.v[:3] = [[0.01, 0.02], [-0.03, 0.0], [0.0, 0.01]]
    p = params(friction=0.0, damping=0.0)
    e1 = measure(st, p)[3][0]
    st2 = st.copy()
    st2.v *= 2.0
    assert measure(st2, p)[3][0] == pytest.approx(4.0 * e1, rel=1e-12)   # ~ v^2
    assert measure(st, p.with_(pressure=10.0))[3][0] == pytest.approx(e1 / 10.0, rel=1e-12)  # ~ 1/P
    # spins: rotational energy I w^2 / 2 with I = m r^2 / 2
    st3 = chain()
    st3.w[2] = 2.0
    m = np.pi * 0.3 ** 2
    dbar = 2.0 * st3.radius.mean()
    e_rot = 0.5 * (0.5 * m * 0.3 ** 2) * 2.0 ** 2
    assert measure(st3, p)[3][0] == pytest.approx(e_rot / (3 * dbar ** 2), rel=1e-12)


def test_sliding_fraction_counts_capped_contacts():
    st = chain(0.01, 0.006)
    p = params(friction=0.5, damping=0.0)
    _, _, _, _, new = measure(st, p)
    assert new.npair == 2 and list(new.pi[:2]) == [0, 1] and list(new.pj[:2]) == [1, 2]
    cap1, cap2 = 0.5 * KN * 0.01, 0.5 * KN * 0.006
    cases = [
        ((2.0 * cap1, 0.5 * cap2), 0.5),                 # beyond the cap: capped, sliding
        ((-(1.0 - 1e-11) * cap1, 0.5 * cap2), 0.5),      # within 1e-9 of the cap: sliding
        (((1.0 - 1e-7) * cap1, 0.5 * cap2), 0.0),        # clearly inside the cone: sticking
        ((cap1 * 3.0, -cap2 * 3.0), 1.0),
    ]
    for (f1, f2), frac in cases:
        st.pi[:2], st.pj[:2], st.npair = [0, 1], [1, 2], 2
        st.ft[:2] = [f1, f2]
        crit = measure(st, p)[3]
        assert crit[1] == pytest.approx(frac), (f1, f2)


def test_balanced_lattice_meets_level_5():
    # every disk of a uniformly compressed lattice at rest has 4 equal contacts whose forces
    # cancel: E* = 0, no sliding, no single contact, ratio ~ round-off (< 1e-6 of Table I)
    st = lattice(4, 4, 0.99, 0.99)
    crit = measure(st, params())[3]
    assert crit[0] == 0.0 and crit[1] == 0.0 and crit[2] == 0.0
    assert crit[3] < 1e-10
    assert level_met(crit, 5)
    # a disk pushed off-centre breaks the balance: ratio ~ (d1 - d2) / d2 >> 1e-2
    st.s[5, 0] += 0.002 / st.hc[0, 0]
    crit = measure(st, params())[3]
    assert crit[3] > 0.1 and not level_met(crit, 0)
