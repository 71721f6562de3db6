"""The step's secant operator that Rice's indicator reads (fem/measures.py)."""

import numpy as np

from femdem_cli.fem import measures
from femdem_cli.fem.materials_elastic import isotropic_operator, lame

C_EL = isotropic_operator(*lame(100.0, 0.25))          # (4, 4), elliptic


def _shear_path(n):
    """Axial compression with lateral extension (a biaxial test's deviatoric path), (n, 2, 2)."""
    h = np.zeros((n, 2, 2))
    h[:, 1, 1], h[:, 0, 0] = -1e-3, 0.5e-3
    return h


def test_secant_reproduces_the_step_and_keeps_the_base_across_it():
    rng = np.random.default_rng(3)
    C = np.repeat(C_EL[None], 5, 0) + rng.normal(0, 5, (5, 4, 4))
    h = rng.normal(0, 1e-3, (5, 2, 2))
    dsig = rng.normal(0, 0.1, (5, 2, 2))
    S = measures.secant_operator(C, h, dsig, floor=0.0)
    hv = h.reshape(5, 4)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", S, hv), dsig.reshape(5, 4), rtol=1e-12)
    ev = (0.5 * (h + np.swapaxes(h, 1, 2))).reshape(5, 4)
    v = rng.normal(size=(5, 4))
    v -= (np.einsum("ni,ni->n", v, ev) / np.einsum("ni,ni->n", ev, ev))[:, None] * ev  # ⊥ sym h
    w = np.zeros((5, 2, 2))
    w[:, 0, 1], w[:, 1, 0] = 1.0, -1.0                                              # rotations
    for d in (v, w.reshape(5, 4)):
        np.testing.assert_allclose(np.einsum("nij,nj->ni", S, d), np.einsum("nij,nj->ni", C, d),
                                   rtol=1e-10, atol=1e-12)


def test_an_objective_base_stays_blind_to_rotation():
    """The isotropic operator gives a rigid rotation no stress; so must its correction along a
    step that rotates as much as it strains."""
    h = _shear_path(1)
    h[0, 0, 1], h[0, 1, 0] = 1e-3, -1e-3
    dsig = -0.3 * np.einsum("ij,nj->ni", C_EL, h.reshape(1, 4)).reshape(1, 2, 2)
    S = measures.secant_operator(C_EL[None], h, dsig)
    w = np.array([0.0, 1.0, -1.0, 0.0])
    assert np.allclose(C_EL @ w, 0.0) and np.allclose(S[0] @ w, 0.0)


def test_elastic_step_leaves_the_indicator_unchanged():
    C = np.repeat(C_EL[None], 3, 0)
    h = _shear_path(3)
    dsig = np.einsum("ij,nj->ni", C_EL, h.reshape(3, 4)).reshape(3, 2, 2)
    np.testing.assert_allclose(measures.localisation(measures.secant_operator(C, h, dsig)),
                               measures.localisation(C), rtol=1e-12)


def test_softening_step_loses_ellipticity_and_hardening_does_not():
    """The same elastic base: a step whose stress falls along its own path (softening) must
    flag loss of ellipticity, one that stiffens along it must not."""
    C = np.repeat(C_EL[None], 2, 0)
    h = _shear_path(2)
    elastic = np.einsum("ij,nj->ni", C_EL, h.reshape(2, 4))
    dsig = np.stack([-0.2 * elastic[0], 0.5 * elastic[1]]).reshape(2, 2, 2)
    loc = measures.localisation(measures.secant_operator(C, h, dsig))
    assert loc[0] <= 0.0 < loc[1]
    assert measures.localisation(C).min() > 0


def test_hardly_strained_points_keep_the_base_operator():
    """An unloading point whose increment is a tenth of the others' keeps C: its Δσ/‖sym h‖
    would be noise amplified."""
    C = np.repeat(C_EL[None], 4, 0)
    h = _shear_path(4)
    h[3] *= 0.1
    dsig = -np.einsum("ij,nj->ni", C_EL, h.reshape(4, 4)).reshape(4, 2, 2)   # all softening
    S = measures.secant_operator(C, h, dsig)
    np.testing.assert_array_equal(S[3], C[3])
    assert np.all(measures.localisation(S[:3]) <= 0.0)


def test_the_indicator_is_bitwise_the_einsum_of_its_definition():
    """min_θ det(n_j C_ijkl n_l): the same bits as the einsum the shipped results were made
    with, over random operators of every scale and sizes across the chunks of 128 points."""
    rng = np.random.default_rng(11)
    for n in (1, 3, 127, 128, 129, 300):
        C = rng.standard_normal((n, 4, 4)) * 10.0 ** rng.uniform(-4, 4, (n, 1, 1))
        a = np.einsum("tj,nijkl,tl->ntik", measures._NORMALS, C.reshape(-1, 2, 2, 2, 2),
                      measures._NORMALS)
        ref = (a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]).min(axis=1)
        np.testing.assert_array_equal(measures.localisation(C), ref)


def test_an_isotropic_operator_gives_mu_times_the_p_wave_modulus():
    """A_ik = μ δ_ik + (λ + μ) n_i n_k for every n: det A = μ (λ + 2μ) at every angle."""
    lam, mu = lame(100.0, 0.25)
    np.testing.assert_allclose(measures.localisation(C_EL[None]), mu * (lam + 2 * mu),
                               rtol=1e-12)
