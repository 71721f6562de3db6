"""When ellipticity is first lost. ``/fields/gp_localisation`` holds, per row and Gauss point,
Rice's indicator min_θ det A(n) of the step's secant operator (``plot``'s ``localisation``
figure draws it); a value ≤ 0 means the acoustic tensor is singular there: the onset of a
shear band."""

from __future__ import annotations

import numpy as np


def first_loss(values: np.ndarray) -> int | None:
    """First row (k, ng) -> k with a finite value ≤ 0, None if there is none."""
    v = np.asarray(values, dtype=float)
    hit = np.any(np.isfinite(v) & (v <= 0.0), axis=1)
    return int(np.argmax(hit)) if hit.any() else None
