"""The second-gradient regularisation (fem/second_gradient.py): its energy, force and condensed
operator on small meshes, the explicit time-step bound with it, both schemes under it, and the
config's bad values."""

import numpy as np
import pytest
import scipy.linalg as sla

from femdem_cli.fem.explicit import ExplicitOptions, ExplicitSimulation
from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy
from femdem_cli.fem.second_gradient import SecondGradient

from tests.fem.conftest import distorted

E, NU, SIG0 = 100.0, 0.3, 1.0


def smooth_field(x):
    """A non-affine displacement (nn, 2) of the reference positions x (nn, 2)."""
    return 0.01 * np.column_stack([np.sin(np.pi * x[:, 0]) * np.cos(0.5 * np.pi * x[:, 1]),
                                   np.cos(np.pi * x[:, 0]) * x[:, 1] ** 2])


def condensed(sg):
    """K_sg (2 nn, 2 nn) column by column (small meshes only)."""
    n = 2 * sg.mesh.n_nodes
    return np.column_stack([sg.condensed_matvec(e) for e in np.eye(n)])


def test_an_affine_displacement_costs_nothing():
    """v = ∇u exactly for an affine u, so W = 0 and f = 0: homogeneous states are untouched,
    on a distorted mesh with curved edges too."""
    mesh = distorted(rectangle_mesh(1.0, 2.0, 3, 4), 0.3, seed=3)
    sg = SecondGradient(mesh, D=0.05, r=200.0)
    grad = np.array([[0.02, -0.03], [0.01, -0.04]])
    u = mesh.nodes @ grad.T + [0.3, -0.1]
    v = sg.relaxed_gradient(u)
    assert np.abs(v - grad.reshape(4)).max() < 1e-13
    # W and f are differences of terms of order r |u|² A and r |u| (the translation included):
    # round-off against those
    area = mesh.width * mesh.height
    assert abs(sg.energy(u)) < 1e-13 * sg.r * np.max(u ** 2) * area
    assert np.abs(sg.force(u)).max() < 1e-13 * sg.r * np.abs(u).max()
    assert np.abs(sg.gauss_fields(u)["gp_sg_misfit"]).max() < 1e-13


def test_the_force_is_the_derivative_of_the_energy():
    """f = ∂W/∂u at v = v(u) (the envelope theorem: ∂W/∂v = 0 there), against central
    differences of W along random directions; W is quadratic, so the difference is exact up
    to round-off."""
    mesh = distorted(rectangle_mesh(1.0, 2.0, 2, 3), 0.2, seed=1)
    sg = SecondGradient(mesh, D=0.02, r=50.0)
    rng = np.random.default_rng(0)
    u = smooth_field(mesh.nodes) + 0.002 * rng.normal(size=mesh.nodes.shape)
    f = sg.force(u)
    for _ in range(3):
        du = rng.normal(size=u.shape)
        eps = 1e-5
        fd = (sg.energy(u + eps * du) - sg.energy(u - eps * du)) / (2 * eps)
        assert fd == pytest.approx(float(np.sum(f * du)), rel=1e-7)


def test_the_condensed_operator_is_symmetric_positive_semidefinite_with_the_affine_null_space():
    mesh = rectangle_mesh(1.0, 2.0, 2, 3)
    sg = SecondGradient(mesh, D=0.01, r=100.0)
    k = condensed(sg)
    scale = np.abs(k).max()
    assert np.abs(k - k.T).max() < 1e-12 * scale
    lam = sla.eigvalsh(0.5 * (k + k.T))
    assert lam.min() > -1e-12 * scale
    # six affine fields (2 translations + 4 gradients) cost nothing, and nothing else does
    assert np.sum(lam < 1e-10 * scale) == 6
    # W = ½ uᵀ K u
    u = smooth_field(mesh.nodes).reshape(-1)
    assert 0.5 * u @ k @ u == pytest.approx(sg.energy(u.reshape(-1, 2)), rel=1e-10)


def test_the_constraint_tightens_as_the_penalty_grows():
    """As r grows, v tends to the best Q4 fit of ∇u (the L2 projection: v at D = 0), with an
    error falling as 1/r once r dominates D/h² (here D/h² = 0.16): v − ∇u = (D/r) Δv in the
    continuum. |v − ∇u| itself tends to the projection's error, which no penalty removes
    (∇u of a Q8 field is quadratic) and which falls with h."""
    mesh = rectangle_mesh(1.0, 2.0, 4, 8)
    u = smooth_field(mesh.nodes)
    best = SecondGradient(mesh, D=0.0, r=1.0).relaxed_gradient(u)
    err = np.array([np.linalg.norm(SecondGradient(mesh, D=0.01, r=r).relaxed_gradient(u) - best)
                    for r in (10.0, 100.0, 1000.0, 10000.0)])
    ratios = err[:-1] / err[1:]
    # measured 9.05, 9.89, 9.99: the 1/r law, approached as D/(r h²) falls
    assert np.all(ratios > 8.5) and np.all(ratios < 10.0 + 1e-6)
    assert ratios[-1] > 9.9
    floor = np.sqrt(np.mean(SecondGradient(mesh, 0.0, 1.0).gauss_fields(u)["gp_sg_misfit"] ** 2))
    tight = np.sqrt(np.mean(SecondGradient(mesh, 0.01, 1e4).gauss_fields(u)["gp_sg_misfit"] ** 2))
    assert tight == pytest.approx(floor, rel=1e-3)


def explicit_sim(sg_args=None, **opts):
    mesh = rectangle_mesh(1.0, 2.0, 2, 4)
    labels = np.full(mesh.n_elements, "A", dtype=object)
    sg = None if sg_args is None else SecondGradient(mesh, *sg_args)
    return ExplicitSimulation(mesh, labels, LinearElastic(E, NU), SIG0, "rough",
                              ExplicitOptions(**opts), sg)


def test_the_explicit_time_step_bounds_the_lumped_system_with_the_second_gradient():
    """dt from ω²_law + λ_max(M⁻¹ K_sg) is below the exact 2/ω_max of the assembled lumped
    system (law + second gradient) and close to it. The penalty, not D, sets it: the mesh's
    highest modes have a ∇u that no Q4 v follows, so r acts on them whole (measured: dt
    0.00376 at r = 1000 for D = 0.01 and for D = 1 alike; 0.0113 without; dt ∝ 1/√r once
    r ≫ E)."""
    from femdem_cli.fem.assembly import Assembler, element_stiffness, kinematics, step_geometry

    dts = {}
    for D, r in ((0.01, 1000.0), (1.0, 1000.0), (1.0, 10000.0)):
        sim = explicit_sim((D, r), safety=1.0, damping=0.0)
        sim.initial_record()
        p = sim.problem
        ne = sim.mesh.n_elements
        geo = step_geometry(p.mesh.nodes, sim.mesh.elements)
        c = np.broadcast_to(LinearElastic(E, NU).tangent({"stress": np.zeros((1, 2, 2))})[0],
                            (ne, 4, 4, 4))
        ke = element_stiffness(np.zeros((ne, 4, 2, 2)), np.ascontiguousarray(c),
                               kinematics(geo, np.zeros((ne, 8, 2))))
        k = Assembler(sim.mesh, p.bc.fixed, SIG0).full_matrix(ke).toarray() + condensed(p.sg)
        kf = 0.5 * (k + k.T)[np.ix_(p.free, p.free)]
        w2 = sla.eigvalsh(kf, np.diag(1.0 / p.inv_m[p.free])).max()
        dt_exact = 2.0 / np.sqrt(w2)
        assert dt_exact / 1.5 < sim.state.dt <= dt_exact * (1 + 1e-9), D
        dts[D, r] = sim.state.dt
    plain = explicit_sim(safety=1.0, damping=0.0)
    plain.initial_record()
    assert dts[1.0, 1000.0] < 0.4 * plain.state.dt
    assert dts[0.01, 1000.0] == pytest.approx(dts[1.0, 1000.0], rel=1e-2)
    # 10 × r: dt / √10 (to the share of E, 100, in ω²)
    assert dts[1.0, 10000.0] / dts[1.0, 1000.0] == pytest.approx(10 ** -0.5, rel=0.07)


def _unstable(safety):
    sim = explicit_sim((1.0, 1000.0), transit_strain=1e-3, row_every=1e-3, safety=safety,
                       damping=0.0)
    rows = [sim.initial_record()]
    return sim.run(0.004 * sim.mesh.height, rows.append)[0] == "unstable"


def test_the_explicit_scheme_is_stable_below_its_bound_and_not_above():
    """With the second gradient setting the time step (r = 1000 = 10 E here: the law's bound
    alone would allow a step 3 times longer), a safety of 0.95 runs and 1.1 trips the guard:
    the bound includes the added stiffness, and tightly (the limit measured by bisection:
    1.02)."""
    assert not _unstable(0.95)
    assert _unstable(1.1)


def implicit_sim(sg_args, mesh=None):
    mesh = mesh or rectangle_mesh(1.0, 2.0, 2, 4)
    sg = None if sg_args is None else SecondGradient(mesh, *sg_args)
    return BiaxialSimulation(mesh, np.full(mesh.n_elements, "A", dtype=object),
                             LinearElastic(E, NU), SIG0, "rough", TangentPolicy("exact"),
                             NewtonOptions(ED=1e-12, EF=1e-10, max_iterations=10),
                             StepController(1e-3, 1e-4, 1e-3), sg)


def test_newton_with_the_second_gradient_converges_quadratically_and_balances_its_force():
    """The added terms are quadratic and solved with u (the (u, v) block system), so with an
    exact law Newton converges as fast as without; the converged residual includes the
    second-gradient force: the free dofs balance to the tolerance, and the rough platens'
    barrelling (a strain gradient) costs energy, so the reaction is stiffer."""
    plain, reg = implicit_sim(None), implicit_sim((0.05, 1000.0))
    rows = {}
    for name, sim in (("plain", plain), ("reg", reg)):
        rows[name] = [sim.initial_record()]
        assert sim.run(0.004 * sim.mesh.height, rows[name].append)[0] == "completed"
    its = [r.scalars["iterations"] for r in rows["reg"][1:]]
    assert max(its) <= max(r.scalars["iterations"] for r in rows["plain"][1:]) + 1
    assert rows["reg"][-1].scalars["EF"] <= 1e-10
    assert rows["reg"][-1].scalars["q_over_p"] > rows["plain"][-1].scalars["q_over_p"]
    ex = rows["reg"][-1].extra
    assert ex["gp_sg_v"].shape == (32, 2, 2) and ex["gp_sg_tau"].shape == (32, 2, 2, 2)
    assert np.abs(ex["gp_sg_tau"]).max() > 0


def test_implicit_and_explicit_agree_with_the_second_gradient():
    """The same regularised problem by both schemes: the explicit run at a slow rate reaches
    the implicit (static) answer (the rate's residue, as in tests/fem/test_explicit.py)."""
    sg_args = (0.05, 1000.0)
    imp = implicit_sim(sg_args)
    rows = [imp.initial_record()]
    imp.run(0.004 * imp.mesh.height, rows.append)
    ex = explicit_sim(sg_args, transit_strain=2e-4, row_every=2e-3)
    erows = [ex.initial_record()]
    assert ex.run(0.004 * ex.mesh.height, erows.append)[0] == "completed"
    q_i, q_e = rows[-1].scalars["q_over_p"], erows[-1].scalars["q_over_p"]
    assert q_e == pytest.approx(q_i, rel=2e-3)
    assert np.abs(erows[-1].displacement - rows[-1].displacement).max() \
        < 2e-3 * np.abs(rows[-1].displacement).max()
