"""The biaxial test's lateral servo (``servo.predictive_rate``, ``servo.contact_onsets``): its law
on the plant it models, its prediction of the contacts about to close against the engine's
next force evaluation, and the 1% bound on a paper-size REV past its peak."""

from __future__ import annotations

import math

import numpy as np
import pytest

from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.dem import engine
from femdem_cli.dem.cell import area
from femdem_cli.dem.prepare import Preparation, prepare
from femdem_cli.dem.servo import N_STATE, contact_onsets, predictive_rate
from femdem_cli.dem.state import Packed, RevState, time_step
from femdem_cli.experiments.dem_biaxial import biaxial_one

from .conftest import params, step

DT = 1e-3
K, C = 700.0, 12000.0  # spring and dashpot stiffness per unit strain increment (CN-B's, /P)


def plant(n, d, jump_at=-1, jump=0.0, c_jump=0.0, told=True, gain=1.0):
    """sigma_k = S_k + C_k u_k, S_{k+1} = S_k + K u_k + d (+ a contact closing at step
    ``jump_at``: stress ``jump``, dashpot stiffness ``c_jump``), servoed to -1; the errors."""
    stiff = np.zeros(7)
    stiff[0], stiff[3] = K, C * DT  # area 1
    target = -np.eye(2)
    state, L, sig, onset = np.zeros(N_STATE), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
    S, u, errs = -1.0, 0.0, []
    for k in range(n):
        onset[:] = (jump, c_jump * DT) if (told and k == jump_at) else (0.0, 0.0)
        if k > 0:
            predictive_rate(sig, stiff, 1.0, 0, target, gain, 1e3, DT, onset, state, L)
        u = L[0, 0] * DT
        if k == jump_at:
            S += jump
            stiff[3] += c_jump * DT
        sig[0, 0] = S + stiff[3] / DT * u
        errs.append(sig[0, 0] + 1.0)
        S += K * u + d
    return np.array(errs)


def test_the_law_cancels_a_steady_drift():
    """A constant disturbance (the axial strain's pull on sigma_xx) is a one-step error at the
    start; the law then predicts it and the error vanishes (the dashpots' direct answer and
    the spring response are both in its model); a gain of 1/2 gets there too, more slowly."""
    d = 1e-4
    e = plant(60, d)
    assert abs(e[1]) == pytest.approx(d, rel=1e-9)   # not yet known
    # the filtered estimate (DISTURBANCE_MEMORY 0.5) halves what is left each step
    assert np.all(np.abs(e[40:]) < 1e-9 * d)
    half = plant(200, d, gain=0.5)  # stable, and the error dies away
    assert np.max(np.abs(half)) < 2 * d and np.all(np.abs(half[190:]) < 1e-5 * d)


def test_a_closing_contact_is_answered_in_its_own_step():
    """A grain striking another adds its force at once (2% of sigma0 here, as after the
    peak); told of it by contact_onsets, the law cancels it in that very step; not told, the
    error of that step is the jump itself."""
    told = plant(40, 0.0, jump_at=20, jump=-0.02, c_jump=120.0)
    blind = plant(40, 0.0, jump_at=20, jump=-0.02, c_jump=120.0, told=False)
    assert np.max(np.abs(told[1:])) < 1e-12
    assert blind[20] == pytest.approx(-0.02, rel=1e-9)


@pytest.mark.parametrize("angle, lxx", [(0.0, 2e-3), (math.radians(35.0), 0.0)])
def test_contact_onsets_predicts_the_next_force_evaluation(angle, lxx):
    """Two disks closing along a line at ``angle``: the stress the engine evaluates when they
    first overlap is what contact_onsets predicted from the positions the drift left, its
    dashpot term included (horizontal case: L_xx is along n, so no tangential force); the
    step after, the pair touched at the last evaluation and is no onset."""
    p = params()
    r = np.array([0.5, 0.4])
    cell = 20.0
    n = np.array([math.cos(angle), math.sin(angle)])
    v0 = 0.05
    dt = time_step(r, p)
    gap = 2 * v0 * dt * 3.5
    c0 = np.array([0.5 * cell, 0.5 * cell])
    x = np.stack([c0 - 0.5 * (r.sum() + gap) * n, c0 + 0.5 * (r.sum() + gap) * n])
    st = RevState.new(r, x / cell, np.diag([cell, cell]))
    st.v[0], st.v[1] = v0 * n, -v0 * n
    pk = Packed(st, p)
    ks = pk.ks
    assert engine.force_rebuild(ks, pk.prm) == engine.OK
    L = np.zeros((2, 2))
    L[0, 0] = lxx
    out = np.zeros(2)
    for _ in range(10):
        hc_last = ks.hc.copy()
        assert step(pk, L) == engine.OK
        contact_onsets(ks, L, 0, 0, hc_last, dt, False, p.kn, out)
        full = np.zeros(2)  # as after a neighbour rebuild: from the state alone
        contact_onsets(ks, L, 0, 0, hc_last, dt, True, p.kn, full)
        assert np.array_equal(out, full)
        if out[1] > 0.0:
            break
        assert out[0] == 0.0
    else:
        raise AssertionError("the disks never closed")
    a_before = area(ks.hc)
    hc_last = ks.hc.copy()
    assert step(pk, L) == engine.OK
    sig = np.zeros((2, 2))
    engine.stress_of(ks, sig)
    predicted = (out[0] + out[1] * lxx / a_before) * a_before / area(ks.hc)
    assert sig[0, 0] < 0.0
    assert sig[0, 0] == pytest.approx(predicted, rel=1e-9)
    for relisted in (False, True):
        contact_onsets(ks, L, 0, 0, hc_last, dt, relisted, p.kn, out)
        assert out[0] == 0.0 and out[1] == 0.0


def test_onsets_from_the_contact_loop_and_from_the_state_agree(dense):
    """On a dense REV under fast axial strain, the two ways contact_onsets tells whether a
    pair touched at the last evaluation (the loop's overlaps; the drift undone, as after a
    rebuild) find the same onsets at every step (a grain rattling into its neighbours)."""
    st, p = dense
    pk = Packed(st, p)
    ks = pk.ks
    assert engine.force_rebuild(ks, pk.prm) == engine.OK
    L = np.zeros((2, 2))
    L[1, 1] = -1e-2
    dt = pk.dt
    out, full = np.zeros(2), np.zeros(2)
    seen = 0
    for _ in range(3000):
        hc_last, hc_ref = ks.hc.copy(), ks.hc_ref.copy()
        assert step(pk, L) == engine.OK
        if not np.array_equal(hc_ref, ks.hc_ref):
            continue  # rebuilt: the loop's overlaps belong to the old list
        contact_onsets(ks, L, 0, 0, hc_last, dt, False, p.kn, out)
        contact_onsets(ks, L, 0, 0, hc_last, dt, True, p.kn, full)
        assert full == pytest.approx(out, rel=1e-9, abs=1e-15)
        seen += out[1] > 0.0
    assert seen >= 5


def test_lateral_stress_held_past_the_peak_on_a_paper_rev():
    """SPEC 5 on a paper-size REV (400 disks, the paper's preparation and material) at IN 1e-4
    to 3.5%, about 2% past its peak: |sigma_xx + sigma0| <= 1% of sigma0 at every step,
    through the collapse events after the peak (the law before issue 8 reached 1.5-2.2% at
    such events on the paper REVs). 10 s."""
    p = params()
    st, _, _ = prepare(np.random.default_rng(1), Preparation(n_particles=400), p, keep_stages=False)
    cfg = DemBiaxialConfig(IN=1e-4, max_axial_strain=0.035, sample_every=1e-4,
                           executor={"kind": "serial", "workers": 1})
    mat = {k: getattr(p, k) for k in ("kn", "kt", "friction", "damping", "density", "pressure")}
    r = biaxial_one(("seed1", st.to_arrays(), mat, cfg.model_dump(mode="json")))
    assert r["status"] == "completed" and r["settled"]
    q = r["curves"]["q_over_p"]
    k = int(np.argmax(q))
    # the test goes past the peak, through collapse events (drops of q by >= 0.02 sigma0
    # within one 1e-4 sample of axial strain)
    assert r["strain_at_peak"] <= cfg.max_axial_strain - 0.01
    assert np.sum(np.diff(q[k:]) <= -0.02) >= 3
    assert r["lateral_error_max"] <= 0.01
    assert np.max(np.abs(r["curves"]["stress"][:, 0, 0] + p.pressure)) <= 0.01 * p.pressure
