"""Periodic deformable cell: reduced coordinates, minimum image, cell measures.

The cell matrix ``hc`` (2, 2) has the cell vectors as columns; a particle at reduced
coordinates ``s`` in [0, 1)^2 sits at ``x = hc @ s``. Velocities are fluctuations about the
affine field ``L @ x`` and the cell moves as ``dhc/dt = L @ hc``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def image_norm2(dsx, dsy, hc):
    """|hc @ (ds - rint(ds))|^2: squared length of the nearest image of a reduced difference."""
    dsx -= np.rint(dsx)
    dsy -= np.rint(dsy)
    ux = hc[0, 0] * dsx + hc[0, 1] * dsy
    uy = hc[1, 0] * dsx + hc[1, 1] * dsy
    return ux * ux + uy * uy


@njit(cache=True)
def area(hc):
    return abs(hc[0, 0] * hc[1, 1] - hc[0, 1] * hc[1, 0])


@njit(cache=True)
def inverse(hc, out):
    """Write inv(hc) into out (2, 2)."""
    det = hc[0, 0] * hc[1, 1] - hc[0, 1] * hc[1, 0]
    out[0, 0] = hc[1, 1] / det
    out[0, 1] = -hc[0, 1] / det
    out[1, 0] = -hc[1, 0] / det
    out[1, 1] = hc[0, 0] / det


@njit(cache=True)
def wrap(s):
    """Bring reduced coordinates (n, 2) back into [0, 1) in place."""
    for i in range(s.shape[0]):
        for a in range(2):
            x = s[i, a]
            if x < 0.0 or x >= 1.0:
                x -= np.floor(x)
                if x >= 1.0:  # floor of a tiny negative number can round up to 1
                    x = 0.0
                s[i, a] = x
