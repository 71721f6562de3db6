"""Co-rotational frame of an analytic Gauss-point law: its exact operator.

The convention of the REV law (``coupling/frames.py``, docs/coupling.md), restated here
because ``fem/`` may not import ``coupling/``: each point carries R_n (n, 2, 2) from its local
frame to the global one (kept as a matrix, as the REV law keeps it). A step's ΔF = I + h is pulled back, F_r = R_nᵀ ΔF R_n = R_Δ U (polar),
the local law is strained by the symmetric h_r = U − I, and its stress is pushed forward with
R_{n+1} = R_n R_Δ: σ = R_{n+1} σ_r R_{n+1}ᵀ. The step itself is compiled with the law that
uses it (``softening_kernel.py``, the same formulas written out by component); here is what
the implicit scheme's tangent needs.

:func:`corotated_operator` differentiates σ(h) exactly (not only at h = 0, as
``frames.operator_to_global`` does for the REV), so an analytic law's Newton stays quadratic
with a rotation in the step. With θ the angle of R_Δ (θ = atan2(b, a), a = F_r00 + F_r11,
b = F_r10 − F_r01), Ω = [[0, −1], [1, 0]] and C_r = dσ_r/dh_r::

    dF_r = R_nᵀ dh R_n,  dθ = (a db − b da)/(a² + b²),  dU = R_Δᵀ dF_r − Ω U dθ
    dσ   = R_{n+1} [C_r : dU + (Ω σ_r − σ_r Ω) dθ] R_{n+1}ᵀ
"""

from __future__ import annotations

import numpy as np

EYE = np.eye(2)
_OMEGA = np.array([[0.0, -1.0], [1.0, 0.0]])


def polar(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F (n, 2, 2) with det F > 0 -> (R, U) (n, 2, 2), F = R U, U symmetric positive."""
    theta = np.arctan2(F[:, 1, 0] - F[:, 0, 1], F[:, 0, 0] + F[:, 1, 1])
    c, s = np.cos(theta), np.sin(theta)
    R = np.empty_like(F)
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    U = np.empty_like(F)                 # Rᵀ F, symmetrised (round-off), written out
    U[:, 0, 0] = c * F[:, 0, 0] + s * F[:, 1, 0]
    U[:, 1, 1] = -s * F[:, 0, 1] + c * F[:, 1, 1]
    U[:, 0, 1] = U[:, 1, 0] = 0.5 * ((c * F[:, 0, 1] + s * F[:, 1, 1])
                                     + (-s * F[:, 0, 0] + c * F[:, 1, 0]))
    return R, U


def corotated_operator(c_r: np.ndarray, sig_r: np.ndarray, h: np.ndarray,
                       rotation: np.ndarray) -> np.ndarray:
    """dσ/dh (n, 4, 4) of σ = R_{n+1} σ_r(h_r) R_{n+1}ᵀ at the step h (n, 2, 2) from the
    rotations R_n (n, 2, 2); c_r (n, 4, 4) = dσ_r/dh_r at that step (minor-symmetric: it acts
    on symmetric dU), sig_r (n, 2, 2) the local stress it returned."""
    n = h.shape[0]
    Rn = rotation
    Rnt = np.swapaxes(Rn, 1, 2)
    F = Rnt @ (EYE + h) @ Rn
    dR, U = polar(F)
    R1 = Rn @ dR
    R1t = np.swapaxes(R1, 1, 2)
    dRt = np.swapaxes(dR, 1, 2)
    a = F[:, 0, 0] + F[:, 1, 1]
    b = F[:, 1, 0] - F[:, 0, 1]
    den = a * a + b * b
    spin = _OMEGA @ sig_r - sig_r @ _OMEGA                      # (n, 2, 2)
    omega_u = _OMEGA @ U
    out = np.empty((n, 4, 4))
    for kl in range(4):
        e = np.zeros((2, 2))
        e.flat[kl] = 1.0
        dF = Rnt @ e @ Rn
        dth = (a * (dF[:, 1, 0] - dF[:, 0, 1]) - b * (dF[:, 0, 0] + dF[:, 1, 1])) / den
        dU = dRt @ dF - omega_u * dth[:, None, None]
        dsig = (c_r @ dU.reshape(n, 4, 1)).reshape(n, 2, 2) + spin * dth[:, None, None]
        out[:, :, kl] = (R1 @ dsig @ R1t).reshape(n, 4)
    return out
