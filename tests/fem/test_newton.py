"""Newton convergence orders, the operator policies and the adaptive step controller."""

import numpy as np
import pytest

from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import RunFailed
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.material import LawCost
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.neo_hookean import NeoHookean
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy
from femdem_cli.io.fem_file import read_fem

from .conftest import BreakingElastic


def sim_for(policy, law=None, platens="rough", opts=None, n=3, step=(0.04, 1e-3, 0.04)):
    m = rectangle_mesh()
    return BiaxialSimulation(m, np.full(50, "A", dtype=object), law or NeoHookean(400.0, 0.3), 1.0,
                             platens, TangentPolicy(policy, n),
                             opts or NewtonOptions(ED=1e-13, EF=1e-13, max_iterations=40),
                             StepController(*step))


def residual_history(policy):
    """‖R_f‖ per iterate of one large (5 % strain) step from a pre-deformed, inhomogeneous
    (rough platens) state: genuinely nonlinear, geometric and follower terms all active."""
    sim = sim_for(policy)
    assert sim.run(0.08)[0] == "completed"
    res = sim.attempt(0.1)
    assert res.converged, res.cause
    r = np.array([h[2] for h in res.history])
    return r[r > 1e-11 * r[0]]                            # above the round-off floor


def orders(r):
    return np.log(r[2:] / r[1:-1]) / np.log(r[1:-1] / r[:-2])


def test_full_newton_converges_quadratically():
    r = residual_history("exact")
    p = orders(r)
    assert len(r) >= 3 and p[-1] > 1.8                    # measured ≈ 2.4 (pre-asymptotic)
    assert r[-1] < 1e-8 * r[0]


def test_modified_newton_converges_linearly():
    r = residual_history("initial")
    p = orders(r)
    assert np.all(np.abs(p - 1) < 0.15)                   # order 1
    assert np.all(r[1:] / r[:-1] < 0.2)                   # with a contraction factor ≈ 0.1


class Recording(NeoHookean):
    def __init__(self, *a):
        super().__init__(*a)
        self.asked = []                                   # (trial or None, C) per tangent

    def tangent(self, state, trial=None):
        c = super().tangent(state, trial)
        self.asked.append((trial, c))
        return c


def test_averaged_first_n_freezes_the_mean_of_n_step_operators():
    law = Recording(400.0, 0.3)
    sim = sim_for("averaged_first_n", law, n=3, step=(0.01, 1e-3, 0.01),
                  opts=NewtonOptions(ED=1e-8, EF=1e-8, max_iterations=40))
    assert sim.run(0.06)[0] == "completed"
    assert sim.row == 6 and len(law.asked) == 3          # one operator per step, n steps only
    assert all(t is None for t, _ in law.asked)           # at the committed state (no trial)
    assert np.allclose(sim.policy.frozen, np.mean([c for _, c in law.asked], axis=0), rtol=1e-14)


def test_exact_policy_asks_every_iterate_and_initial_once():
    law = Recording(400.0, 0.3)
    sim = sim_for("exact", law, step=(0.01, 1e-3, 0.01), opts=NewtonOptions(ED=1e-8, EF=1e-8))
    sim.run(0.02)
    assert any(t is not None and np.abs(t.h).max() > 0 for t, _ in law.asked)
    law2 = Recording(400.0, 0.3)
    sim = sim_for("initial", law2, step=(0.01, 1e-3, 0.01), opts=NewtonOptions(ED=1e-8, EF=1e-8))
    sim.run(0.03)
    assert len(law2.asked) == 1


def test_tangent_takes_only_a_trial_of_the_given_state():
    law = NeoHookean(400.0, 0.3)
    st = law.initial_state(np.zeros(3), 1.0)
    trial = law.evaluate(st, np.full((3, 2, 2), 1e-3))
    assert np.array_equal(law.tangent(st, trial), law._tangent(st, trial.h))
    assert np.array_equal(law.tangent(st), law._tangent(st, np.zeros((3, 2, 2))))
    with pytest.raises(ValueError, match="not evaluated from the given state"):
        law.tangent(trial.state, trial)                   # a trial state is not its base
    with pytest.raises(ValueError, match="not evaluated from the given state"):
        law.tangent(dict(st), trial)                      # equal arrays are not the same state


@pytest.mark.parametrize("law", [LinearElastic(400.0, 0.3), NeoHookean(400.0, 0.3)])
def test_a_verification_law_counts_every_point_it_evaluates(law):
    sim = sim_for("exact", law, step=(0.01, 1e-3, 0.01), opts=NewtonOptions(ED=1e-8, EF=1e-8))
    rows = []
    assert sim.run(0.03, rows.append)[0] == "completed"
    assert len(rows) == 3 and all(r.scalars["step_cuts"] == 0 for r in rows)
    # with no cut step every Newton iteration evaluated every Gauss point once
    evaluations = sum(r.scalars["iterations"] for r in rows)
    assert law.cost() == LawCost(0.0, sim.mesh.n_gauss * evaluations, 0)


def test_controller_grows_halves_and_stops():
    c = StepController(4e-4, 5e-5, 1e-3, growth=1.5, easy_iterations=4)
    c.accepted(3)
    assert c.size == pytest.approx(6e-4)
    c.accepted(10)
    assert c.size == pytest.approx(6e-4)                  # hard step: no growth
    c.accepted(2), c.accepted(2)
    assert c.size == pytest.approx(1e-3)                  # capped at max_step
    sizes = []
    while c.failed(c.size):
        sizes.append(c.size)
    assert sizes == pytest.approx([5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 5e-5])   # Δ_min tried once
    with pytest.raises(ValueError):
        StepController(1e-5, 5e-5, 1e-3)


class SoftOperator(LinearElastic):
    """Right stress, operator 5× too soft: each correction overshoots 4× — Newton diverges."""

    def _tangent(self, state, h):
        return 0.2 * super()._tangent(state, h)


class NaNLaw(LinearElastic):
    def evaluate(self, state, h):
        ev = super().evaluate(state, h)
        if np.abs(h).max() > 0:
            ev.stress[0, 0, 0] = np.nan
        return ev


class NoisyElastic(LinearElastic):
    """The elastic stress plus a noise of fixed size 1e-7 P and an h-dependent sign — what a
    relaxed REV does to Newton: E_D stalls at a floor and wobbles there."""

    def evaluate(self, state, h):
        ev = super().evaluate(state, h)
        sign = np.sign(np.sin(1e9 * h.reshape(len(h), -1).sum(axis=1)))
        ev.stress[:] += 1e-7 * sign[:, None, None] * np.eye(2)
        return ev


def test_noise_at_the_floor_is_not_divergence():
    sim = sim_for("initial", NoisyElastic(400.0, 0.2), platens="rough",
                  opts=NewtonOptions(ED=1e-12, max_iterations=25))
    res = sim.attempt(1e-3)
    eds = [e[0] for e in res.history]
    assert not res.converged and "no convergence in 25 iterations" in res.cause
    assert max(eds[3:]) < 1e-3                         # it did stall at a noise floor ...
    assert any(all(b > a for a, b in zip(eds[i:i + 3], eds[i + 1:i + 3]))
               for i in range(3, len(eds) - 2))        # ... rising three times in a row there


@pytest.mark.parametrize("law,cause", [(SoftOperator(400.0, 0.2), "diverging"),
                                       (NaNLaw(400.0, 0.2), "NaN"),
                                       (BreakingElastic(400.0, 0.2, 1e-4), "material failure")])
def test_failed_step_is_reported_and_state_untouched(law, cause):
    sim = sim_for("exact", law, platens="rough", opts=NewtonOptions(ED=1e-10, max_iterations=25))
    before = {k: v.copy() for k, v in sim.committed.items()}
    res = sim.attempt(2e-3)   # above the minimum step (1e-3), where growth ends an attempt
    assert not res.converged and cause in res.cause
    assert all(np.array_equal(before[k], sim.committed[k]) for k in before)


def test_at_the_minimum_step_growth_does_not_end_the_attempt():
    """With no smaller step to retreat to, a growing error is iterated on: the same diverging
    operator that is stopped after 4 iterations above the minimum step runs on until the
    iterate inverts an element (14 iterations)."""
    sim = sim_for("exact", SoftOperator(400.0, 0.2), platens="rough",
                  opts=NewtonOptions(ED=1e-10, max_iterations=25))
    above, at = sim.attempt(2e-3), sim.attempt(1e-3)
    assert "diverging" in above.cause and above.iterations <= 5
    assert not at.converged and "diverging" not in at.cause and at.iterations > above.iterations


def test_unconvergeable_step_ends_with_min_step_reached_and_valid_file(tmp_path):
    # the material breaks at 0.3 % local axial strain; the target is 1 %
    cfg = FemBiaxialConfig.model_validate({
        "name": "breaks", "material": {"kind": "linear_elastic", "E": 400.0, "nu": 0.2},
        "loading": {"max_axial_strain": 0.01},
        "fem": {"initial_step": 1e-3, "min_step": 5e-5, "max_step": 2e-3}})
    out = tmp_path / "fem_breaks.h5"
    with pytest.raises(RunFailed, match="min_step_reached"):
        run_fem_biaxial(cfg, out, law=BreakingElastic(400.0, 0.2, 3e-3))
    res = read_fem(out)
    assert res.status == "min_step_reached" and "material failure" in res.cause
    ea = res.steps["axial_strain"]
    assert ea[0] == 0 and np.all(np.diff(ea) > 0) and 0.0025 < ea[-1] <= 0.003
    assert res.steps["step_cuts"].sum() >= 4               # 1e-3 -> ... -> 5e-5 at least
    assert res.fields["displacement"].shape == (len(ea), 181, 2)
    assert np.all(np.isnan(res.fields["gp_cn"]))


def test_force_criterion_alone():
    # ED None (the paper's "NA" on the displacement side): E_F alone decides
    sim = sim_for("initial", NoisyElastic(400.0, 0.2), platens="rough",
                  opts=NewtonOptions(ED=None, EF=1e-4, max_iterations=25))
    res = sim.attempt(1e-3)
    assert res.converged and res.EF <= 1e-4 and res.ED > 1e-9


@pytest.mark.parametrize("platens", ["smooth", "rough"])
def test_fastest_step_takes_one_iteration_with_ED_null_and_two_with_ED(platens):
    """E_D after the predictor is 1 (its correction is all of Δu_f), so a criterion on E_D
    needs a second evaluation; with ``ED: null`` (the shipped FEM×DEM setting) a predictor that
    already balances the forces (a linear elastic law, a step of 1e-4: E_F 5e-7 rough, 1e-15
    smooth) ends the step after one linear solve (docs/fem.md, fem/newton.py)."""
    def attempt(ed, ef):
        sim = sim_for("initial", LinearElastic(400.0, 0.3), platens=platens,
                      opts=NewtonOptions(ED=ed, EF=ef, max_iterations=25))
        return sim.attempt(1e-4)

    alone = attempt(None, 1e-3)
    assert alone.converged and alone.iterations == 1 and alone.ED == pytest.approx(1.0)
    both = attempt(1e-3, 1e-3)
    assert both.converged and both.iterations == 2


class StiffTangent(LinearElastic):
    """A linear elastic law whose tangent is ``factor`` times its true stiffness: a modified
    Newton on it converges linearly at the rate 1 - 1/factor (stalls as factor grows, as a
    frozen tangent does at the peak of strength), and diverges for factor < 1/2 (the operator
    is softer than half the material, like a positive operator on a softening one but the
    other side of it)."""

    def __init__(self, E, nu, factor):
        super().__init__(E, nu)
        self.factor = factor

    def _tangent(self, state, h):
        return self.factor * super()._tangent(state, h)


def _iterations(factor, acceleration, ed=1e-8):
    sim = sim_for("initial", StiffTangent(400.0, 0.3, factor), platens="rough",
                  opts=NewtonOptions(ED=ed, EF=None, max_iterations=200,
                                     acceleration=acceleration), step=(2e-3, 1e-4, 2e-3))
    res = sim.attempt(2e-3)
    return res.converged, res.iterations


@pytest.mark.parametrize("factor, at_least", [(2.0, 10), (5.0, 25), (20.0, 90)])
def test_aitken_turns_a_stalling_modified_newton_into_a_fast_one(factor, at_least):
    ok, plain = _iterations(factor, "none")
    ok_a, fast = _iterations(factor, "aitken")
    # the material part of the operator is `factor` times too stiff (the geometric and follower
    # parts are exact), so the plain iteration contracts by at most 1 - 1/factor: measured 13,
    # 32 and 105 iterations to E_D 1e-8, growing like 1/log(1 - 1/factor); Aitken's factor
    # absorbs the scale and converges in 4 whatever it is
    assert ok and plain >= at_least
    assert ok_a and fast <= 4


def test_aitken_converges_where_the_operator_makes_plain_newton_diverge():
    # operator at 0.4 of the material's stiffness: plain corrections overshoot by 1/0.4 - 1 = 1.5
    # and grow (a detected divergence); Aitken's factor is 0.4
    ok, _ = _iterations(0.4, "none")
    ok_a, fast = _iterations(0.4, "aitken")
    assert not ok and ok_a and fast <= 5   # measured 5
