"""The softening modulus of an REV, read from its pure DEM biaxial test: the |H| that sets a
second-gradient band's width π √(D/|H|) (docs/regularisation.md, docs/scale.md).

An REV has no single softening modulus: its shear stress τ = q/2 falls from the peak in
stress-drop events toward a residual plateau. Two secants of τ against the shear strain
γ = ε₁ − ε₃ = 2 ε_a + ε_v (ε_a compressive positive, ε_v dilation positive: the
dem_biaxial file's curves) bound what a band meets (decision, measured against FEM×DEM widths in
docs/regularisation.md):

* **steep**: from the peak to where τ first falls half-way to its residual — the softening a
  band forms under, hence its narrowest width;
* **mild**: from the peak to the test's end at its residual — the mean softening; as the REVs
  flatten toward it the band widens, and when π √(D/|H|) exceeds the specimen it spreads.
"""

from __future__ import annotations

import numpy as np


def shear_softening(axial: np.ndarray, volumetric: np.ndarray, q: np.ndarray,
                    residual_q: float) -> tuple[float, float]:
    """(|H| steep, |H| mild) in the units of q (σ0 for q/σ0) from one test's curves (k,) and its
    stored residual q; NaN for a test that does not soften (its residual at or above the peak,
    or no sample past the peak)."""
    axial, volumetric, q = (np.asarray(a, dtype=float) for a in (axial, volumetric, q))
    ok = np.isfinite(q)
    if not ok.any() or not np.isfinite(residual_q):
        return np.nan, np.nan
    k = int(np.nanargmax(q))
    tau, gam = 0.5 * q, 2.0 * axial + volumetric
    tau_res = 0.5 * residual_q
    drop = tau[k] - tau_res
    if not drop > 0 or k == len(q) - 1:
        return np.nan, np.nan
    half = np.nonzero(tau[k:] <= tau[k] - 0.5 * drop)[0]
    steep = np.nan
    if half.size:
        j = k + int(half[0])
        steep = float((tau[k] - tau[j]) / (gam[j] - gam[k]))
    mild = float(drop / (gam[-1] - gam[k]))
    return steep, mild
