"""The second gradient's closed-form check: a 1D softening bar, computed by the 2D code.

The bar is the biaxial specimen reduced to one dimension: one column of Q8 elements (nx = 1),
smooth platens, and a law with no Poisson coupling (:class:`BarSoftening`), so the lateral
strain stays 0 under the follower pressure σ0, u_x = 0 and u_y = u(y): the band's normal is y.
The axial response is 1D plasticity with linear softening (compression positive, s = −σ_yy):
elastic modulus E, yield s_y(κ) = s_p + h κ (κ the plastic strain), tangent on loading
H = E h/(E + h) < 0; unloading elastic. One element row at mid-height is weaker (s_p less 1 %)
so that the zone forms there.

Closed form (r → ∞, v = u'): the force S = σ(u') − D u''' is uniform, so its rate
Ṡ = m ε̇ − D ε̇'' with m = H in the loading zone |y| < w/2 and E outside, ε̇ and ε̇' continuous,
and ε̇ = 0 at the zone's edge (neutral loading). Inside ε̇ = −Ṡ/|H| + A cos(k y),
k = √(|H|/D); outside ε̇ = Ṡ/E (1 − e^{−(|y| − w/2)/ℓ}), ℓ = √(D/E). The two conditions give

    tan(k w/2) = −√(|H|/E),    w = (2/k) (π − arctan √(|H|/E))  →  2π √(D/|H|)  for |H| ≪ E,

and the FWHM of the excess of ε̇ over its far field (:func:`closed_form_fwhm`, from the same
profile) → π √(D/|H|). With the penalty r finite, the zone's wave number is k² = (|H|/D) /
(1 − |H|/r) (the mode's stiffness H + D k² r/(r + D k²) = 0): the width falls by
√(1 − |H|/r), so 1 % needs r ≥ 50 |H|.

Usage: ``python benchmarks/second_gradient_bar.py [--ny 80] [--r-over-E 10 ...]`` prints the
computed and closed-form widths (specimen units) and the run's cost.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import brentq

from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.material import AnalyticLaw
from femdem_cli.fem.mesh import gauss_point_coordinates, rectangle_mesh
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy
from femdem_cli.fem.second_gradient import SecondGradient

# E ≫ the stresses, so that the zone's strains stay small (≈ 1 %): the law's tangent acts on
# the current configuration's strain, the second gradient on the reference one, and at the
# 10 % a softer bar reaches the zone's effective |H| is 1/(1 − ε) larger (measured: a FWHM 6 %
# below the closed form with E = 100, H = −5)
E, S_PEAK, SIG0 = 1000.0, 2.0, 1.0


class BarSoftening(AnalyticLaw):
    """ν = 0, shear modulus E/2; axial 1D plasticity with linear softening (see the module).
    State: stress (n, 2, 2), kappa (n,), s_p (n,) the point's peak."""
    name = "bar_softening"

    def __init__(self, E: float, H: float, s_peak: float, weak: float = 0.99):
        self.E, self.H, self.s_peak, self.weak = float(E), float(H), float(s_peak), weak
        self.h = self.E * self.H / (self.E - self.H)      # yield slope per plastic strain

    def initial_state(self, labels, sigma0):
        n = len(labels)
        sp = np.where(np.asarray(labels) == "weak", self.weak, 1.0) * self.s_peak
        return {"stress": np.broadcast_to(-sigma0 * np.eye(2), (n, 2, 2)).copy(),
                "kappa": np.zeros(n), "s_p": sp}

    def _trial(self, state, h):
        e = 0.5 * (h + np.swapaxes(h, 1, 2))
        s_tr = -state["stress"][:, 1, 1] - self.E * e[:, 1, 1]
        f = s_tr - (state["s_p"] + self.h * state["kappa"])
        dk = np.where(f > 0, f / (self.E + self.h), 0.0)
        return e, s_tr, dk

    def _evaluate(self, state, h):
        e, s_tr, dk = self._trial(state, h)
        stress = state["stress"].copy()
        stress[:, 0, 0] += self.E * e[:, 0, 0]
        stress[:, 0, 1] += self.E * e[:, 0, 1]
        stress[:, 1, 0] += self.E * e[:, 1, 0]
        stress[:, 1, 1] = -(s_tr - self.E * dk)
        return stress, {"stress": stress, "kappa": state["kappa"] + dk,
                        "s_p": state["s_p"]}, np.zeros(len(h), bool)

    def _tangent(self, state, h):
        _, _, dk = self._trial(state, h)
        c = np.zeros((len(h), 4, 4))
        c[:, 0, 0] = self.E
        c[:, 1, 1] = c[:, 1, 2] = c[:, 2, 1] = c[:, 2, 2] = 0.5 * self.E
        c[:, 3, 3] = np.where(dk > 0, self.H, self.E)
        return c


def closed_form(D: float, H: float, E: float = E) -> tuple[float, float]:
    """(zone width w, FWHM of the ε̇ excess) of the r → ∞ bar (module docstring)."""
    a = abs(H)
    k, ell = math.sqrt(a / D), math.sqrt(D / E)
    w = 2.0 / k * (math.pi - math.atan(math.sqrt(a / E)))
    big = -1.0 / (a * math.cos(0.5 * k * w))                   # A for Ṡ = −1

    def excess(y):
        y = abs(y)
        if y < 0.5 * w:
            return 1.0 / a + 1.0 / E + big * math.cos(k * y)
        return math.exp(-(y - 0.5 * w) / ell) / E

    half = 0.5 * excess(0.0)
    y_half = brentq(lambda y: excess(y) - half, 0.0, 0.5 * w + 20 * ell)
    return w, 2.0 * y_half


def profile_fwhm(y: np.ndarray, f: np.ndarray) -> float:
    """FWHM of a single-peaked profile f(y) (sorted y), linearly interpolated at half the
    peak over the far field (the profile's median)."""
    return half_max_width(y, f - np.median(f))


def half_max_width(y: np.ndarray, g: np.ndarray) -> float:
    """Width of the single peak of g(y) (sorted y) at half its height above 0, each flank
    linearly interpolated (the profile's ends where it does not fall to half)."""
    j = int(np.argmax(g))
    half = 0.5 * g[j]
    lo = j
    while lo > 0 and g[lo - 1] >= half:
        lo -= 1
    hi = j
    while hi < len(g) - 1 and g[hi + 1] >= half:
        hi += 1
    y_lo = np.interp(half, [g[lo - 1], g[lo]], [y[lo - 1], y[lo]]) if lo > 0 else y[0]
    y_hi = np.interp(half, [g[hi + 1], g[hi]], [y[hi + 1], y[hi]]) if hi < len(g) - 1 else y[-1]
    return float(y_hi - y_lo)


def run_bar(ny: int, D: float, r: float | None, H: float = -50.0, strain: float = 0.0025,
            height: float = 2.0, step: float = 5e-5) -> dict:
    """Run the bar; return the axial profile of the post-peak ε_yy increment (y, de), its
    FWHM, the load curve (axial strain, s at the top), the peak row and the seconds."""
    mesh = rectangle_mesh(height / ny, height, 1, ny)
    labels = np.full(ny, "strong", dtype=object)
    labels[ny // 2] = "weak"
    law = BarSoftening(E, H, S_PEAK)
    sg = None if r is None else SecondGradient(mesh, D, r)
    sim = BiaxialSimulation(mesh, labels, law, SIG0, "smooth", TangentPolicy("exact"),
                            NewtonOptions(ED=None, EF=1e-9, max_iterations=30),
                            StepController(step, step / 64, step), sg)
    rows = [sim.initial_record()]
    t0 = time.perf_counter()
    status, cause = sim.run(strain * height, rows.append)
    wall = time.perf_counter() - t0
    ea = np.array([r_.scalars["axial_strain"] for r_ in rows])
    q = np.array([r_.scalars["q_over_p"] for r_ in rows])
    peak = int(np.argmax(q))
    # ε_yy at the Gauss points from the displacement (reference gradient: small strain)
    from femdem_cli.fem.assembly import kinematics, step_geometry
    geo = step_geometry(mesh.nodes, mesh.elements)

    def eyy(u):
        return kinematics(geo, u[mesh.elements]).h[..., 1, 1].reshape(-1)

    # the rate profile of the steady post-peak: from the row where the load has fallen half-way
    # (the zone's nucleation from the weak row is over) to the end
    q_half = 0.5 * (q[peak] + q[-1])
    start = peak + int(np.argmax(q[peak:] <= q_half))
    de = -(eyy(rows[-1].displacement) - eyy(rows[start].displacement))
    y = gauss_point_coordinates(mesh)[:, 1]
    order = np.argsort(y, kind="stable")
    ys, ds = y[order], de[order]
    # the two Gauss points of one height are averaged (x does not matter in the bar)
    yu = ys[::2]
    du = 0.5 * (ds[::2] + ds[1::2])
    return {"status": status, "cause": cause, "y": yu, "de": du,
            "fwhm": profile_fwhm(yu, du), "ea": ea, "q": q, "peak": peak, "wall": wall,
            "steps": len(rows) - 1}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ny", type=int, nargs="+", default=[80])
    ap.add_argument("--D", type=float, default=0.2)
    ap.add_argument("--H", type=float, default=-50.0)
    ap.add_argument("--r-over-E", type=float, nargs="+", default=[10.0])
    a = ap.parse_args(argv)
    w, fwhm = closed_form(a.D, a.H)
    print(f"closed form (r -> inf): zone {w:.4f}, FWHM {fwhm:.4f}, "
          f"pi sqrt(D/|H|) = {math.pi * math.sqrt(a.D / abs(a.H)):.4f}")
    for ny in a.ny:
        for ro in a.r_over_E:
            res = run_bar(ny, a.D, ro * E, a.H)
            print(f"ny {ny:4d} r/E {ro:6g}: {res['status']} FWHM {res['fwhm']:.4f} "
                  f"({100 * (res['fwhm'] / fwhm - 1):+.1f} %), q_end {res['q'][-1]:.4f}, "
                  f"{res['steps']} steps, {res['wall']:.1f} s")


if __name__ == "__main__":
    main()
