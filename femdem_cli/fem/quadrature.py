"""Gauss–Legendre rules on the reference square [-1, 1]² and the reference edge [-1, 1].

2 × 2 integrates the Q8 internal force exactly for constant stress (the patch test) and the
element area exactly (det J of a serendipity quad has degree ≤ 3 in each variable); two
points integrate a quadratic edge's pressure load exactly (the integrand N_a·x' is cubic).
"""

from __future__ import annotations

import numpy as np


def gauss_1d(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (n,) and weights (n,) on [-1, 1]."""
    return np.polynomial.legendre.leggauss(n)


def gauss_square(n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Points (n², 2) and weights (n²,) on [-1, 1]², ordered like the Q8 corners for n = 2
    (counter-clockwise from (−,−)) so Gauss point g sits nearest to corner node g."""
    p, w = gauss_1d(n)
    if n == 2:
        order = [(0, 0), (1, 0), (1, 1), (0, 1)]
    else:
        order = [(i, j) for j in range(n) for i in range(n)]
    pts = np.array([[p[i], p[j]] for i, j in order])
    wts = np.array([w[i] * w[j] for i, j in order])
    return pts, wts
