"""Normal contact forces of a stored packing (analysis/contact_forces.py) on disks of known
overlaps, in a rectangular and in a sheared periodic cell."""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.analysis.contact_forces import normal_forces

KN = 1000.0


def three_disks():
    """Unit disks in a 10 × 10 cell. A–B touch across the x boundary (centres 1.3 apart by the
    minimum image: overlap 0.7), A–C touch inside the cell (1.7 apart: overlap 0.3), B–C are
    2.14 apart: no contact. A is given unwrapped (s_x = 1.05) on purpose."""
    radius = np.ones(3)
    x = np.array([[10.5, 5.0], [9.2, 5.0], [0.5, 6.7]])
    cell = np.diag([10.0, 10.0])
    return radius, x @ np.linalg.inv(cell).T, cell


def forces_by_pair(c):
    return {(int(i), int(j)): f for i, j, f in zip(c.i, c.j, c.force)}


def test_normal_forces_of_known_overlaps():
    c = normal_forces(*three_disks(), KN)
    got = forces_by_pair(c)
    assert set(got) == {(0, 1), (0, 2)}
    assert got[(0, 1)] == pytest.approx(KN * 0.7)
    assert got[(0, 2)] == pytest.approx(KN * 0.3)


def test_normal_forces_in_a_sheared_cell_match_the_rectangular_one():
    """Same physical neighbourhood in a cell sheared by one whole period (an equivalent lattice):
    the minimum image must find the same contacts and forces."""
    radius, s, cell = three_disks()
    x = s @ cell.T
    sheared = cell.copy()
    sheared[0, 1] = 2.0  # the second cell vector leans by 2 along x: small shear
    s2 = x @ np.linalg.inv(sheared).T
    got = forces_by_pair(normal_forces(radius, s2, sheared, KN))
    assert set(got) == {(0, 1), (0, 2)}
    assert got[(0, 1)] == pytest.approx(700.0) and got[(0, 2)] == pytest.approx(300.0)
