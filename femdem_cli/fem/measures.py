"""Global response of the biaxial specimen and per-Gauss-point indicators.

Global (SPEC §2 conventions, compression positive for the reported axial quantities):

* ε_a = −Δu_top / H0 (the top moves down uniformly);
* ε_v = A/A0 − 1 with A = Σ dv over Gauss points (exact for Q8 with 2 × 2 Gauss);
* top_force F = −Σ R_y over the top nodes: the compressive force the platen exerts
  (σ0·W in the initial state);
* σ_a = F / w_top with w_top the current length of the top face (where F acts; = W for rough
  platens), and q/σ0 = (σ_a − σ0)/σ0, i.e. (σ_axial,compression − σ_lateral)/σ0, the lateral
  stress being the applied follower pressure σ0.

Per Gauss point: Rice's localisation indicator min_θ det A(n), A_ik = n_j C_ijkl n_l with
n = (cos θ, sin θ) (the acoustic tensor of the traction-continuity condition [σ]·n = 0 for a
jump [h] = g ⊗ n), and the cumulative deviatoric strain increment sqrt(2/3 Δe:Δe).

The operator the indicator reads is the **secant operator of the step** (``secant_operator``):
a base operator (implicit: the tangent the step used, frozen by ``perturbation_averaged``;
explicit: the initial operator, row 0's affine stiffness bound) corrected by the rank-one (Broyden)
update that makes it return the stress increment the REV actually gave for the step's strain
increment. Along the path the REV took it is the REV's own response, so it softens when the
REV softens and det A changes sign there; across the path it is the base operator. A frozen
or bounding operator alone never softens, so its indicator could not change sign.
"""

from __future__ import annotations

import numpy as np

_THETA = np.linspace(0.0, np.pi, 720, endpoint=False)
_NORMALS = np.column_stack([np.cos(_THETA), np.sin(_THETA)])      # (nθ, 2)


_CHUNK = 128   # Gauss points at a time: (chunk, nθ) blocks that stay in cache


def localisation(C: np.ndarray) -> np.ndarray:
    """min over θ ∈ [0, π) of det A(θ), C (n, 4, 4) -> (n,). ≤ 0 flags loss of ellipticity.

    A_ik(θ) = Σ_jl n_j C_ijkl n_l summed as ``np.einsum("tj,nijkl,tl->ntik", N, C, N)`` sums
    it, (N_tj C N_tl) products added in pairs over l, then over j: the same bits
    (tests/fem/test_measures.py), ten times faster than that einsum's unoptimised loop (0.9 s
    a row on a 16 x 32 mesh, most of an elastic run's time)."""
    c = np.ascontiguousarray(C, dtype=float).reshape(-1, 2, 2, 2, 2)
    out = np.empty(c.shape[0])
    nrm = (_NORMALS[:, 0], _NORMALS[:, 1])
    for s in range(0, c.shape[0], _CHUNK):
        cs = c[s:s + _CHUNK]
        a = {}
        for i in (0, 1):
            for k in (0, 1):
                p = [[(nrm[j][None, :] * cs[:, i, j, k, l][:, None]) * nrm[l][None, :]
                      for l in (0, 1)] for j in (0, 1)]
                a[i, k] = (p[0][0] + p[0][1]) + (p[1][0] + p[1][1])   # (chunk, nθ)
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        out[s:s + _CHUNK] = det.min(axis=1)
    return out


SECANT_FLOOR = 0.25   # × the mean ‖h‖ of the step: below it, Δσ is mostly DEM noise


def secant_operator(C: np.ndarray, h: np.ndarray, dsig: np.ndarray,
                    floor: float = SECANT_FLOOR) -> np.ndarray:
    """C (n, 4, 4) base operator, h (n, 2, 2) the step's displacement gradient, dsig (n, 2, 2)
    its stress increment -> (n, 4, 4) C + (Δσ − C h) ⊗ e / (e : e), e = sym(h): it maps h to
    Δσ exactly and acts as C on every gradient whose symmetric part is orthogonal to e,
    rotations included (an objective C gives a rotation no stiffness; a correction along the
    whole of h would: on 5 × 10 CN-B, whose rows' h are up to half rotation past 0.7 %, it
    flagged 55 of 200 points at 0.35 %, the symmetric one none before 0.65 %). Points whose
    ‖e‖ is below ``floor`` × the mean (unloading, hardly strained) keep C: there Δσ/‖e‖ would
    be DEM noise amplified."""
    C = np.asarray(C, dtype=float)
    h = np.asarray(h, dtype=float)
    hv = h.reshape(-1, 4)
    ev = (0.5 * (h + np.swapaxes(h, 1, 2))).reshape(-1, 4)
    r = np.asarray(dsig, dtype=float).reshape(-1, 4) - np.einsum("nij,nj->ni", C, hv)
    ee = np.einsum("ni,ni->n", ev, ev)
    norm = np.sqrt(ee)
    use = norm > floor * norm.mean() if norm.size and norm.mean() > 0 else np.zeros(len(ee), bool)
    out = C.copy()
    out[use] += np.einsum("ni,nj->nij", r[use], ev[use]) / ee[use, None, None]
    return out


def deviatoric_strain_increment(h: np.ndarray) -> np.ndarray:
    """sqrt(2/3 Δe:Δe) (n,), Δe the 3D deviator of sym(h) with Δε_33 = 0 (plane strain)."""
    e = 0.5 * (h + np.swapaxes(h, 1, 2))
    tr = (e[:, 0, 0] + e[:, 1, 1]) / 3.0
    dev2 = ((e[:, 0, 0] - tr) ** 2 + (e[:, 1, 1] - tr) ** 2 + tr ** 2 + 2 * e[:, 0, 1] ** 2)
    return np.sqrt(2.0 / 3.0 * dev2)


def top_force(residual: np.ndarray, top_v: np.ndarray) -> float:
    return float(-residual[top_v].sum())


def global_response(x: np.ndarray, u: np.ndarray, residual: np.ndarray, top_nodes: np.ndarray,
                    top_v: np.ndarray, area: float, area0: float, height0: float,
                    sigma0: float, bottom_nodes: np.ndarray | None = None) -> dict:
    """Scalars of one converged state. x (nn, 2) current nodes, u (nn, 2) total displacement;
    ``bottom_nodes`` when the bottom platen moves too (the axial strain is then the platens'
    approach over the height)."""
    f = top_force(residual, top_v)
    w_top = float(x[top_nodes[-1], 0] - x[top_nodes[0], 0])
    shortening = -u[top_nodes, 1].mean()
    if bottom_nodes is not None:
        shortening = u[bottom_nodes, 1].mean() - u[top_nodes, 1].mean()
    return {
        "axial_strain": float(shortening / height0),
        "q_over_p": (f / w_top - sigma0) / sigma0,
        "volumetric_strain": area / area0 - 1.0,
        "top_force": f,
    }
