"""Biaxial boundary conditions (paper Fig. 4).

Bottom v = 0; the bottom-centre node also u = 0 (removes the rigid x-translation and keeps a
symmetric specimen symmetric); top v = −Δ uniform (displacement control, one value per step);
``platens: rough`` also fixes u on top and bottom. The lateral faces carry the follower
confining pressure (see follower.py), not a constraint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femdem_cli.fem.mesh import RectangleMesh

PLATENS = ("smooth", "rough")


@dataclass(frozen=True)
class BiaxialBC:
    fixed: np.ndarray       # (ndof,) bool: constrained dofs
    top_v: np.ndarray       # (n_top,) dof indices of the top vertical displacements
    bottom_v: np.ndarray    # (n_bottom,) dof indices of the bottom vertical displacements

    def increment(self, delta: float) -> np.ndarray:
        """Prescribed step increment (ndof,) of constrained dofs: top v = −Δ, all others 0."""
        du = np.zeros(len(self.fixed))
        du[self.top_v] = -delta
        return du


def biaxial_bc(mesh: RectangleMesh, platens: str = "smooth") -> BiaxialBC:
    if platens not in PLATENS:
        raise ValueError(f"platens must be one of {PLATENS}, got {platens!r}")
    fixed = np.zeros(mesh.n_dofs, dtype=bool)
    fixed[2 * mesh.bottom + 1] = True
    fixed[2 * mesh.top + 1] = True
    fixed[2 * mesh.bottom_centre] = True
    if platens == "rough":
        fixed[2 * mesh.bottom] = True
        fixed[2 * mesh.top] = True
    return BiaxialBC(fixed, 2 * mesh.top + 1, 2 * mesh.bottom + 1)
