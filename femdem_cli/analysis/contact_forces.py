"""Normal contact forces of a stored packing, for the force-chain pictures.

A measure of a stored state, not a simulation: f_n = k_n·δ with δ = r_i + r_j − |l| > 0 and
l the minimum-image branch vector (reduced coordinates: ds −= round(ds); l = cell·ds, SPEC §3).
The viscous part of the contact force is left out: it needs velocities, and the stages drawn are
either at rest (final, equilibrium level LE) or a snapshot whose damping was off (shaking).
O(n²) pairs in numpy: 80 000 for 400 disks, a few milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Contacts:
    i: np.ndarray         # (m,) first grain of each touching pair, i < j
    j: np.ndarray         # (m,) second grain
    branch: np.ndarray    # (m, 2) minimum-image branch vector from i to j (physical units)
    overlap: np.ndarray   # (m,) δ > 0
    force: np.ndarray     # (m,) normal force k_n·δ

    def __len__(self) -> int:
        return len(self.i)


def normal_forces(radius: np.ndarray, position: np.ndarray, cell: np.ndarray,
                  kn: float) -> Contacts:
    """Every touching pair of a periodic packing and its normal force.

    ``position`` is in reduced coordinates (any image: it is wrapped here), ``cell`` has the
    cell vectors as columns.
    """
    r = np.asarray(radius, dtype=float)
    s = np.asarray(position, dtype=float)
    hc = np.asarray(cell, dtype=float)
    i, j = np.triu_indices(len(r), k=1)
    ds = s[j] - s[i]
    ds -= np.round(ds)                      # minimum image, valid while r_max << cell size
    branch = ds @ hc.T
    overlap = r[i] + r[j] - np.hypot(branch[:, 0], branch[:, 1])
    touch = overlap > 0.0
    return Contacts(i[touch], j[touch], branch[touch], overlap[touch], kn * overlap[touch])
