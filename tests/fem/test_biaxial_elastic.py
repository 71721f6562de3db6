"""Homogeneous biaxial compression against closed forms, and the initial equilibrium."""

import numpy as np
import pytest
from scipy.optimize import brentq

from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.materials_elastic import LinearElastic, lame
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy

SIG0 = 1.0
TIGHT = NewtonOptions(ED=1e-11, EF=1e-11, max_iterations=20)


def simulation(law, platens="smooth", policy="exact", step=(2e-3, 5e-5, 1e-2), mesh=None, sig0=SIG0):
    mesh = mesh or rectangle_mesh(1.0, 2.0, 5, 10)
    return BiaxialSimulation(mesh, np.full(mesh.n_elements, "A", dtype=object), law, sig0, platens,
                             TangentPolicy(policy), TIGHT, StepController(*step))


@pytest.mark.parametrize("platens", ["smooth", "rough"])
def test_initial_state_is_in_equilibrium(platens):
    sim = simulation(NeoHookean(400.0, 0.3), platens, sig0=2.5)
    rec = sim.initial_record()
    geo = sim.asm.geometry(sim.x)
    kin = sim.asm.kinematics(geo, np.zeros_like(sim.u))
    r = sim.asm.residual(geo, kin, sim.committed["stress"].reshape(-1, 4, 2, 2), np.zeros_like(sim.u))
    assert np.abs(r[sim.asm.free]).max() < 1e-14 * 2.5
    assert rec.scalars["top_force"] == pytest.approx(2.5 * 1.0, rel=1e-13)      # σ0·W
    assert r[sim.bc.bottom_v].sum() == pytest.approx(2.5, rel=1e-13)           # bottom pushes up
    assert abs(rec.scalars["q_over_p"]) < 1e-13 and abs(rec.scalars["volumetric_strain"]) < 1e-14


def test_linear_elastic_matches_incremental_closed_form():
    E, nu = 400.0, 0.2
    lam, mu = lame(E, nu)
    sim = simulation(LinearElastic(E, nu), step=(1e-3, 5e-5, 8e-3))
    recs = []
    assert sim.run(0.06, recs.append) == ("completed", "")
    # the exact discrete solution is homogeneous; integrate the same steps in closed form
    H, W, syy = 2.0, 1.0, -SIG0
    for r in recs:
        hyy = -r.scalars["step_size"] / H
        hxx = -lam / (lam + 2 * mu) * hyy                   # Δσ_xx = 0 (follower pressure)
        syy += (lam + 2 * mu) * hyy + lam * hxx
        H, W = H * (1 + hyy), W * (1 + hxx)
        s = r.scalars
        assert s["q_over_p"] == pytest.approx((-syy - SIG0) / SIG0, rel=1e-9)
        assert s["volumetric_strain"] == pytest.approx(W * H / 2.0 - 1, rel=1e-9)
        assert s["top_force"] == pytest.approx(-syy * W, rel=1e-9)
        assert s["axial_strain"] == pytest.approx(1 - H / 2.0, rel=1e-12)
        assert np.allclose(r.gp_stress[:, 0, 0], -SIG0, atol=1e-9)
    # and it is close to the continuum rate solution σ_yy + σ0 = E/(1−ν²)·ln(H/H0)
    assert -syy - SIG0 == pytest.approx(-E / (1 - nu ** 2) * np.log(H / 2.0), rel=0.02)


def neo_hookean_homogeneous(E, nu, sig0, stretch_y):
    lam, mu = lame(E, nu)
    a = mu - sig0

    def sxx(lx):
        J = lx * stretch_y
        return (a * lx * lx - mu + lam * np.log(J)) / J + sig0

    lx = brentq(sxx, 0.5, 2.0, xtol=1e-15)
    J = lx * stretch_y
    syy = (a * stretch_y ** 2 - mu + lam * np.log(J)) / J
    return lx, syy


def test_neo_hookean_matches_hyperelastic_closed_form():
    E, nu = 300.0, 0.3
    sim = simulation(NeoHookean(E, nu), step=(4e-3, 5e-5, 2e-2))
    recs = []
    assert sim.run(0.2, recs.append)[0] == "completed"             # 10 % axial strain
    for r in recs:
        ly = 1 - r.scalars["axial_strain"]
        lx, syy = neo_hookean_homogeneous(E, nu, SIG0, ly)
        assert r.scalars["q_over_p"] == pytest.approx((-syy - SIG0) / SIG0, rel=1e-9)
        assert r.scalars["volumetric_strain"] == pytest.approx(lx * ly - 1, rel=1e-9, abs=1e-13)
    assert recs[-1].scalars["axial_strain"] == pytest.approx(0.1, rel=1e-12)


def test_rough_platens_stiffen_and_barrel():
    res = {}
    for platens in ("smooth", "rough"):
        sim = simulation(NeoHookean(300.0, 0.3), platens, step=(1e-2, 5e-5, 2e-2))
        recs = []
        sim.run(0.04, recs.append)
        res[platens] = (recs[-1].scalars["q_over_p"], sim)
    assert res["rough"][0] > res["smooth"][0] * 1.01
    sim = res["rough"][1]
    right = sim.mesh.right
    ux = sim.u[right, 0]
    assert ux[0] == 0 and ux[-1] == 0 and ux[len(ux) // 2] > 0     # the face bulges out at mid-height
