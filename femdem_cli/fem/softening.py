"""Softening verification law: von Mises (J2) plasticity with linear softening, small strain in
a co-rotational frame, plane strain (``material.kind: softening_plasticity``).

Why J2 and not Drucker–Prager: the mesh study needs a law that localises under smooth platens
from one weak element, and J2 does so as soon as it softens (in plane strain its critical
hardening modulus is 0) along a band whose inclination has a closed form, ±45°; its radial
return is exact in one step for a piecewise-linear yield curve, and plastic flow is isochoric,
so σ0 does no work on it and the dissipation is σ_y dκ exactly. A band's width is then a
property of the mesh alone (no length in the law): what a regulariser must fix. Drucker–Prager
would tilt the band by its friction angle but brings the apex and the volumetric flow.

Formulation (local frame; docs/fem.md, "Softening verification law"):

* Step: h_r = U − I (``corotation.to_local``), Δε = h_r in-plane, Δε_zz = 0. Elastic trial
  σ_tr = σ_n + λ tr Δε I + 2G Δε (3D: σ_zz is a state), s_tr its deviator,
  q_tr = sqrt(3/2 s_tr:s_tr).
* Yield stress per point: σ_y(κ) = f · max(σ_y0 − S κ, σ_res), κ the equivalent plastic strain,
  S ≥ 0 the softening rate (σ_y falls by S per unit κ; the brief's H = −S), f the point's
  ``yield_factor`` (1; below 1 in a weak element: the whole curve is scaled, so κ_r =
  (σ_y0 − σ_res)/S, where the residual is reached, is the same everywhere).
* Radial return: plastic where q_tr > σ_y(κ_n); Δκ solves q_tr − 3G Δκ = σ_y(κ_n + Δκ),
  closed form on each linear piece (unique while 3G > f S, checked at construction):
  Δκ = (q_tr − f(σ_y0 − S κ_n))/(3G − f S) on the softening piece, (q_tr − f σ_res)/(3G) past
  κ_r. Then σ = σ_tr − 3G Δκ s_tr/q_tr and Δε_p = 3/2 Δκ s_tr/q_tr.
* Consistent (algorithmic) operator of the return, n̂ = s_tr/|s_tr|, θ = 1 − 3G Δκ/q_tr,
  H' = dσ_y/dκ at κ_{n+1} (−f S or 0), θ̄ = 3G/(3G + H') − (1 − θ)::

      C_r = K 1⊗1 + 2G θ (I − 1/3 1⊗1) − 2G θ̄ n̂⊗n̂     (in-plane components)

  pushed to the global frame exactly (``corotation.corotated_operator``).
* ``stiffness_bound``: the isotropic elastic operator, an upper bound of C_r (C_el − C_r =
  2G(1 − θ) I_dev + 2G θ̄ n̂⊗n̂ ⪰ 0 for S ≥ 0).

State (all (n, ...) arrays, so the checkpoint round-trip is bitwise)::

    stress (n, 2, 2)          global Cauchy stress (tension positive)
    stress_local (n, 2, 2)    the same in the point's frame
    stress_zz (n,)            out-of-plane stress
    plastic_strain (n, 2, 2)  in-plane plastic strain, local frame (ε_p,zz = −its trace)
    kappa (n,)                equivalent plastic strain
    rotation (n, 2, 2)        R_n, local frame -> global
    yield_factor (n,)         f of the point
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femdem_cli.fem.corotation import EYE, corotated_operator, to_global, to_local
from femdem_cli.fem.material import AnalyticLaw, State
from femdem_cli.fem.materials_elastic import isotropic_operator, lame

_SYM4 = 0.5 * (np.einsum("ik,jl->ijkl", EYE, EYE)
               + np.einsum("il,jk->ijkl", EYE, EYE)).reshape(4, 4)
_ONE = np.einsum("ij,kl->ijkl", EYE, EYE).reshape(4, 4)


@dataclass
class SofteningPlasticity(AnalyticLaw):
    E: float
    nu: float
    yield_stress: float
    softening_modulus: float          # S ≥ 0: σ_y falls by S per unit κ
    residual_yield_stress: float
    yield_factor: np.ndarray | None = None   # (n,) per point, None: 1 everywhere
    name: str = "softening_plasticity"

    def __post_init__(self):
        self.lam, self.G = lame(self.E, self.nu)
        self.K = self.lam + 2.0 * self.G / 3.0
        self._c = isotropic_operator(self.lam, self.G)
        S, sy0, sr = self.softening_modulus, self.yield_stress, self.residual_yield_stress
        if not (sy0 > 0 and 0 <= sr <= sy0 and S >= 0):
            raise ValueError("softening_plasticity needs yield_stress > 0, 0 <= "
                             "residual_yield_stress <= yield_stress, softening_modulus >= 0")
        f_max = 1.0 if self.yield_factor is None else max(1.0, float(np.max(self.yield_factor)))
        if not f_max * S < 3.0 * self.G:
            raise ValueError(f"softening_modulus {S:g} must be below 3G = {3 * self.G:.4g} "
                             "(else the return map has no unique solution)")
        self.kappa_r = (sy0 - sr) / S if S > 0 else np.inf

    # -- states ---------------------------------------------------------------------------
    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        n = len(labels)
        f = np.ones(n) if self.yield_factor is None else np.array(self.yield_factor, float)
        if f.shape != (n,):
            raise ValueError(f"yield_factor has shape {f.shape}, the points are {n}")
        sig = np.broadcast_to(-float(sigma0) * EYE, (n, 2, 2)).copy()
        return {"stress": sig, "stress_local": sig.copy(), "stress_zz": np.full(n, -float(sigma0)),
                "plastic_strain": np.zeros((n, 2, 2)), "kappa": np.zeros(n),
                "rotation": np.tile(EYE, (n, 1, 1)), "yield_factor": f}

    def yield_curve(self, kappa: np.ndarray, factor: np.ndarray) -> np.ndarray:
        """σ_y (n,) at κ (n,) for points of yield factor f (n,)."""
        return factor * np.maximum(self.yield_stress - self.softening_modulus * kappa,
                                   self.residual_yield_stress)

    def dissipated(self, kappa: np.ndarray, factor: np.ndarray) -> np.ndarray:
        """∫_0^κ σ_y dκ (n,): the plastic work per unit volume of a point at κ (J2 flow is
        isochoric, so σ : dε_p = σ_y dκ)."""
        S, sy0, sr = self.softening_modulus, self.yield_stress, self.residual_yield_stress
        k1 = np.minimum(kappa, self.kappa_r)
        return factor * (sy0 * k1 - 0.5 * S * k1 * k1 + sr * (kappa - k1))

    # -- the return map (local frame) -------------------------------------------------------
    def _return(self, state: State, eps: np.ndarray) -> dict:
        """Radial return of every point for the symmetric local strain increment eps
        (n, 2, 2) from ``state``; returns the new local arrays and what the operator needs."""
        G, lam = self.G, self.lam
        f = state["yield_factor"]
        kap = state["kappa"]
        tr = eps[:, 0, 0] + eps[:, 1, 1]
        st = state["stress_local"] + lam * tr[:, None, None] * EYE + 2.0 * G * eps
        szz = state["stress_zz"] + lam * tr
        p = (st[:, 0, 0] + st[:, 1, 1] + szz) / 3.0
        s = st - p[:, None, None] * EYE
        s_zz = szz - p
        norm = np.sqrt(s[:, 0, 0] ** 2 + s[:, 1, 1] ** 2 + 2.0 * s[:, 0, 1] ** 2 + s_zz ** 2)
        q = np.sqrt(1.5) * norm
        plastic = q > self.yield_curve(kap, f)
        S, sy0 = self.softening_modulus, self.yield_stress
        dk = (q - f * (sy0 - S * kap)) / (3.0 * G - f * S)
        residual = kap + dk > self.kappa_r
        dk = np.where(residual, (q - f * self.residual_yield_stress) / (3.0 * G), dk)
        dk = np.where(plastic, dk, 0.0)
        ratio = np.where(plastic, dk / np.where(plastic, q, 1.0), 0.0)      # Δκ / q_tr
        sig = st - (3.0 * G * ratio)[:, None, None] * s
        return {"stress_local": sig, "stress_zz": szz - 3.0 * G * ratio * s_zz,
                "plastic_strain": state["plastic_strain"] + (1.5 * ratio)[:, None, None] * s,
                "kappa": kap + dk, "plastic": plastic, "residual": residual,
                "s": s, "norm": norm, "q": q, "dk": dk}

    def _local_operator(self, r: dict, f: np.ndarray) -> np.ndarray:
        """C_r (n, 4, 4) = dσ_r/dh_r of the return ``r`` (elastic where it did not yield)."""
        n = len(f)
        G = self.G
        pl = r["plastic"]
        c = np.broadcast_to(self._c, (n, 4, 4)).copy()
        if not pl.any():
            return c
        q = r["q"][pl]
        theta = 1.0 - 3.0 * G * r["dk"][pl] / q
        hp = np.where(r["residual"][pl], 0.0, -f[pl] * self.softening_modulus)
        theta_bar = 3.0 * G / (3.0 * G + hp) - (1.0 - theta)
        nh = (r["s"][pl] / r["norm"][pl, None, None]).reshape(-1, 4)
        dev = _SYM4 - _ONE / 3.0
        c[pl] = (self.K * _ONE + 2.0 * G * theta[:, None, None] * dev
                 - 2.0 * G * theta_bar[:, None, None] * np.einsum("ni,nj->nij", nh, nh))
        return c

    # -- the protocol ----------------------------------------------------------------------
    def _guard(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h with failed points zeroed, failed (n,)): not finite or det(I + h) ≤ 0."""
        det = (1.0 + h[:, 0, 0]) * (1.0 + h[:, 1, 1]) - h[:, 0, 1] * h[:, 1, 0]
        bad = ~(det > 0) | ~np.isfinite(h).all(axis=(1, 2))
        if not bad.any():
            return h, bad
        return np.where(bad[:, None, None], 0.0, h), bad

    def _evaluate(self, state: State, h: np.ndarray):
        hs, bad = self._guard(h)
        h_r, rot = to_local(hs, state["rotation"])
        r = self._return(state, h_r)
        sig = to_global(r["stress_local"], rot)
        sig[bad] = np.nan
        new = {"stress": sig, "stress_local": r["stress_local"], "stress_zz": r["stress_zz"],
               "plastic_strain": r["plastic_strain"], "kappa": r["kappa"], "rotation": rot,
               "yield_factor": state["yield_factor"]}
        return sig, new, bad

    def _tangent(self, state: State, h: np.ndarray) -> np.ndarray:
        hs, _ = self._guard(h)
        h_r, _ = to_local(hs, state["rotation"])
        r = self._return(state, h_r)
        c_r = self._local_operator(r, state["yield_factor"])
        return corotated_operator(c_r, r["stress_local"], hs, state["rotation"])

    def stiffness_bound(self, state: State) -> np.ndarray:
        return np.broadcast_to(self._c, (state["stress"].shape[0], 4, 4)).copy()
