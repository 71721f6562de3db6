"""The assembled stiffness is the derivative of the assembled residual (central differences),
with the material, geometric and follower-pressure terms each checked."""

import numpy as np
import pytest

from femdem_cli.fem.assembly import Assembler
from femdem_cli.fem.boundary import biaxial_bc
from femdem_cli.fem.follower import follower_residual, follower_stiffness
from femdem_cli.fem.material import numerical_tangent
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean

from .conftest import ConstantStress, distorted

# Central differences with step 1e-6 on O(1) displacements: truncation ~1e-12·|R'''|, round-off
# ~1e-16/1e-6 = 1e-10 relative; 1e-6 (the acceptance criterion) leaves a wide margin, while a
# missing or sign-flipped term gives errors of 1e-2..1.
EPS = 1e-6
TOL = 1e-6


def setup(law, pressure, seed=1):
    """A step from a deformed, distorted committed configuration with a random iterate."""
    rng = np.random.default_rng(seed)
    m = distorted(rectangle_mesh(1.0, 2.0, 2, 3), 0.3, seed=seed)
    asm = Assembler(m, biaxial_bc(m).fixed, pressure)
    state = law.initial_state(np.zeros(m.n_gauss), 1.3)
    u_n = 0.03 * rng.standard_normal((m.n_nodes, 2))
    state = law.evaluate(state, asm.kinematics(asm.geometry(m.nodes), u_n).h.reshape(-1, 2, 2)).state
    geo = asm.geometry(m.nodes + u_n)
    du = 0.02 * rng.standard_normal((m.n_nodes, 2))
    return m, asm, state, geo, du


def residual(asm, law, state, geo, v):
    kin = asm.kinematics(geo, v.reshape(-1, 2))
    ev = law.evaluate(state, kin.h.reshape(-1, 2, 2))
    return asm.residual(geo, kin, ev.stress.reshape(-1, 4, 2, 2), v.reshape(-1, 2))


def compare(law, pressure):
    m, asm, state, geo, du = setup(law, pressure)
    kin = asm.kinematics(geo, du)
    h = kin.h.reshape(-1, 2, 2)
    trial = law.evaluate(state, h)
    ke = asm.element_matrices(kin, trial.stress.reshape(-1, 4, 2, 2),
                              law.tangent(state, trial).reshape(-1, 4, 4, 4))
    k = asm.full_matrix(ke).toarray()
    v = du.ravel()
    kfd = np.column_stack([(residual(asm, law, state, geo, v + EPS * e)
                            - residual(asm, law, state, geo, v - EPS * e)) / (2 * EPS)
                           for e in np.eye(len(v))])
    # the free-dof block, the one Newton factorises, and the matvec used by the predictor
    kff = asm.free_matrix(ke).toarray()
    assert np.allclose(kff, k[np.ix_(asm.free, asm.free)], rtol=0, atol=1e-12 * np.abs(k).max())
    w = np.random.default_rng(0).standard_normal(len(v))
    assert np.allclose(asm.matvec(ke, w), k @ w, atol=1e-12 * np.abs(k).max() * len(v))
    kp = asm.full_matrix(np.zeros_like(ke)).toarray()          # the pressure stiffness alone
    return np.linalg.norm(k - kfd) / np.linalg.norm(k), k, kp


def test_full_stiffness_neo_hookean_with_follower():
    err, k, kp = compare(NeoHookean(50.0, 0.3), pressure=1.3)
    assert err < TOL
    # hyperelastic: the internal part is the Hessian of a potential, hence symmetric; the
    # follower load is not conservative and carries all the asymmetry
    kint = k - kp
    assert np.abs(kint - kint.T).max() < 1e-10 * np.abs(k).max()
    assert np.abs(kp - kp.T).max() > 0.5


def test_full_stiffness_linear_elastic_with_follower():
    err, _, _ = compare(LinearElastic(50.0, 0.25), pressure=2.0)
    assert err < TOL


def test_geometric_terms_alone():
    # constant stress, C = 0, no pressure: K is purely the two geometric terms
    s = np.array([[-1.7, 0.4], [0.3, -0.6]])                  # unsymmetric on purpose
    err, k, _ = compare(ConstantStress(s), pressure=0.0)
    assert err < TOL and np.abs(k).max() > 0.1


def test_follower_term_alone():
    # zero stress: only the pressure load stiffness remains
    err, k, _ = compare(ConstantStress(np.zeros((2, 2))), pressure=3.0)
    assert err < TOL and np.abs(k).max() > 0.1


def test_follower_resultant_on_straight_and_curved_edges():
    # a straight vertical edge of length L under p: force p·L inward, split 1/6, 2/3, 1/6
    x = np.array([[1.0, 0.0], [1.0, 0.5], [1.0, 1.0]])
    r = follower_residual(x, np.array([[0, 1, 2]]), 2.0)[0]
    assert np.allclose(r, [[1 / 3, 0], [4 / 3, 0], [1 / 3, 0]], atol=1e-15)   # R = −f_ext
    # any closed boundary under uniform pressure has zero resultant, even when curved
    t = np.linspace(0, 2 * np.pi, 13)[:-1]
    ring = np.column_stack([np.cos(t), 1.3 * np.sin(t)])
    edges = np.array([[2 * i, 2 * i + 1, (2 * i + 2) % 12] for i in range(6)])
    assert np.abs(follower_residual(ring, edges, 1.0).reshape(-1, 2).sum(0)).max() < 1e-14
    assert follower_stiffness(1, 1.0).shape == (1, 6, 6)


@pytest.mark.parametrize("law", [NeoHookean(80.0, 0.35), LinearElastic(80.0, 0.35)])
def test_material_operator_matches_finite_difference(law, rng):
    st = law.initial_state(np.zeros(6), 1.0)
    st = law.evaluate(st, 0.1 * rng.standard_normal((6, 2, 2))).state
    h = 0.05 * rng.standard_normal((6, 2, 2))
    c, cfd = law.tangent(st, law.evaluate(st, h)), numerical_tangent(law, st, h)
    assert np.abs(c - cfd).max() < 1e-7 * np.abs(c).max()
