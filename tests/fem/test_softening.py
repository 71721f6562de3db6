"""The softening verification law (fem/softening.py): closed forms at a point, its consistent
operator against finite differences, objectivity, the state round-trip, a homogeneous patch,
the config and the runner on both schemes."""

from __future__ import annotations


import numpy as np
import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import InputError, RunFailed
from femdem_cli.experiments.fem_biaxial import make_law, run_fem_biaxial, yield_factors
from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.material import numerical_tangent
from femdem_cli.fem.mesh import element_at, rectangle_mesh
from femdem_cli.fem.assembly import Assembler
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy, solve_step
from femdem_cli.fem.softening import SofteningPlasticity
from femdem_cli.io.fem_file import read_fem

from .conftest import PrescribedBC, distorted

E, NU, SY, S, SR = 1000.0, 0.3, 2.0, 20.0, 1.0
G = E / (2 * (1 + NU))
SIG0 = 1.0
KAPPA_R = (SY - SR) / S


def law(factor=None) -> SofteningPlasticity:
    return SofteningPlasticity(E, NU, SY, S, SR, factor)


def rot(t: float) -> np.ndarray:
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def drive(lw, h_steps, state):
    """Evaluate and commit a sequence of steps (k, n, 2, 2); the committed states."""
    out = []
    for h in h_steps:
        state = lw.evaluate(state, h).state
        out.append(state)
    return out


# -- closed forms at a point ----------------------------------------------------------------
def shear_closed_form(gamma: np.ndarray, f: float = 1.0) -> np.ndarray:
    """τ(γ) under simple shear strain ε_xy = γ/2 from −σ0 I: elastic G γ to the yield
    √3 τ = f σ_y0; then √3 τ = σ_y(κ), κ = (γ − τ/G)/√3 (radial return is exact on a
    proportional deviatoric path), i.e. τ = (√3 f σ_y0 − f S γ)/(3 − f S/G); then f σ_res/√3."""
    gy = f * SY / (np.sqrt(3) * G)
    soft = (np.sqrt(3) * f * SY - f * S * gamma) / (3 - f * S / G)
    return np.where(gamma <= gy, G * gamma, np.maximum(soft, f * SR / np.sqrt(3)))


@pytest.mark.parametrize("f", [1.0, 0.7])
def test_shear_at_a_point_follows_the_closed_form(f):
    """Elastic, softening and residual regimes, in 400 committed steps and in one: the
    return is exact on this path, so both agree with the closed form to round-off."""
    lw = law(np.array([f]))
    st0 = lw.initial_state(np.zeros(1), SIG0)
    g_end = 0.12                              # past κ_r: all three regimes
    steps = np.linspace(0, g_end, 401)
    dg = np.diff(steps)
    hs = np.zeros((400, 1, 2, 2))
    hs[:, 0, 0, 1] = hs[:, 0, 1, 0] = dg / 2
    states = drive(lw, hs, st0)
    tau = np.array([s["stress"][0, 0, 1] for s in states])
    assert np.abs(tau - shear_closed_form(steps[1:], f)).max() < 1e-12 * SY
    # mean stress stays −σ0 (isochoric plastic flow, no volumetric strain)
    assert np.abs(np.array([s["stress"][0, 0, 0] for s in states]) + SIG0).max() < 1e-12
    kappa = states[-1]["kappa"][0]
    assert kappa > KAPPA_R                                   # the residual was reached
    assert kappa == pytest.approx((g_end - tau[-1] / G) / np.sqrt(3), rel=1e-12)
    one = lw.evaluate(st0, hs.sum(axis=0)).state
    assert one["stress"][0, 0, 1] == pytest.approx(tau[-1], rel=1e-12)


def test_uniaxial_strain_at_a_point_follows_the_closed_form():
    """ε_yy = −e only (plane strain, ε_xx = ε_zz = 0): the deviator keeps its direction, so
    q = 2G e − 3G κ with q = σ_y(κ): κ = (2G e − σ_y0)/(3G − S) on the softening piece,
    (2G e − σ_res)/(3G) past κ_r; σ_yy = −σ0 − K e − 2q/3, σ_xx = σ_zz = −σ0 − K e + q/3."""
    lw = law()
    K = lw.K
    e = np.linspace(0, 0.06, 301)[1:]
    hs = np.zeros((300, 1, 2, 2))
    hs[:, 0, 1, 1] = -np.diff(np.linspace(0, 0.06, 301))
    states = drive(lw, hs, lw.initial_state(np.zeros(1), SIG0))
    kap = np.clip((2 * G * e - SY) / (3 * G - S), 0, None)
    kap = np.where(kap > KAPPA_R, (2 * G * e - SR) / (3 * G), kap)
    q = 2 * G * e - 3 * G * kap
    syy = np.array([s["stress"][0, 1, 1] for s in states])
    sxx = np.array([s["stress"][0, 0, 0] for s in states])
    szz = np.array([s["stress_zz"][0] for s in states])
    assert np.abs(syy - (-SIG0 - K * e - 2 * q / 3)).max() < 1e-10
    assert np.abs(sxx - (-SIG0 - K * e + q / 3)).max() < 1e-10
    assert np.abs(szz - sxx).max() < 1e-10
    assert np.abs(np.array([s["kappa"][0] for s in states]) - kap).max() < 1e-13


# -- the consistent operator ------------------------------------------------------------------
# Central differences at 1e-6 carry round-off of about 1e-16 E / 1e-6 = 1e-7 on C ~ E (measured
# 1e-8 to 7e-6 absolute); a missing term (the spin of the stress, the derivative of the polar
# rotation, the softening slope) is of order σ ~ 1, i.e. 1e-3 of |C|.
TOL = 1e-7


def regime_state(lw, kappa_target: float, n: int = 3, rotation: float = 0.0):
    """A committed state reached by shear to κ ≈ kappa_target, then rigidly turned."""
    st = lw.initial_state(np.zeros(n), SIG0)
    if kappa_target > 0:
        gamma = np.sqrt(3) * kappa_target + SY / (np.sqrt(3) * G)
        h = np.zeros((n, 2, 2))
        h[:, 0, 1] = h[:, 1, 0] = gamma / 2
        st = lw.evaluate(st, h).state
    if rotation:
        st = lw.evaluate(st, np.broadcast_to(rot(rotation) - np.eye(2), (n, 2, 2)).copy()).state
    return st


@pytest.mark.parametrize("regime,kappa0,load", [
    ("elastic", 0.0, 5e-4),          # stays below yield
    ("softening", 0.01, 4e-3),       # yields, κ well inside (0, κ_r)
    ("residual", 0.08, 4e-3),        # already past κ_r = 0.05
])
@pytest.mark.parametrize("spin", [0.0, 0.6])
def test_consistent_tangent_matches_finite_differences(regime, kappa0, load, spin):
    """At R_n ≠ I (the state turned by 0.4 rad), for steps that go on shearing the point in
    its own frame (``load``, plus a random 5e-4 of every component) and turn it by ``spin``."""
    lw = law()
    rng = np.random.default_rng(11)
    st = regime_state(lw, kappa0, rotation=0.4)
    shear = rot(0.4) @ np.array([[0.0, load / 2], [load / 2, 0.0]]) @ rot(0.4).T
    h = rot(spin) @ (np.eye(2) + shear + 5e-4 * rng.standard_normal((3, 2, 2))) - np.eye(2)
    tr = lw.evaluate(st, h)
    if regime == "elastic":
        assert np.all(tr.state["kappa"] == 0)
    elif regime == "softening":
        assert np.all(tr.state["kappa"] > st["kappa"]) and np.all(tr.state["kappa"] < KAPPA_R)
    else:
        assert np.all(tr.state["kappa"] > st["kappa"]) and np.all(st["kappa"] > KAPPA_R)
    c = lw.tangent(st, tr)
    cn = numerical_tangent(lw, st, h, eps=1e-6)
    assert np.abs(c - cn).max() < TOL * np.abs(c).max()


def test_tangent_softens_and_stiffness_bound_is_elastic():
    """Along the loading direction the plastic operator is negative past the peak (what makes
    the law localise), and the bound is the elastic operator, above it."""
    lw = law()
    st = regime_state(lw, 0.01, n=1)
    h = np.zeros((1, 2, 2))
    h[0, 0, 1] = h[0, 1, 0] = 1e-4
    c = lw.tangent(st, lw.evaluate(st, h))[0]
    e = h[0].reshape(4)
    assert e @ c @ e < 0
    cb = lw.stiffness_bound(st)[0]
    # on symmetric strains (the spin of the stress acts on the skew part only)
    basis = np.array([[1, 0, 0, 0], [0, 0, 0, 1], [0, 1, 1, 0]], float).T / [1, 1, np.sqrt(2)]
    d = basis.T @ (cb - c) @ basis
    assert np.all(np.linalg.eigvalsh(0.5 * (d + d.T)) > -1e-9 * np.abs(cb).max())
    assert np.array_equal(cb, lw.stiffness_bound(lw.initial_state(np.zeros(1), SIG0))[0])


def test_objective_under_a_rigid_rotation_of_the_step():
    lw = law()
    st = regime_state(lw, 0.01, n=1)
    h = np.array([[[3e-3, 1e-3], [-2e-3, -4e-3]]])
    q = rot(1.1)
    s0 = lw.evaluate(st, h).stress[0]
    s1 = lw.evaluate(st, (q @ (np.eye(2) + h[0]) - np.eye(2))[None]).stress[0]
    assert np.abs(s1 - q @ s0 @ q.T).max() < 1e-12 * np.abs(s0).max()


def test_state_round_trip_is_bitwise_and_weak_points_are_weaker():
    f = np.array([1.0, 0.8, 1.0])
    lw = law(f)
    st = regime_state(lw, 0.005, rotation=0.3)
    back = lw.restore_state(lw.state_arrays(st))
    assert set(back) == set(st)
    for k in st:
        assert back[k].tobytes() == st[k].tobytes() and back[k].shape == st[k].shape
    h = np.array([[[1e-3, 2e-4], [1e-4, -2e-3]]] * 3)
    a, b = lw.evaluate(st, h), lw.evaluate(back, h)
    assert all(a.state[k].tobytes() == b.state[k].tobytes() for k in a.state)
    # the same shear from rest: the point of factor 0.8 carries 0.8 of the others' stress
    st0 = lw.initial_state(np.zeros(3), SIG0)
    g = np.zeros((3, 2, 2))
    g[:, 0, 1] = g[:, 1, 0] = 0.01
    tau = lw.evaluate(st0, g).stress[:, 0, 1]
    assert tau[1] == pytest.approx(float(shear_closed_form(np.array(0.02), 0.8)), rel=1e-12)
    assert tau[0] == pytest.approx(float(shear_closed_form(np.array(0.02))), rel=1e-12)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="3G"):
        SofteningPlasticity(E, NU, SY, 3.01 * G, SR)
    with pytest.raises(ValueError, match="residual_yield_stress"):
        SofteningPlasticity(E, NU, SY, S, 2.5)
    with pytest.raises(ValueError, match="shape"):
        law(np.ones(2)).initial_state(np.zeros(3), SIG0)


# -- a homogeneous patch -------------------------------------------------------------------------
def point_under_biaxial(lw, axial_steps: np.ndarray, height0: float) -> np.ndarray:
    """q/σ0 per step of one point driven as the patch's homogeneous state: h_yy = −Δδ/H_n on
    the current height, h_xx by Newton on the point's tangent so that σ_xx = −σ0 (the follower
    pressure), h_xy = 0."""
    st = lw.initial_state(np.zeros(1), SIG0)
    height, out = height0, []
    for d in axial_steps:
        h = np.zeros((1, 2, 2))
        h[0, 1, 1] = -d / height
        for _ in range(30):
            tr = lw.evaluate(st, h)
            r = tr.stress[0, 0, 0] + SIG0
            if abs(r) < 1e-13:
                break
            h[0, 0, 0] -= r / lw.tangent(st, tr)[0, 0, 0]
        st = tr.state
        height -= d
        out.append((-tr.stress[0, 1, 1] - SIG0) / SIG0)
    return np.array(out)


def biaxial_patch(lw, nx=2, ny=2):
    mesh = rectangle_mesh(1.0, 2.0, nx, ny)
    return BiaxialSimulation(mesh, np.full(mesh.n_elements, "A", dtype=object), lw, SIG0,
                             "smooth", TangentPolicy("exact"),
                             NewtonOptions(ED=1e-10, EF=1e-10, max_iterations=25),
                             StepController(2e-4, 1e-6, 2e-4))


def test_biaxial_patch_follows_the_single_point_to_the_peak():
    """A 2 × 2 mesh, smooth platens, follower pressure, implicit Newton with the exact
    operator, through yield to near the homogeneous peak (0.26 %, the peak at 0.29 %): every Gauss point stays at the
    homogeneous state and q/σ0 per row is the single point's under the same steps (to the
    Newton tolerance). Past the peak the homogeneous state is one solution among many (J2 in
    plane strain loses ellipticity as soon as it softens): the next test goes on there."""
    sim = biaxial_patch(law())
    rows = [sim.initial_record()]
    assert sim.run(0.0026 * sim.mesh.height, rows.append)[0] == "completed"
    ea = np.array([r.scalars["axial_strain"] for r in rows])
    q = np.array([r.scalars["q_over_p"] for r in rows])
    point = point_under_biaxial(law(), np.diff(ea) * sim.mesh.height, sim.mesh.height)
    assert q[-1] > 2.2 and np.abs(q[1:] - point).max() < 1e-8 * q.max()
    kappa = sim.committed["kappa"]
    assert kappa.min() > 0 and np.ptp(kappa) < 1e-9 * kappa.max()       # yielded, alike
    sig = sim.committed["stress"]
    assert np.abs(sig - sig[0]).max() < 1e-9


def test_prescribed_patch_follows_the_single_point_into_softening():
    """A distorted 3 × 4 patch (curved edges) whose boundary follows simple shear
    F = [[1, γ], [0, 1]] (a rotation in every step) to γ = 0.03 (κ = 0.016, a third of the
    way down the softening branch) in 30 steps: the affine field is the exact discrete
    solution, so every Gauss point carries the single point's stress under the same h.
    Why not further: softening makes the homogeneous state unstable inside the patch too, so
    the Newton residual's 1e-12 grows step by step (measured: 3e-8 of h by γ = 0.15 in 50
    steps; larger steps let Newton leave for a localised solution). The residual plateau is
    checked at a point (above)."""
    m = distorted(rectangle_mesh(1.0, 2.0, 3, 4), 0.3, seed=3)
    nodes = np.unique(np.concatenate([m.bottom, m.top, m.left, m.right]))
    fixed = np.zeros(m.n_dofs, bool)
    fixed[2 * nodes] = fixed[2 * nodes + 1] = True
    asm = Assembler(m, fixed, pressure=0.0)
    lw = law()
    state = lw.initial_state(np.zeros(m.n_gauss), SIG0)
    point = lw.initial_state(np.zeros(1), SIG0)
    u = np.zeros((m.n_nodes, 2))
    gammas = np.linspace(0.0, 0.03, 31)
    for g0, g1 in zip(gammas[:-1], gammas[1:]):
        x = m.nodes + u
        h = np.array([[1.0, g1], [0.0, 1.0]]) @ np.linalg.inv([[1.0, g0], [0.0, 1.0]]) - np.eye(2)
        du = x @ h.T
        bc = PrescribedBC(fixed, np.where(fixed, du.ravel(), 0.0))
        res = solve_step(asm, bc, lw, state, asm.geometry(x), 1.0, TangentPolicy("exact"), 0,
                         NewtonOptions(ED=1e-12, EF=1e-12, max_iterations=10))
        assert res.converged, res.cause
        assert np.abs(res.h - h).max() < 1e-12            # h ~ 1e-3; measured 4e-14
        state, u = res.trial.state, u + res.du
        point = lw.evaluate(point, h[None]).state
    assert state["kappa"].min() > 0.01
    # measured 7e-12 and 9e-14
    assert np.abs(state["stress"] - point["stress"]).max() < 1e-10 * SY
    assert np.abs(state["kappa"] - point["kappa"]).max() < 1e-12


# -- config and runner ---------------------------------------------------------------------------
SOFT = {"kind": "softening_plasticity", "E": E, "nu": NU, "yield_stress": SY,
        "softening_modulus": S, "residual_yield_stress": SR}


def config(tmp_path, material: dict, **top) -> FemBiaxialConfig:
    data = {"name": "soft", "mesh": {"width": 1.0, "height": 2.0, "nx": 2, "ny": 4},
            "pattern": {"kind": "homogeneous", "labels": ["soft"]}, "material": material,
            "loading": {"confining_pressure": SIG0, "max_axial_strain": 0.004},
            "fem": {"tangent": {"method": "perturbation_every_iteration"}, "ED": 1e-8,
                    "EF": 1e-8, "initial_step": 4e-4, "min_step": 1e-6, "max_step": 4e-4},
            "executor": {"kind": "serial", "workers": 1}}
    data.update(top)
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_config(p, FemBiaxialConfig)


@pytest.mark.parametrize("change,key", [
    ({"softening_modulus": 3 * G}, "material.softening_modulus"),
    ({"residual_yield_stress": 2.5}, "material.residual_yield_stress"),
    ({"yield_stress": None}, "material.yield_stress"),
    ({"weak": {"at": [1.5, 1.0], "factor": 0.5}}, "material.weak.at"),
    ({"weak": {"at": [0.5, 1.0], "factor": 1.5}}, "material.weak.factor"),
    ({"weak": {"at": [0.5, 1.0], "factor": 0.9, "size": [0.2, 0.0]}}, "material.weak.size"),
])
def test_config_errors_name_the_key(tmp_path, change, key):
    mat = {k: v for k, v in {**SOFT, **change}.items() if v is not None}
    with pytest.raises(InputError) as exc:
        config(tmp_path, mat)
    msg = str(exc.value)
    assert key in msg and "\n" not in msg


def test_plastic_keys_belong_to_their_kind(tmp_path):
    with pytest.raises(InputError, match="material.yield_stress applies to kind "
                                         "softening_plasticity only"):
        config(tmp_path, {"kind": "linear_elastic", "E": E, "nu": NU, "yield_stress": SY})


def test_weak_spot_sits_at_the_same_place_on_every_mesh(tmp_path):
    at = [0.51, 1.01]
    for nx, ny in ((2, 4), (5, 10), (10, 20), (40, 80)):
        m = rectangle_mesh(1.0, 2.0, nx, ny)
        e = element_at(m, *at)
        lo = m.nodes[m.elements[e, 0]]
        hi = m.nodes[m.elements[e, 2]]
        assert np.all(lo <= at) and np.all(at < hi)
    cfg = config(tmp_path, {**SOFT, "weak": {"at": at, "factor": 0.9}})
    f = yield_factors(cfg)
    e = element_at(rectangle_mesh(1.0, 2.0, 2, 4), *at)
    assert np.array_equal(np.nonzero(f != 1.0)[0], 4 * e + np.arange(4))
    assert np.all(f[f != 1.0] == 0.9)
    assert np.array_equal(make_law(cfg, np.full(8, "soft")).yield_factor, f)


def test_a_weak_region_covers_the_same_area_on_every_mesh(tmp_path):
    """size: the elements whose centres lie strictly inside the region, so a region of 0.2 × 0.2 about the
    specimen's centre is one element of 5 × 10, 4 of 10 × 20, 16 of 20 × 40 and 64 of 40 × 80
    (0.04 of the specimen on each), and the element containing `at` even when the region is
    smaller than an element."""
    for nx, n_weak in ((5, 1), (10, 4), (20, 16), (40, 64)):
        cfg = config(tmp_path, {**SOFT, "weak": {"at": [0.5, 1.0], "factor": 0.9,
                                                 "size": [0.2, 0.2]}},
                     mesh={"width": 1.0, "height": 2.0, "nx": nx, "ny": 2 * nx})
        f = yield_factors(cfg).reshape(-1, 4)[:, 0]
        m = rectangle_mesh(1.0, 2.0, nx, 2 * nx)
        centre = m.nodes[m.elements[:, :4]].mean(axis=1)[f < 1]
        assert np.count_nonzero(f < 1) == n_weak
        assert np.all(np.abs(centre - [0.5, 1.0]) < 0.1 + 1e-12)
    cfg = config(tmp_path, {**SOFT, "weak": {"at": [0.51, 1.01], "factor": 0.9,
                                             "size": [0.01, 0.01]}})
    one = config(tmp_path, {**SOFT, "weak": {"at": [0.51, 1.01], "factor": 0.9}})
    assert np.array_equal(yield_factors(cfg), yield_factors(one))


@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
def test_runner_runs_the_law_on_both_schemes(tmp_path, scheme):
    """Through the peak on a 2 × 4 mesh with a weak element: both schemes complete, the weak
    element yields first and the peak agrees between them within 2 % (the explicit scheme is
    quasi-static to that)."""
    fem = ({"tangent": {"method": "perturbation_every_iteration"}, "ED": 1e-8, "EF": 1e-8,
            "initial_step": 2e-4, "min_step": 1e-6, "max_step": 2e-4}
           if scheme == "implicit" else
           {"scheme": "explicit", "explicit": {"transit_strain": 1e-4, "row_every": 2e-4}})
    cfg = config(tmp_path, {**SOFT, "weak": {"at": [0.5, 1.0], "factor": 0.9}}, fem=fem)
    out = tmp_path / f"{scheme}.h5"
    assert run_fem_biaxial(cfg, out) == "completed"
    r = read_fem(out)
    q = np.asarray(r.steps["q_over_p"])
    assert q.max() == pytest.approx(PEAK_2x4, rel=0.02)
    if scheme == "explicit":
        assert r.attrs["quasi_static"]
    assert q[-1] < q.max() - 0.1                                    # softened
    dev = np.asarray(r.fields["gp_dev_strain"])[-1]
    weak = yield_factors(cfg) < 1
    assert dev[weak].min() > 2 * np.median(dev)                      # the weak element strains most


# the implicit scheme's peak q/σ0 of that 2 × 4 test (measured; the explicit gives 2.193)
PEAK_2x4 = 2.183


def test_explicit_resume_after_a_budget_stop_is_bitwise(tmp_path):
    """Stopped by its macro-step budget near the peak (600 of 998 steps), then resumed: the
    rows and fields are the uninterrupted run's, bit for bit (the timing columns aside)."""
    fem = {"scheme": "explicit", "checkpoint_every": 0.0,
           "explicit": {"transit_strain": 2e-4, "row_every": 5e-4}}
    mat = {**SOFT, "weak": {"at": [0.5, 1.0], "factor": 0.9}}
    whole = config(tmp_path, mat, fem=fem)
    run_fem_biaxial(whole, tmp_path / "a.h5")
    budget = config(tmp_path, mat, fem={**fem, "explicit": {**fem["explicit"],
                                                            "max_macro_steps": 600}})
    with pytest.raises(RunFailed, match="budget_reached"):
        run_fem_biaxial(budget, tmp_path / "b.h5")
    assert run_fem_biaxial(whole, tmp_path / "b.h5", resume=True) == "completed"
    a, b = read_fem(tmp_path / "a.h5"), read_fem(tmp_path / "b.h5")
    timing = {"wall_time", "material_time", "fe_time", "io_time"}
    for k in set(a.steps) - timing:
        assert np.asarray(a.steps[k]).tobytes() == np.asarray(b.steps[k]).tobytes(), k
    for k in a.fields:
        assert np.asarray(a.fields[k]).tobytes() == np.asarray(b.fields[k]).tobytes(), k
    assert np.asarray(a.steps["q_over_p"]).argmax() < len(a.steps["q_over_p"]) - 1
