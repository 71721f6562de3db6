"""Explicit FEM×DEM (fem.scheme: explicit) on the smoke REVs: every backend gives the same bits,
an interrupted run resumes bitwise, the cost is counted whole, the resident REV call is the
same DEM as the implicit scheme's strain phase, and a failing REV is a recorded status."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import RunFailed
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.fem import explicit as explicit_module
from femdem_cli.io.fem_file import read_fem

from .conftest import ROOT, same_results, smoke_dict

EXPLICIT = ROOT / "configs/smoke/fem_explicit.yaml"


def config(tmp_path: Path, selected: Path, name: str = "c.yaml", **changes) -> FemBiaxialConfig:
    d = smoke_dict(EXPLICIT, revs=str(selected), **changes)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return load_config(p, FemBiaxialConfig)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, selected):
    tmp = tmp_path_factory.mktemp("explicit")
    out = tmp / "serial.h5"
    run_fem_biaxial(config(tmp, selected), out)
    return read_fem(out)


def test_smoke_explicit_loads_the_specimen_quasi_statically(reference):
    s = reference.steps
    assert reference.status == "completed"
    assert s["axial_strain"][-1] == pytest.approx(0.004, rel=1e-9)
    # rows on the configured axial-strain spacing: 0, 2.5e-4, ..., 4e-3
    assert np.allclose(s["axial_strain"], np.arange(17) * 2.5e-4, atol=1e-12)
    assert s["q_over_p"][-1] > 0.8            # the specimen carries a deviator (DEM: 1.39)
    assert (s["macro_steps"][1:] >= 1).all() and (s["dem_steps"][1:] > 0).all()
    assert reference.attrs["scheme"] == "explicit"
    assert 0 < reference.attrs["max_kinetic_ratio"] < 1.0


def test_every_backend_gives_the_same_bits(tmp_path, selected, reference):
    for kind, workers in (("threads", 2), ("process", 2), ("dask", 2)):
        out = tmp_path / f"{kind}.h5"
        run_fem_biaxial(config(tmp_path, selected, f"{kind}.yaml",
                               executor={"kind": kind, "workers": workers}), out)
        assert same_results(reference, read_fem(out)) == [], kind


def interrupt_at(monkeypatch, row: int, cfg, out) -> None:
    """Run cfg into out with a Ctrl-C right after row ``row`` is handed to the runner."""
    real_run = explicit_module.ExplicitSimulation.run

    def interrupted(self, target, on_row=None, on_note=None):
        def on(rec):
            on_row(rec)
            if rec.row == row:
                raise KeyboardInterrupt
        return real_run(self, target, on, on_note)

    with monkeypatch.context() as m:
        m.setattr(explicit_module.ExplicitSimulation, "run", interrupted)
        with pytest.raises(KeyboardInterrupt):
            run_fem_biaxial(cfg, out)


def test_interrupted_run_resumes_bitwise(tmp_path, selected, reference, monkeypatch):
    """Ctrl-C after row 7 with a checkpoint written after every row (checkpoint_every 0): the
    file keeps the rows of its last checkpoint, all 8, and --resume continues to the same
    bits."""
    cfg = config(tmp_path, selected, executor={"kind": "process", "workers": 2},
                 **{"fem.checkpoint_every": 0.0})
    out = tmp_path / "r.h5"
    interrupt_at(monkeypatch, 7, cfg, out)
    cut = read_fem(out)
    assert cut.status == "interrupted" and cut.n_steps == 8
    run_fem_biaxial(cfg, out, resume=True)
    assert same_results(reference, read_fem(out)) == []


def test_rows_between_checkpoints_are_redone_not_lost(tmp_path, selected, reference, monkeypatch):
    """A long checkpoint interval: the interrupted file holds row 0 only, and resume redoes
    everything to the same bits."""
    cfg = config(tmp_path, selected, **{"fem.checkpoint_every": 3600.0})
    out = tmp_path / "r.h5"
    interrupt_at(monkeypatch, 5, cfg, out)
    assert read_fem(out).n_steps == 1
    run_fem_biaxial(cfg, out, resume=True)
    assert same_results(reference, read_fem(out)) == []


def test_cost_is_counted_whole(tmp_path, selected, reference):
    """Σ dem_steps equals grains × DEM steps over every REV call, counted independently by
    wrapping the shard's resident batch."""
    from femdem_cli.dem import resident

    counted = []
    real = resident.ResidentBatch.advance

    def counting(self, hs, rebuild=False, measure=False, active=None):
        out = real(self, hs, rebuild, measure, active)
        counted.append(float(np.sum(out["steps"] * np.array([st.n for st in self.states]))))
        return out

    resident.ResidentBatch.advance = counting
    try:
        out = tmp_path / "cost.h5"
        run_fem_biaxial(config(tmp_path, selected), out)
    finally:
        resident.ResidentBatch.advance = real
    r = read_fem(out)
    assert np.sum(r.steps["dem_steps"]) == sum(counted) == r.attrs["dem_steps_total"]
    assert same_results(reference, r) == []


def test_resident_call_is_the_implicit_strain_phase(selected):
    """One resident call (kernel states in a typed list, prange) from a fresh neighbour list is
    bitwise protocols.apply_h on a Packed state (the implicit scheme's strain phase), with the
    step count of the explicit rule: ceil(major compression / (rate dt))."""
    from femdem_cli.dem import protocols
    from femdem_cli.dem.resident import ResidentBatch
    from femdem_cli.dem.state import Packed
    from femdem_cli.io.revs_file import load_revs

    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    h = np.array([[3e-4, 1e-4], [1e-4, -6e-4]])
    batch = ResidentBatch([st.copy()], mat, 1e-3)
    n = int(batch.steps_for(h[None])[0])
    res = batch.advance(h[None], rebuild=True)
    pk = Packed(st.copy(), mat)
    status, k = protocols.apply_h(pk.st, pk.prm, h, n)
    assert status == 0 and res["status"][0] == 0 and res["steps"][0] == k == n
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step

    rate = inertial_rate(1e-3, st.mean_diameter(), mat.density, mat.pressure)
    lam_min = np.linalg.eigvalsh(0.5 * (h + h.T))[0]
    assert n == int(np.ceil(-lam_min / (rate * time_step(st.radius, mat))))
    got = batch.sync_pair_counts()[0]
    assert np.array_equal(got.s, pk.state.s) and np.array_equal(got.v, pk.state.v)
    assert np.array_equal(got.hc, pk.state.hc)


def test_an_unstable_rev_stops_the_run_as_unstable(tmp_path, selected):
    """f_dt far above the leapfrog's limit: the REVs blow up; the run ends with status
    unstable naming the Gauss point and the REV's failure, exit 1 (RunFailed), file valid."""
    cfg = config(tmp_path, selected, **{"dem.f_dt": 1.5, "dem.allow_unstable": True})
    out = tmp_path / "u.h5"
    with pytest.raises(RunFailed, match="unstable"):
        run_fem_biaxial(cfg, out)
    r = read_fem(out)
    assert r.status == "unstable" and "Gauss point" in r.cause and "REV" in r.cause


@pytest.mark.parametrize("method", ["perturbation_averaged", "elastic", "condensed"])
def test_implicit_rows_add_up_to_the_whole_cost(tmp_path, selected, method, monkeypatch):
    """The sum of /steps/dem_steps is every particle-step the law counted, the operator of
    step 1 (computed with the initial row) included, for every tangent method."""
    from femdem_cli.coupling import rev_law
    from femdem_cli.experiments import fem_biaxial

    laws = []
    real = fem_biaxial.make_law

    def keep(cfg, labels):
        law = real(cfg, labels)
        laws.append(law)
        return law

    monkeypatch.setattr(fem_biaxial, "make_law", keep)
    d = smoke_dict(revs=str(selected), **{"fem.tangent.method": method,
                                          "loading.max_axial_strain": 0.002})
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(d))
    out = tmp_path / "i.h5"
    run_fem_biaxial(load_config(p, FemBiaxialConfig), out)
    r = read_fem(out)
    assert isinstance(laws[0], rev_law.DemLaw)
    assert np.sum(r.steps["dem_steps"]) == laws[0].particle_steps == r.attrs["dem_steps_total"]
    if method != "condensed":
        assert r.steps["dem_steps"][0] > 0        # the perturbed operator of step 1


def test_a_draw_pattern_runs_on_rev_ids_of_a_revs_file(tmp_path, smoke_files):
    """The paper's "more REVs": each element's REV drawn from a set of a revs.h5's REVs (here
    3 of the 6 smoke REVs on 4 elements), read by id; every REV of the set is in the run."""
    cfg = config(tmp_path, smoke_files[0], **{
        "mesh.nx": 2, "mesh.ny": 2,
        "pattern": {"kind": "draw", "labels": ["000", "002", "004"], "seed": 3},
        "loading.max_axial_strain": 0.001})
    out = tmp_path / "draw.h5"
    run_fem_biaxial(cfg, out)
    r = read_fem(out)
    assert r.status == "completed"
    assert sorted(np.unique(r.mesh["element_rev"], return_counts=True)[1]) == [1, 1, 2]
    assert set(r.mesh["element_rev"]) == {"000", "002", "004"}
    assert r.steps["q_over_p"][-1] > 0.1                  # the REVs carry the deviator


def test_stress_window_is_the_mean_of_the_calls_last_steps(selected):
    """fem.explicit.stress_window 1: one resident call returns the mean of the stresses of its
    n force evaluations — the same as n one-step calls along the same cell path, averaged
    (each one-step call's increment chosen so its cell ends where the long call's step k
    did)."""
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.resident import ResidentBatch
    from femdem_cli.dem.state import time_step
    from femdem_cli.io.revs_file import load_revs

    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    rate_dt = inertial_rate(1e-3, st.mean_diameter(), mat.density, mat.pressure) * \
        time_step(st.radius, mat)
    h = 19.5 * rate_dt * np.array([[0.5, 0.1], [0.1, -1.0]]) / 1.0099  # 20 steps
    whole = ResidentBatch([st.copy()], mat, 1e-3, stress_window=1.0)
    n = int(whole.steps_for(h[None])[0])
    assert n == 20
    mean = whole.advance(h[None], rebuild=True)["stress"][0]
    parts = ResidentBatch([st.copy()], mat, 1e-3)
    hc0 = parts.states[0].hc.copy()
    dH = h @ hc0
    stresses = []
    for k in range(n):
        hc = parts.sync_pair_counts()[0].hc.copy()
        target = hc0 + (k + 1) / n * dH
        hk = (target - hc) @ np.linalg.inv(hc)          # this step's increment from where it is
        r = parts.advance(hk[None], rebuild=(k == 0))
        assert r["steps"][0] == 1
        stresses.append(r["stress"][0])
    np.testing.assert_allclose(mean, np.mean(stresses, axis=0), rtol=1e-9, atol=1e-12)
    # and it is not the last step's stress (the window does something)
    assert np.max(np.abs(mean - stresses[-1])) > 1e-6


def test_the_rate_free_stress_drops_only_the_dashpots_of_the_imposed_rate(selected):
    """rev_stress rate_free: an REV at rest strained in one DEM step returns exactly the stress
    of the same REV without contact dashpots (at rest only the cell's affine velocity drives
    them), while the sampled stress carries their response to the rate; over a call of many
    steps the two differ by the viscous stress of the dem.IN rate only, a small share."""
    from femdem_cli.dem.resident import ResidentBatch
    from femdem_cli.io.revs_file import load_revs

    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    st = st.copy()
    st.v[:] = 0.0
    st.w[:] = 0.0
    batch = ResidentBatch([st.copy()], mat, 1e-3)
    rate_dt = float(batch.rate[0] * batch.dt[0])
    one = np.diag([0.5, -1.0]) * rate_dt                # one DEM step of the rule
    sampled = ResidentBatch([st.copy()], mat, 1e-3).advance(one[None], rebuild=True)
    free = ResidentBatch([st.copy()], mat, 1e-3, rate_free=True).advance(one[None], rebuild=True)
    undamped = ResidentBatch([st.copy()], mat.with_(damping=0.0), 1e-3).advance(
        one[None], rebuild=True)
    assert sampled["steps"][0] == free["steps"][0] == 1
    np.testing.assert_allclose(free["stress"][0], undamped["stress"][0], rtol=1e-12, atol=1e-15)
    viscous = np.abs(sampled["stress"][0] - free["stress"][0]).max()
    assert viscous > 1e-6 * np.abs(free["stress"][0]).max()
    # a call of 100 steps: the share of the rate's dashpots is the viscous stress at dem.IN's
    # rate, the same as the one-step call's (it scales with the strain rate, not the increment)
    many = np.diag([0.5, -1.0]) * 100 * rate_dt * (1 - 1e-9)
    a = ResidentBatch([st.copy()], mat, 1e-3).advance(many[None], rebuild=True)
    b = ResidentBatch([st.copy()], mat, 1e-3, rate_free=True).advance(many[None], rebuild=True)
    assert a["steps"][0] == 100
    gap = np.abs(a["stress"][0] - b["stress"][0]).max()
    assert gap == pytest.approx(viscous, rel=0.5)


def test_local_damping_does_not_bias_the_answer_at_a_slow_rate(tmp_path, selected):
    """α = 0.7 (against v, or against v − v_affine) against α = 0 on the smoke specimen at a
    slow platen (transit strain 2e-4): the q/σ0 curves past the ramp differ by less than 3 % of
    q/σ0 on average (measured: +0.010 and +0.008 for q/σ0 ≈ 1.3, within the REVs' chaos
    between runs; local damping acts on the unbalanced force only)."""
    curves = {}
    for name, ex in (("free", {"damping": 0.0}), ("absolute", {"damping": 0.7}),
                     ("affine", {"damping": 0.7, "damping_frame": "affine"})):
        cfg = config(tmp_path, selected, f"{name}.yaml", **{
            "fem.explicit": {"transit_strain": 2e-4, "ramp_transits": 10, "safety": 0.5,
                             "row_every": 2.5e-4, **ex}})
        out = tmp_path / f"{name}.h5"
        run_fem_biaxial(cfg, out)
        s = read_fem(out).steps
        curves[name] = (np.asarray(s["axial_strain"]), np.asarray(s["q_over_p"]))
    ea, q0 = curves["free"]
    past = ea > 0.002
    for name in ("absolute", "affine"):
        ea_n, q = curves[name]
        assert np.allclose(ea_n, ea)
        assert abs(np.mean(q[past] - q0[past])) < 0.03 * np.mean(q0[past]), name


def test_a_held_platen_past_the_peak_rests_only_without_the_rate_dashpots(tmp_path, selected):
    """The platen stopped past the peak (2 x 4 smoke specimen at 1.2 %, 1500 macro steps of
    hold). With the REVs' sampled stress the Gauss points keep alternating their strain
    increment at every macro step (an odd-even limit cycle fed by the dashpots' response to
    the imposed cell rate, lagged by one macro step) and each call keeps taking its DEM steps;
    without those dashpots (rev_stress rate_free) the alternation stops, the kinetic energy
    keeps decaying and the DEM work per macro step falls. Measured: flips 1.00 against 0.03-0.06,
    particle-steps per macro step 9.3e3 against 3.0e3 (1 280 is one DEM step a call)."""
    from femdem_cli.experiments.fem_biaxial import build_simulation

    held = {}
    for kind in ("sampled", "rate_free"):
        cfg = config(tmp_path, selected, f"{kind}.yaml", **{
            "mesh.nx": 2, "mesh.ny": 4, "loading.max_axial_strain": 0.012,
            "fem.explicit": {"transit_strain": 2e-4, "ramp_transits": 10, "row_every": 5e-4,
                             "rev_stress": kind}})
        sim = build_simulation(cfg)
        try:
            sim.initial_record()
            assert sim.run(0.012 * sim.mesh.height)[0] == "completed"
            held[kind] = sim.hold(1500)
        finally:
            sim.law.close()
    s, f = held["sampled"], held["rate_free"]
    assert s["cause"] == f["cause"] == ""
    assert np.nanmean(s["sign_flip_share"][-200:]) > 0.5
    assert np.nanmean(f["sign_flip_share"][-200:]) < 0.15
    assert f["kinetic"][-100:].mean() < 0.1 * f["kinetic"][:100].mean()
    assert f["particle_steps"][-100:].mean() < 0.7 * f["particle_steps"][:100].mean()
    assert f["particle_steps"][-100:].mean() < 0.5 * s["particle_steps"][-100:].mean()
