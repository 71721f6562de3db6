"""The explicit scheme with the verification laws: lumped mass, patch test, convergence to the
static answer as the loading rate falls, and the stability guard (SPEC §7b)."""

import math

import numpy as np
import pytest

from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem import explicit as explicit_module
from femdem_cli.fem.explicit import ExplicitOptions, ExplicitSimulation, frame, from_checkpoint
from femdem_cli.fem.lumped_mass import element_masses, nodal_masses
from femdem_cli.fem.materials_elastic import LinearElastic, lame
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy

from tests.fem.conftest import distorted

E, NU, SIG0 = 100.0, 0.3, 1.0


def explicit(law, mesh=None, **opts):
    mesh = mesh or rectangle_mesh(1.0, 2.0, 2, 4)
    labels = np.full(mesh.n_elements, "A", dtype=object)
    return ExplicitSimulation(mesh, labels, law, SIG0, options=ExplicitOptions(**opts))


def run_rows(sim, strain):
    rows = [sim.initial_record()]
    status = sim.run(strain * sim.mesh.height, rows.append)
    return status, rows


def test_hrz_masses_are_positive_and_add_up():
    mesh = distorted(rectangle_mesh(1.0, 2.0, 3, 5), 0.3, seed=2)
    me = element_masses(mesh.nodes, mesh.elements, 2.5)
    assert (me > 0).all()
    # each element's masses add up to its mass (density x area, 2 x 2 Gauss is exact for it)
    from femdem_cli.fem.assembly import step_geometry
    area_e = step_geometry(mesh.nodes, mesh.elements).dv_n.sum(axis=1)
    assert np.allclose(me.sum(axis=1), 2.5 * area_e, rtol=1e-12)
    assert nodal_masses(mesh, 1.0).sum() == pytest.approx(mesh.width * mesh.height, rel=1e-12)
    # on an undistorted square element: corners 3/76, mid-sides 16/76 of its mass (HRZ's
    # known values for Q8)
    sq = element_masses(rectangle_mesh(1.0, 1.0, 1, 1).nodes, rectangle_mesh(1.0, 1.0, 1, 1).elements, 1.0)
    assert np.allclose(sq[0, :4], 3 / 76) and np.allclose(sq[0, 4:], 16 / 76)


def test_patch_homogeneous_state_stays_homogeneous():
    """On a distorted mesh the explicit scheme keeps a homogeneous biaxial state homogeneous
    (the Q8 patch test of the central-difference scheme): the lateral stress stays σ0 at every
    Gauss point and the axial stress is uniform."""
    mesh = distorted(rectangle_mesh(1.0, 2.0, 2, 4), 0.2, seed=1)
    status, rows = run_rows(explicit(LinearElastic(E, NU), mesh, transit_strain=1e-4,
                                     row_every=2e-3), 0.004)
    assert status == ("completed", "")
    sig = rows[-1].gp_stress
    # dynamic residue of a slow load: a few 1e-4 of σ0 (the convergence test bounds its rate)
    assert np.abs(sig[:, 0, 0] + SIG0).max() < 2e-3
    assert np.ptp(sig[:, 1, 1]) < 2e-3 * abs(sig[:, 1, 1]).mean()
    assert np.abs(sig[:, 0, 1]).max() < 2e-3


def implicit_curve(law_factory, strain, mesh):
    sim = BiaxialSimulation(mesh, np.full(mesh.n_elements, "A", dtype=object), law_factory(),
                            SIG0, "smooth", TangentPolicy("exact"),
                            NewtonOptions(ED=1e-10, EF=1e-10, max_iterations=20),
                            StepController(2e-4, 1e-5, 2e-4))
    rows = [sim.initial_record()]
    assert sim.run(strain * mesh.height, rows.append)[0] == "completed"
    return (np.array([r.scalars["axial_strain"] for r in rows]),
            np.array([r.scalars["q_over_p"] for r in rows]))


@pytest.mark.parametrize("law_factory", [lambda: LinearElastic(E, NU), lambda: NeoHookean(E, NU)],
                         ids=["linear_elastic", "neo_hookean"])
def test_converges_to_the_static_answer_as_the_rate_falls(law_factory):
    mesh = rectangle_mesh(1.0, 2.0, 2, 4)
    strain = 0.01
    ea_i, q_i = implicit_curve(law_factory, strain, mesh)
    errors = []
    for rate in (1e-3, 3e-4, 1e-4):
        status, rows = run_rows(explicit(law_factory(), mesh, transit_strain=rate,
                                         row_every=5e-4), strain)
        assert status == ("completed", "")
        ea = np.array([r.scalars["axial_strain"] for r in rows])
        q = np.array([r.scalars["q_over_p"] for r in rows])
        errors.append(np.abs(q - np.interp(ea, ea_i, q_i)).max())
        # the row diagnostics report how quasi-static the answer was, and it was
        assert rows[-1].scalars["EF"] < 0.05 and rows[-1].scalars["kinetic_ratio"] < 0.01
    # each threefold cut of the rate cuts the error at least twofold
    assert errors[0] > 2 * errors[1] > 4 * errors[2], errors
    # at the slowest rate within 0.2 % of the peak stress of the curve (q/σ0 about 1.1)
    assert errors[2] < 2e-3 * q_i.max(), errors


def test_halving_the_rate_changes_little_at_a_slow_rate():
    mesh = rectangle_mesh(1.0, 2.0, 2, 4)
    curves = []
    for rate in (2e-4, 1e-4):
        status, rows = run_rows(explicit(LinearElastic(E, NU), mesh, transit_strain=rate,
                                         row_every=1e-3), 0.01)
        curves.append(np.array([r.scalars["q_over_p"] for r in rows]))
    assert np.abs(curves[0] - curves[1]).max() < 1e-2 * curves[1].max()


def test_a_verification_law_counts_every_point_it_advances():
    law = LinearElastic(E, NU)
    sim = explicit(law, transit_strain=1e-3)
    status, _ = run_rows(sim, 0.002)
    assert status == ("completed", "") and sim.state.macro_step > 0
    assert law.cost().calls == sim.mesh.n_gauss * sim.state.macro_step


def test_stability_guard_trips_above_the_time_step_bound():
    """safety 1.5: dt is 1.5 times the bound 2/ω_max of the (here exact) stiffness; the run
    must stop as unstable with its cause, not blow up silently; 0.9 runs."""
    status, _ = run_rows(explicit(LinearElastic(E, NU), safety=1.5, transit_strain=1e-3), 0.01)
    assert status[0] == "unstable"
    assert "kinetic energy" in status[1] or "non-finite" in status[1]
    status, rows = run_rows(explicit(LinearElastic(E, NU), safety=0.9, transit_strain=1e-3), 0.005)
    assert status == ("completed", "")


def test_time_step_matches_the_bound_of_the_lumped_system():
    """The element bound is an upper bound of ω_max of the assembled lumped system, and a
    close one (within a factor 1.5 here)."""
    import scipy.linalg as sla

    sim = explicit(LinearElastic(E, NU), safety=1.0)
    sim.initial_record()
    from femdem_cli.fem.assembly import element_stiffness, kinematics, step_geometry

    p = sim.problem
    geo = step_geometry(p.mesh.nodes + sim.state.u, sim.mesh.elements)
    ne = sim.mesh.n_elements
    c = np.broadcast_to(LinearElastic(E, NU).tangent({"stress": np.zeros((1, 2, 2))})[0],
                        (ne, 4, 4, 4))
    ke = element_stiffness(np.zeros((ne, 4, 2, 2)), np.ascontiguousarray(c),
                           kinematics(geo, np.zeros((ne, 8, 2))))
    from femdem_cli.fem.assembly import Assembler

    k = Assembler(sim.mesh, p.bc.fixed, SIG0).full_matrix(ke).toarray()
    free = p.free
    kf = 0.5 * (k + k.T)[np.ix_(free, free)]
    m = 1.0 / p.inv_m[free]
    w2 = sla.eigvalsh(kf, np.diag(m)).max()
    dt_exact = 2.0 / np.sqrt(w2)
    assert sim.state.dt <= dt_exact * (1 + 1e-9)
    assert sim.state.dt > dt_exact / 1.5


def test_the_fictitious_density_does_not_change_the_answer(monkeypatch):
    """ρ only rescales time when the rate is given as a transit strain (fem/explicit.py,
    "Mass"): a 4 × denser specimen gives the same rows up to rounding (the macro steps are
    the same, each dt twice as long)."""
    def rows_at(density):
        with monkeypatch.context() as m:
            m.setattr(explicit_module, "DENSITY", density)
            sim = explicit(LinearElastic(E, NU), transit_strain=1e-3, row_every=5e-4)
            status, rows = run_rows(sim, 0.003)
        assert status == ("completed", "")
        return sim, rows

    light, a = rows_at(1.0)
    heavy, b = rows_at(4.0)
    assert [r.scalars["macro_steps"] for r in a] == [r.scalars["macro_steps"] for r in b]
    assert heavy.state.dt == pytest.approx(2 * light.state.dt, rel=1e-12)
    for ra, rb in zip(a, b):
        np.testing.assert_allclose(rb.gp_stress, ra.gp_stress, rtol=1e-9, atol=1e-12)
        assert rb.scalars["q_over_p"] == pytest.approx(ra.scalars["q_over_p"], rel=1e-9)


def test_the_checkpoint_is_the_whole_state_record():
    """Every field of the state record goes into the checkpoint and comes back bitwise, so a
    field added to ExplicitState cannot be forgotten by the checkpoint."""
    import dataclasses

    law = NeoHookean(E, NU)
    sim = explicit(law, transit_strain=1e-3, row_every=5e-4)
    run_rows(sim, 0.002)
    back = from_checkpoint(sim.checkpoint(), law)
    for f in dataclasses.fields(sim.state):
        a, b = getattr(sim.state, f.name), getattr(back, f.name)
        if f.name == "law_state":
            assert a.keys() == b.keys()
            for k in a:
                assert np.array_equal(a[k], b[k]), k
        else:
            assert np.array_equal(a, b, equal_nan=True), f.name


def test_compiled_step_work_matches_the_assembly_reference():
    """explicit_kernels (geometry, residual with the follower load, step gradients) against
    assembly.py's einsum formulas on a distorted, deformed mesh."""
    from femdem_cli.fem.assembly import Assembler, kinematics, step_geometry
    from femdem_cli.fem.boundary import biaxial_bc

    mesh = distorted(rectangle_mesh(1.0, 2.0, 3, 4), 0.3, seed=5)
    rng = np.random.default_rng(0)
    x = mesh.nodes + 0.01 * rng.standard_normal(mesh.nodes.shape)
    sig = rng.standard_normal((mesh.n_elements, 4, 2, 2))
    du = 1e-3 * rng.standard_normal(mesh.nodes.shape)
    sim = explicit(LinearElastic(E, NU), mesh)
    fr = frame(sim.problem, x - mesh.nodes, sig.reshape(-1, 2, 2))
    r, area = fr.r, fr.area
    geo = step_geometry(x, mesh.elements)
    kin = kinematics(geo, np.zeros((mesh.n_elements, 8, 2)))
    asm = Assembler(mesh, biaxial_bc(mesh).fixed, SIG0)
    r_ref = asm.residual(geo, kin, sig, np.zeros_like(x))
    assert np.allclose(r, r_ref, rtol=0, atol=1e-13 * np.abs(r_ref).max())
    assert area == pytest.approx(geo.dv_n.sum(), rel=1e-13)
    from femdem_cli.fem import explicit_kernels as kern

    h = np.zeros((mesh.n_gauss, 2, 2))
    kern.step_gradients(du, fr.grad, sim.problem.elements, h)
    h_ref = kinematics(geo, du[mesh.elements]).h.reshape(-1, 2, 2)
    assert np.allclose(h, h_ref, rtol=0, atol=1e-15)


def test_both_platens_moving_give_the_same_homogeneous_answer():
    """Each platen at V/2 toward the other: the same q/σ0 over the platens' approach as the
    top platen alone at V (a homogeneous elastic specimen, slow rate), the bottom moved up by
    half the approach and the top down by the other half."""
    mesh = rectangle_mesh(1.0, 2.0, 2, 4)
    curves = {}
    for motion in ("top", "both"):
        sim = explicit(LinearElastic(E, NU), mesh, transit_strain=1e-4, row_every=1e-3,
                       platen_motion=motion)
        status, rows = run_rows(sim, 0.004)
        assert status == ("completed", "")
        curves[motion] = (np.array([r.scalars["axial_strain"] for r in rows]),
                          np.array([r.scalars["q_over_p"] for r in rows]), sim)
    (ea_t, q_t, _), (ea_b, q_b, both) = curves["top"], curves["both"]
    assert np.allclose(ea_t, ea_b, atol=1e-12)
    # dynamic residue of a slow load: a few 1e-4 of σ0 (test_patch's bound)
    assert np.abs(q_b - q_t).max() < 2e-3
    u = both.state.u
    assert u[mesh.bottom, 1].mean() == pytest.approx(0.002 * mesh.height, rel=1e-6)
    assert -u[mesh.top, 1].mean() == pytest.approx(0.002 * mesh.height, rel=1e-6)


@pytest.mark.parametrize("frame_kind", ["absolute", "affine"])
def test_damping_in_either_frame_converges_to_the_static_answer(frame_kind):
    """Local damping against v or against v − v_affine: both reach the implicit answer at a
    slow rate (the affine frame only stops resisting the platens' own motion)."""
    mesh = rectangle_mesh(1.0, 2.0, 2, 4)
    ea_i, q_i = implicit_curve(lambda: NeoHookean(E, NU), 0.01, mesh)
    status, rows = run_rows(explicit(NeoHookean(E, NU), mesh, transit_strain=1e-4,
                                     row_every=5e-4, damping_frame=frame_kind), 0.01)
    assert status == ("completed", "")
    ea = np.array([r.scalars["axial_strain"] for r in rows])
    q = np.array([r.scalars["q_over_p"] for r in rows])
    # the bound test_converges_to_the_static_answer_as_the_rate_falls holds at this rate
    assert np.abs(q - np.interp(ea, ea_i, q_i)).max() < 2e-3 * q_i.max()


def test_a_held_platen_lets_the_specimen_come_to_rest():
    """Stopping the platens after loading: the kinetic energy decays (local damping takes it
    out) and the out-of-balance ratio falls."""
    sim = explicit(NeoHookean(E, NU), transit_strain=1e-3, row_every=1e-3)
    assert run_rows(sim, 0.005)[0] == ("completed", "")
    held = sim.hold(4000)
    assert held["cause"] == ""
    k = held["kinetic"]
    assert k[-100:].mean() < 1e-3 * k[:100].mean()
    assert held["EF"][-1] < 0.1 * held["EF"][0]


def _unstable(safety, damping):
    sim = explicit(LinearElastic(E, NU), transit_strain=1e-3, row_every=1e-3, safety=safety,
                   damping=damping)
    return run_rows(sim, 0.01)[0][0] == "unstable"


def _stability_limit(damping):
    """The smallest safety (to 2 %) at which the run trips, by bisection."""
    lo, hi = 0.5, 2.0
    assert not _unstable(lo, damping) and _unstable(hi, damping)
    while hi / lo > 1.02:
        mid = (lo * hi) ** 0.5
        lo, hi = (lo, mid) if _unstable(mid, damping) else (mid, hi)
    return hi


def test_a_safety_up_to_1_is_stable_with_damping_too():
    """Local damping adds α|f| to the restoring force of the odd–even mode, lowering the
    central-difference limit (2/√(1+α) in the linear worst case): the time step is scaled by
    it, so a safety up to 1 is stable with α = 0.7 as without damping. Measured here: the
    limits are 1.06 (α = 0) and 1.20 (α = 0.7) in safety, which without the scaling would
    have been 0.92 for α = 0.7, below 1 (a run the old help called stable went unstable)."""
    free, damped = _stability_limit(0.0), _stability_limit(0.7)
    # the element bound is an upper bound of ω_max: never unstable below 1, and close
    assert 1.0 <= free < 1.5, free
    assert 1.0 <= damped < 1.5, damped
    # damping lowers the limit in time: unscaled, α = 0.7's would fall below 1
    assert damped / math.sqrt(1.7) < 1.0 <= free, (free, damped)
