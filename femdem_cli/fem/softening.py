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

* Step (compiled, ``softening_kernel.py``): h_r = U − I (the frame of ``corotation.py``),
  Δε = h_r in-plane, Δε_zz = 0. Elastic trial
  σ_tr = σ_n + λ tr Δε I + 2G Δε (3D: σ_zz is a state), s_tr its deviator,
  q_tr = sqrt(3/2 s_tr:s_tr).
* Yield stress per point: σ_y(κ) = f · max(σ_y0 − S κ, σ_res), κ the equivalent plastic strain,
  S ≥ 0 the softening rate (σ_y falls by S per unit κ; the hardening modulus is −S), f the point's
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

from femdem_cli.fem import softening_kernel as kern
from femdem_cli.fem.corotation import EYE, corotated_operator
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

    # -- the step (compiled: softening_kernel.py) -------------------------------------------
    def _step(self, state: State, h: np.ndarray) -> dict:
        """Every point strained by h (n, 2, 2) from ``state``: the new state's arrays and what
        the operator needs (trial deviator, q_tr, Δκ, the plastic / residual / bad flags)."""
        n = h.shape[0]
        out = {"stress": np.empty((n, 2, 2)), "stress_local": np.empty((n, 2, 2)),
               "stress_zz": np.empty(n), "plastic_strain": np.empty((n, 2, 2)),
               "kappa": np.empty(n), "rotation": np.empty((n, 2, 2)), "s": np.empty((n, 3)),
               "s_zz": np.empty(n), "q": np.empty(n), "dk": np.empty(n),
               "plastic": np.empty(n, bool), "residual": np.empty(n, bool),
               "bad": np.empty(n, bool)}
        c = np.ascontiguousarray
        kern.advance(c(h, dtype=float), c(state["rotation"]), c(state["stress_local"]),
                     c(state["stress_zz"]), c(state["plastic_strain"]), c(state["kappa"]),
                     c(state["yield_factor"]), self.lam, self.G, self.yield_stress,
                     self.softening_modulus, self.residual_yield_stress, float(self.kappa_r),
                     *(out[k] for k in ("stress", "stress_local", "stress_zz", "plastic_strain",
                                        "kappa", "rotation", "s", "s_zz", "q", "dk",
                                        "plastic", "residual", "bad")))
        return out

    def _local_operator(self, r: dict, f: np.ndarray) -> np.ndarray:
        """C_r (n, 4, 4) = dσ_r/dh_r of the step ``r`` (elastic where it did not yield)."""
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
        sxx, syy, sxy = r["s"][pl].T
        nh = np.stack([sxx, sxy, sxy, syy], axis=1) / (q / np.sqrt(1.5))[:, None]   # s/|s|
        dev = _SYM4 - _ONE / 3.0
        c[pl] = (self.K * _ONE + 2.0 * G * theta[:, None, None] * dev
                 - 2.0 * G * theta_bar[:, None, None] * np.einsum("ni,nj->nij", nh, nh))
        return c

    # -- the protocol ----------------------------------------------------------------------
    def _evaluate(self, state: State, h: np.ndarray):
        r = self._step(state, h)
        new = {k: r[k] for k in ("stress", "stress_local", "stress_zz", "plastic_strain",
                                 "kappa", "rotation")}
        new["yield_factor"] = state["yield_factor"]
        return r["stress"], new, r["bad"]

    def _tangent(self, state: State, h: np.ndarray) -> np.ndarray:
        r = self._step(state, h)
        hs = np.where(r["bad"][:, None, None], 0.0, h)
        c_r = self._local_operator(r, state["yield_factor"])
        return corotated_operator(c_r, r["stress_local"], hs, state["rotation"])

    def stiffness_bound(self, state: State) -> np.ndarray:
        return np.broadcast_to(self._c, (state["stress"].shape[0], 4, 4)).copy()
