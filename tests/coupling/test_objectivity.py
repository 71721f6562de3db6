"""Objectivity of every Gauss-point law under large rigid rotations.

σ(QΔF) = Q σ(ΔF) Qᵀ for the hyperelastic and the DEM laws; the small-strain linear law is not
objective by design (docs/fem.md): a skew h leaves its σ unchanged, which is what it is tested
for (replacing sym(h) by h in it must fail here).
"""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.coupling.frames import operator_to_global, polar, to_rev_frame
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.fem.neo_hookean import NeoHookean

ANGLES = (0.3, 1.0, 2.5)          # rad: up to 143 degrees
H = np.array([[2e-4, 1e-4], [-3e-4, -1e-3]])  # a general (non-symmetric) step


def rot(t: float) -> np.ndarray:
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def rotated(h: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The h of the step ΔF' = Q ΔF."""
    return q @ (np.eye(2) + h) - np.eye(2)


def test_polar_decomposition():
    rng = np.random.default_rng(1)
    F = np.eye(2) + 0.3 * rng.standard_normal((50, 2, 2))
    F = F[np.linalg.det(F) > 0]
    R, U = polar(F)
    assert np.allclose(R @ U, F, atol=1e-13)
    assert np.allclose(np.swapaxes(R, 1, 2) @ R, np.eye(2), atol=1e-14)
    assert np.allclose(U, np.swapaxes(U, 1, 2), atol=0)
    assert (np.linalg.eigvalsh(U) > 0).all()


def test_rev_frame_strain_is_the_stretch_alone():
    q = rot(1.0)
    h_r, r = to_rev_frame(np.array([rotated(H, q)]), np.eye(2)[None])
    h_r0, r0 = to_rev_frame(H[None], np.eye(2)[None])
    assert np.allclose(h_r, h_r0, atol=1e-15)
    assert np.allclose(r, q @ r0, atol=1e-15)
    # small steps: the stretch is sym(h) to second order
    assert np.abs(h_r0[0] - 0.5 * (H + H.T)).max() < 2 * np.abs(H).max() ** 2


def test_operator_to_global_matches_finite_differences_of_the_frame_map():
    """C of the co-rotational map σ(h) = R(h) (σ_r + C_r:(U(h) − I)) R(h)ᵀ about a rotated,
    prestressed state, against central differences of that map."""
    rng = np.random.default_rng(2)
    c_r = rng.standard_normal((1, 4, 4)) * 100
    c_r = 0.5 * (c_r + c_r[:, :, [0, 2, 1, 3]])   # acts on the symmetric stretch only
    sig_r = np.array([[[-1.0, 0.1], [0.1, -0.7]]])
    r_n = rot(0.7)[None]

    def sigma(h):
        h_r, r1 = to_rev_frame(h[None], r_n)
        s = sig_r + (c_r @ h_r.reshape(1, 4, 1)).reshape(1, 2, 2)
        return (r1 @ s @ np.swapaxes(r1, 1, 2))[0]

    eps = 1e-7
    fd = np.empty((4, 4))
    for kl in range(4):
        e = np.zeros((2, 2))
        e.flat[kl] = eps
        fd[:, kl] = ((sigma(e) - sigma(-e)) / (2 * eps)).ravel()
    assert np.allclose(operator_to_global(c_r, sig_r, r_n)[0], fd, atol=1e-6 * np.abs(fd).max())


def test_linear_law_skew_h_leaves_stress_unchanged():
    law = LinearElastic(400.0, 0.2)
    st = law.initial_state(np.array(["a"]), 1.0)
    w = np.array([[[0.0, -0.01], [0.01, 0.0]]])
    assert np.array_equal(law.evaluate(st, w).stress, st["stress"])


@pytest.mark.parametrize("theta", ANGLES)
def test_neo_hookean_is_objective(theta):
    law = NeoHookean(400.0, 0.2)
    st = law.initial_state(np.array(["a"]), 1.0)
    q = rot(theta)
    s = law.evaluate(st, H[None]).stress[0]
    s_q = law.evaluate(st, rotated(H, q)[None]).stress[0]
    assert np.allclose(s_q, q @ s @ q.T, atol=1e-12)


def test_dem_law_is_objective(selected):
    """Measured: 4e-13 P at 2.5 rad — round-off of the polar split carried through the REV
    call; 1e-9 P leaves three decades for another compiler and still catches any rotation
    that reaches the REV (a 1e-3 rotation of the prestress is 1e-3 P)."""
    from femdem_cli.coupling.executors import make_executor
    from femdem_cli.coupling.rev_law import DemLaw
    from femdem_cli.dem.rev import PointParams
    from femdem_cli.io.revs_file import load_revs

    labels = ["CN-A", "RS-A"]
    loaded = load_revs(selected, labels)
    pt = PointParams(IN=1e-3, LE=1, min_iterations=500, max_iterations=20000)
    law = DemLaw({n: s for n, s, _, _ in loaded}, {n: a["stress"] for n, _, _, a in loaded},
                 {n: a["cn"] for n, _, _, a in loaded},
                 lambda st: make_executor("serial", st, loaded[0][2], pt))
    st = law.initial_state(np.array(labels, dtype=object), 1.0)
    hs = np.stack([H, H])
    s = law.evaluate(st, hs).stress
    assert np.abs(s - st["stress"]).max() > 1e-3        # the step does load the REVs
    for theta in ANGLES:
        q = rot(theta)
        ev = law.evaluate(st, np.stack([rotated(H, q)] * 2))
        assert not ev.failed.any()
        assert np.abs(ev.stress - q @ s @ q.T).max() < 1e-9
    law.close()
