"""Compressible neo-Hookean law, plane strain, with the initial stress −σ0·I built in.

Energy per reference area (reference = the initial, pre-stressed configuration)::

    W(C) = μ/2 (tr C − 2 − 2 ln J) + λ/2 (ln J)² − σ0/2 (tr C − 2)

The last term is a constant second Piola–Kirchhoff prestress S0 = −σ0·I, so the law is
hyperelastic and σ(F = I) = −σ0·I exactly. Cauchy stress, b = F Fᵀ, J = det F::

    σ = [(μ − σ0) b − μ I + λ ln J I] / J

State: the total deformation gradient F_n (n, 2, 2) of the committed step, its stress and the
prestress σ0 (n,) of each point (so the law object holds parameters only and stays pure).
A step's h updates F = (I + h) F_n. Exact operator, with G = F F_nᵀ and ΔF = I + h::

    C_ijkl = −σ_ij ΔF⁻¹_lk + [(μ − σ0)(δ_ik G_jl + G_il δ_jk) + λ δ_ij ΔF⁻¹_lk] / J

Stable while μ > σ0 (ellipticity at the prestressed reference).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femdem_cli.fem.material import AnalyticLaw, State
from femdem_cli.fem.materials_elastic import lame

_I = np.eye(2)


@dataclass
class NeoHookean(AnalyticLaw):
    E: float
    nu: float
    name: str = "neo_hookean"

    def __post_init__(self):
        self.lam, self.mu = lame(self.E, self.nu)

    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        n = len(labels)
        return {"F": np.broadcast_to(_I, (n, 2, 2)).copy(),
                "stress": np.broadcast_to(-float(sigma0) * _I, (n, 2, 2)).copy(),
                "sigma0": np.full(n, float(sigma0))}

    def _stress(self, F: np.ndarray, sigma0: np.ndarray):
        J = np.linalg.det(F)
        bad = ~(J > 0)
        Js = np.where(bad, 1.0, J)
        b = F @ np.swapaxes(F, 1, 2)
        a = (self.mu - sigma0)[:, None, None]
        sig = (a * b - self.mu * _I + (self.lam * np.log(Js))[:, None, None] * _I) / Js[:, None, None]
        sig[bad] = np.nan
        return sig, Js, bad

    def _evaluate(self, state: State, h: np.ndarray):
        F = (_I + h) @ state["F"]
        sig, _, bad = self._stress(F, state["sigma0"])
        return sig, {"F": F, "stress": sig, "sigma0": state["sigma0"]}, bad

    def _tangent(self, state: State, h: np.ndarray) -> np.ndarray:
        Fn = state["F"]
        dF = _I + h
        F = dF @ Fn
        sig, J, _ = self._stress(F, state["sigma0"])
        dFinv = np.linalg.inv(dF)
        G = F @ np.swapaxes(Fn, 1, 2)
        a = (self.mu - state["sigma0"])[:, None, None, None, None]
        invT = np.swapaxes(dFinv, 1, 2)                         # [k, l] = ΔF⁻¹_lk
        c = (-np.einsum("nij,nkl->nijkl", sig, invT)
             + (a * (np.einsum("ik,njl->nijkl", _I, G) + np.einsum("nil,jk->nijkl", G, _I))
                + self.lam * np.einsum("ij,nkl->nijkl", _I, invT)) / J[:, None, None, None, None])
        return c.reshape(-1, 4, 4)
