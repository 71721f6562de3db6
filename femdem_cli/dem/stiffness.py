"""Stiffness operators of an REV from its contact list: C = dσ/dh without running the DEM.

Both operators linearise the contact law of ``contact.py`` about a state at rest. A contact c
(grains i → j, branch l, normal n, tangent t = (−n_y, n_x), lever arms a = r − δ/2) has the
generalised strains::

    e_n = n·(h l + u_j − u_i)                       stiffness k_n
    e_t = t·(h l + u_j − u_i) − a_i θ_i − a_j θ_j   stiffness k_t (0 for a sliding contact in
                                                    ``condensed``)

and dσ = (1/A) Σ_c [k_n e_n n⊗l + k_t e_t t⊗l] + dσ_geo, with dσ_geo = σ hᵀ − σ tr(h) (the
forces carried along with the affine branch vectors, and the area change).

* ``contact_stiffness``: affine, u = θ = 0 (YADE's FEM×DEM operator): stiffer than the truth;
* ``condensed``: exact static condensation onto the cell deformation,
  C = (1/A)(K_MM − K_Mf K_ff⁻¹ K_fM), the grains' translations and rotations (u, θ) relaxed to
  incremental equilibrium; rattlers carry no row; sliding contacts lose their tangential
  stiffness. Floppy modes (single-contact grains, free spins) get a regularisation 1e-8 of the
  contact stiffness so K_ff is invertible; a mode the cell deformation drives then costs no
  stress, as it should, and the rest of C moves by O(1e-8).

Index convention: C[2i+j, 2k+l] = dσ_ij/dh_kl.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femdem_cli.dem.contact import SLIDE_TOL
from femdem_cli.dem.state import DemParams, RevState

REGULARISATION = 1.0e-8


def contacts(state: RevState, p: DemParams) -> dict:
    """Touching pairs of a state: i, j (m,), l, n (m, 2), delta, fn, ft, ai, aj, sliding (m,)."""
    k = slice(0, state.npair)
    i = state.pi[k].astype(np.int64)
    j = state.pj[k].astype(np.int64)
    ds = state.s[j] - state.s[i]
    ds -= np.rint(ds)
    l = ds @ state.hc.T
    d = np.sqrt(np.einsum("ma,ma->m", l, l))
    delta = state.radius[i] + state.radius[j] - d
    on = delta > 0
    i, j, l, d, delta = i[on], j[on], l[on], d[on], delta[on]
    ft = state.ft[k][on]
    fn = p.kn * delta
    return {"i": i, "j": j, "l": l, "n": l / d[:, None], "delta": delta, "fn": fn, "ft": ft,
            "ai": state.radius[i] - 0.5 * delta, "aj": state.radius[j] - 0.5 * delta,
            "sliding": np.abs(ft) >= (1.0 - SLIDE_TOL) * p.friction * fn}


def _stress(c: dict, area: float) -> np.ndarray:
    t = np.stack([-c["n"][:, 1], c["n"][:, 0]], axis=1)
    f = c["fn"][:, None] * c["n"] + c["ft"][:, None] * t
    return -np.einsum("ma,mb->ab", f, c["l"]) / area


def _geometric(sig: np.ndarray) -> np.ndarray:
    """dσ_geo = σ hᵀ − σ tr h as C[ij, kl] = δ_jk σ_il − σ_ij δ_kl."""
    d = np.eye(2)
    return (np.einsum("jk,il->ijkl", d, sig) - np.einsum("ij,kl->ijkl", sig, d)).reshape(4, 4)


def contact_operator(state: RevState, p: DemParams, condensed: bool) -> np.ndarray:
    """C (4, 4) of one REV: the affine contact stiffness, or its exact static condensation."""
    c = contacts(state, p)
    area = state.area()
    n = c["n"]
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    # strain rows of the cell deformation: B_n = n⊗l, B_t = t⊗l, flattened (m, 4)
    bn = np.einsum("ma,mb->mab", n, c["l"]).reshape(-1, 4)
    bt = np.einsum("ma,mb->mab", t, c["l"]).reshape(-1, 4)
    kt = np.full(len(n), p.kt)
    if condensed:
        kt = np.where(c["sliding"], 0.0, kt)
    kmm = p.kn * bn.T @ bn + (kt[:, None] * bt).T @ bt
    if condensed and len(n):
        kmm = kmm - _condensation(c, t, bn, bt, kt, state, p)
    return kmm / area + _geometric(_stress(c, area))


def _condensation(c, t, bn, bt, kt, state: RevState, p: DemParams) -> np.ndarray:
    """K_Mf K_ff⁻¹ K_fM (4, 4) over the non-rattler grains' (u_x, u_y, θ)."""
    grains = np.unique(np.concatenate([c["i"], c["j"]]))
    index = np.full(state.n, -1)
    index[grains] = np.arange(len(grains))
    gi, gj = index[c["i"]], index[c["j"]]
    m = len(gi)
    n = c["n"]
    # G rows (m, 6 entries each): dofs and coefficients of e_n and e_t
    dofs = np.stack([3 * gi, 3 * gi + 1, 3 * gj, 3 * gj + 1, 3 * gi + 2, 3 * gj + 2], axis=1)
    zero = np.zeros(m)
    gn = np.stack([-n[:, 0], -n[:, 1], n[:, 0], n[:, 1], zero, zero], axis=1)
    gt = np.stack([-t[:, 0], -t[:, 1], t[:, 0], t[:, 1], -c["ai"], -c["aj"]], axis=1)
    ndof = 3 * len(grains)
    kff = (p.kn * np.einsum("ma,mb->mab", gn, gn)
           + kt[:, None, None] * np.einsum("ma,mb->mab", gt, gt))
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    dmean = 2.0 * float(np.mean(state.radius))
    reg = np.tile([1.0, 1.0, dmean * dmean], len(grains)) * REGULARISATION * p.kn
    K = sp.coo_matrix((kff.ravel(), (rows, cols)), shape=(ndof, ndof)).tocsc() + sp.diags(reg)
    kfm = np.zeros((ndof, 4))
    np.add.at(kfm, dofs.ravel(), (p.kn * gn[:, :, None] * bn[:, None, :]
                                  + kt[:, None, None] * gt[:, :, None] * bt[:, None, :]
                                  ).reshape(-1, 4))
    x = spla.splu(K.tocsc()).solve(kfm)
    return kfm.T @ x
