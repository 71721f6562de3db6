"""Co-rotational REV frames: what an REV is given for a Gauss point's step, and how its answer
is turned back into the global frame.

Decision (docs/coupling.md): each Gauss point carries the rotation R_n (n, 2, 2) from its REV's
frame to the global frame. A step's ΔF = I + h is pulled into the REV frame,
ΔF_r = R_nᵀ ΔF R_n = R_Δ U (polar decomposition), the REV is strained by the symmetric
h_r = U − I, and its stress is pushed forward with R_{n+1} = R_n R_Δ:
σ = R_{n+1} σ_r R_{n+1}ᵀ. Applying a full non-symmetric h to the periodic cell along the straight
path I + t h (what the DEM does) squeezes it by 1 − cos(θ/2) half-way through a rotation θ, so
a large rotation would compress the REV; in the REV frame the law is objective exactly,
σ(QF) = Q σ(F) Qᵀ for any rotation Q, at no DEM cost. For the small steps of a biaxial test
U − I = sym(h) + O(h²) and the two agree.
"""

from __future__ import annotations

import numpy as np

EYE = np.eye(2)


def polar(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F (n, 2, 2) with det F > 0 -> (R, U) (n, 2, 2), F = R U, U symmetric positive."""
    theta = np.arctan2(F[:, 1, 0] - F[:, 0, 1], F[:, 0, 0] + F[:, 1, 1])
    c, s = np.cos(theta), np.sin(theta)
    R = np.empty_like(F)
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    U = np.swapaxes(R, 1, 2) @ F
    U = 0.5 * (U + np.swapaxes(U, 1, 2))
    return R, U


def to_rev_frame(h: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global step gradients h (n, 2, 2) and REV rotations R_n (n, 2, 2) ->
    (h_r = U − I in the REV frame, R_{n+1}) both (n, 2, 2)."""
    Rt = np.swapaxes(rotation, 1, 2)
    dR, U = polar(Rt @ (EYE + h) @ rotation)
    return U - EYE, rotation @ dR


def to_global(sig_r: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """σ = R σ_r Rᵀ for (n, 2, 2) arrays."""
    return rotation @ sig_r @ np.swapaxes(rotation, 1, 2)


def operator_to_global(c_r: np.ndarray, sig_r: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """C (n, 4, 4) of the co-rotational law from the REV-frame operator c_r (n, 4, 4) of a
    symmetric stretch: dσ = R [C_r : sym(dh_r) + W σ_r − σ_r W] Rᵀ, dh_r = Rᵀ dh R,
    W = skew(dh_r)."""
    n = c_r.shape[0]
    Rt = np.swapaxes(rotation, 1, 2)
    out = np.empty((n, 4, 4))
    for kl in range(4):
        e = np.zeros((2, 2))
        e.flat[kl] = 1.0
        dh = Rt @ e @ rotation
        sym = 0.5 * (dh + np.swapaxes(dh, 1, 2))
        w = dh - sym
        dsig = (c_r @ sym.reshape(n, 4, 1)).reshape(n, 2, 2) + w @ sig_r - sig_r @ w
        out[:, :, kl] = to_global(dsig, rotation).reshape(n, 4)
    return out
