"""The 8-node serendipity quadrilateral (Q8), declared by its reference nodes.

Node order (as scikit-fem's ElementQuadS2 and most codes): corners counter-clockwise from
(−1, −1), then the mid-sides of edges 0–1, 1–2, 2–3, 3–0::

    3 --- 6 --- 2
    |           |
    7           5
    |           |
    0 --- 4 --- 1

Shape functions: corners ¼(1+ξξa)(1+ηηa)(ξξa+ηηa−1); mid-sides with ξa = 0:
½(1−ξ²)(1+ηηa); with ηa = 0: ½(1+ξξa)(1−η²).
"""

from __future__ import annotations

import numpy as np

N_NODES = 8
REF_NODES = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1],
                      [0, -1], [1, 0], [0, 1], [-1, 0]], dtype=float)
CORNERS = np.arange(4)
# Element edges as (start corner, mid-side, end corner), counter-clockwise.
EDGES = np.array([[0, 4, 1], [1, 5, 2], [2, 6, 3], [3, 7, 0]])


def shape(xi: np.ndarray) -> np.ndarray:
    """Shape functions at reference points xi (m, 2) -> (m, 8)."""
    xi = np.atleast_2d(xi)
    s, t = xi[:, 0:1], xi[:, 1:2]
    sa, ta = REF_NODES[:, 0], REF_NODES[:, 1]
    corner = 0.25 * (1 + s * sa) * (1 + t * ta) * (s * sa + t * ta - 1)
    mid_s = 0.5 * (1 - s * s) * (1 + t * ta)      # nodes with ξa = 0
    mid_t = 0.5 * (1 + s * sa) * (1 - t * t)      # nodes with ηa = 0
    return np.where(np.arange(8) < 4, corner, np.where(sa == 0, mid_s, mid_t))


def shape_grad(xi: np.ndarray) -> np.ndarray:
    """Reference derivatives dN_a/dξ_j at xi (m, 2) -> (m, 8, 2)."""
    xi = np.atleast_2d(xi)
    s, t = xi[:, 0:1], xi[:, 1:2]
    sa, ta = REF_NODES[:, 0], REF_NODES[:, 1]
    c_s = 0.25 * sa * (1 + t * ta) * (2 * s * sa + t * ta)
    c_t = 0.25 * ta * (1 + s * sa) * (s * sa + 2 * t * ta)
    ms_s = -s * (1 + t * ta)
    ms_t = 0.5 * (1 - s * s) * ta
    mt_s = 0.5 * sa * (1 - t * t)
    mt_t = -t * (1 + s * sa)
    is_corner = np.arange(8) < 4
    d_s = np.where(is_corner, c_s, np.where(sa == 0, ms_s, mt_s))
    d_t = np.where(is_corner, c_t, np.where(sa == 0, ms_t, mt_t))
    return np.stack([d_s, d_t], axis=-1)


def edge_shape(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic edge functions of the nodes (start, mid, end) at s (m,) -> N (m, 3), dN/ds (m, 3)."""
    s = np.asarray(s, dtype=float)[:, None]
    n = np.hstack([0.5 * s * (s - 1), 1 - s * s, 0.5 * s * (s + 1)])
    dn = np.hstack([s - 0.5, -2 * s, s + 0.5])
    return n, dn
