"""Small-strain linear elastic law (E, ν), plane strain, in incremental form on the updated
configuration: σ = σ_n + λ tr(ε) I + 2μ ε with ε = sym(h).

Decision: no objective rotation of σ_n (neither Jaumann nor Truesdell). This is the rate form
the FE×DEM literature uses for verification; it is exact for the coaxial, rotation-free
homogeneous biaxial test (tested against its closed form), and its operator is constant,
which makes it the cheapest law for benchmarks. Use the neo-Hookean law for finite rotations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femdem_cli.fem.material import AnalyticLaw, State


def lame(E: float, nu: float) -> tuple[float, float]:
    """(λ, μ) from Young's modulus and Poisson's ratio."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def isotropic_operator(lam: float, mu: float) -> np.ndarray:
    """C[2i+j, 2k+l] = λ δij δkl + μ (δik δjl + δil δjk) (4, 4): dσ/dh of σ = λ tr ε I + 2μ ε."""
    d = np.eye(2)
    c = (lam * np.einsum("ij,kl->ijkl", d, d)
         + mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)))
    return c.reshape(4, 4)


@dataclass
class LinearElastic(AnalyticLaw):
    E: float
    nu: float
    name: str = "linear_elastic"

    def __post_init__(self):
        self.lam, self.mu = lame(self.E, self.nu)
        self._c = isotropic_operator(self.lam, self.mu)

    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        n = len(labels)
        return {"stress": np.broadcast_to(-sigma0 * np.eye(2), (n, 2, 2)).copy()}

    def _evaluate(self, state: State, h: np.ndarray):
        n = h.shape[0]
        dsig = (self._c @ h.reshape(n, 4, 1)).reshape(n, 2, 2)
        stress = state["stress"] + dsig
        return stress, {"stress": stress}, np.zeros(n, dtype=bool)

    def _tangent(self, state: State, h: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self._c, (h.shape[0], 4, 4)).copy()
