"""The DEM Gauss-point law: guards on h, pair-capacity growth, commit discipline, tangent
operators, and the coupled machinery against the FE's own elastic result."""

from __future__ import annotations

import numpy as np
import pytest

from femdem_cli.coupling.executors import make_executor
from femdem_cli.coupling.rev_law import DemLaw
from femdem_cli.dem import engine
from femdem_cli.dem.rev import PointParams
from femdem_cli.io.revs_file import load_revs

from .stand_ins import ElasticShard, dummy_states

FAST = PointParams(IN=1e-3, LE=1, min_iterations=500, max_iterations=20000)


def dem_law(selected, labels, point=FAST, how="perturbation", PM=1e-4, kind="serial", **kw):
    loaded = load_revs(selected, sorted(set(labels)))
    mat = loaded[0][2].with_(**kw)
    law = DemLaw({n: s for n, s, _, _ in loaded}, {n: a["stress"] for n, _, _, a in loaded},
                 {n: a["cn"] for n, _, _, a in loaded},
                 lambda st: make_executor(kind, st, mat, point, 2), how=how, PM=PM)
    return law, law.initial_state(np.array(labels, dtype=object), 1.0)


def test_initial_state_is_the_revs_own(selected):
    law, st = dem_law(selected, ["CN-A", "RS-A"])
    loaded = {n: a for n, _, _, a in load_revs(selected, ["CN-A", "RS-A"])}
    assert np.array_equal(st["stress"][1], loaded["RS-A"]["stress"])
    assert abs(st["stress"][0][0, 0] + 1) < 2e-3 and abs(st["stress"][0][1, 1] + 1) < 2e-3
    law.close()


@pytest.mark.parametrize("h, why", [
    (np.full((2, 2), np.nan), "non-finite"),
    (np.array([[-1.5, 0.0], [0.0, 0.0]]), "inverts the cell"),
    (np.array([[-0.08, 0.0], [0.0, 0.0]]), "exceeds 0.05"),
])
def test_bad_h_fails_its_point_at_once_without_dem(selected, h, why):
    law, st = dem_law(selected, ["CN-A", "CN-A"])
    hs = np.stack([np.zeros((2, 2)), h])
    ev = law.evaluate(st, hs)
    assert ev.failed.tolist() == [False, True]
    assert why in ev.stats["cause"][1]
    assert law.particle_steps == 0.0
    law.close()


def test_a_large_rotation_is_not_a_large_step(selected):
    law, st = dem_law(selected, ["CN-A"])
    t = 1.2
    q = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    ev = law.evaluate(st, (q - np.eye(2))[None])
    assert not ev.failed.any()
    law.close()


def test_pair_capacity_overflow_grows_and_reruns_bitwise(selected):
    from femdem_cli.coupling.shard import RevShard

    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    half = st.npair // 2
    st.npair = half                     # the neighbour list is rebuilt at the call's start
    tight = st.copy()
    for k in ("pi", "pj", "ft"):
        setattr(tight, k, getattr(st, k)[:half].copy())   # room for half the pairs it needs
    h = np.array([[[1e-3, 0.0], [0.0, -2e-3]]])
    ref = RevShard([st], mat, FAST).evaluate(h)
    shard = RevShard([tight], mat, FAST)
    got = shard.evaluate(h)
    assert shard.growths >= 1
    assert got["status"][0] == engine.OK
    assert np.array_equal(got["stress"], ref["stress"])


def test_commit_takes_only_the_last_trial(selected):
    law, st = dem_law(selected, ["CN-A"])
    a = law.evaluate(st, np.full((1, 2, 2), 1e-4))
    b = law.evaluate(st, np.full((1, 2, 2), 2e-4))
    with pytest.raises(RuntimeError, match="not the last evaluation"):
        law.commit(a)
    law.commit(b)
    with pytest.raises(RuntimeError, match="not the last evaluation"):
        law.commit(b)                                      # committed once, then stale
    law.close()


def test_tangent_takes_only_a_trial_of_the_given_state(selected):
    law, st = dem_law(selected, ["CN-A"])
    a = law.evaluate(st, np.full((1, 2, 2), 1e-4))
    steps = law.particle_steps
    with pytest.raises(ValueError, match="not evaluated from the given state"):
        law.tangent(a.state, a)                            # a trial state is not its base
    assert law.particle_steps == steps                     # refused before any REV ran
    law.close()


def test_tangent_at_an_older_trial_reruns_it_bitwise(selected):
    law, st = dem_law(selected, ["CN-A"], how="condensed")
    a = law.evaluate(st, np.full((1, 2, 2), 1e-4))
    c_a = law.tangent(st, a)
    law.evaluate(st, np.full((1, 2, 2), 2e-4))
    calls = law.rev_calls
    assert np.array_equal(law.tangent(st, a), c_a)       # a's, not the last evaluation's
    assert law.rev_calls == calls + 1                      # rebuilt by one counted rerun
    law.close()


def test_unstable_rev_is_a_failed_point_with_its_cause(selected):
    law, st = dem_law(selected, ["CN-A", "CN-B"], f_dt=2.0)
    ev = law.evaluate(st, np.tile(np.diag([1e-3, -2e-3]), (2, 1, 1)))
    assert ev.failed.all()
    for cause in ev.stats["cause"]:
        assert cause.startswith("REV ") and ("unstable" in cause or "blow-up" in cause), cause
    law.close()


def test_perturbation_agrees_with_condensed_at_small_strain(selected):
    """Forward differences at PM = 1e-5 from relaxed REVs against the exact static
    condensation. Measured on the smoke REVs: 2 % (CN-A) and 7 % (RS-B) in the Frobenius norm.
    What separates them is the relaxation noise: a relaxed 40-disk REV at LE 2 carries a stress
    error of ~2e-4 P, i.e. ~20 P per operator entry at PM = 1e-5, against |C| ~ 1.5e3 P
    (~5 % over the 16 entries), plus contacts reaching the Coulomb limit during the
    perturbation; 12 % bounds both. The affine contact stiffness is stiffer (20–25 % here)."""
    point = PointParams(IN=1e-4, LE=2, min_iterations=10000, max_iterations=200000)
    labels = ["CN-A", "RS-B"]
    law, st = dem_law(selected, labels, point=point, PM=1e-5)
    c_pert = law.tangent(st)
    law.how = "condensed"
    c_cond = law.tangent(st)
    law.how = "contact_stiffness"
    c_aff = law.tangent(st)
    law.close()
    for i in range(2):
        err = np.linalg.norm(c_pert[i] - c_cond[i]) / np.linalg.norm(c_cond[i])
        assert err < 0.12, (labels[i], err)
        assert np.linalg.norm(c_aff[i]) > 1.1 * np.linalg.norm(c_cond[i])
        assert c_cond[i][0, 0] > 0 and c_cond[i][3, 3] > 0


def test_condensation_of_a_floppy_assembly_is_softer_than_affine(selected):
    """Removing the tangential stiffness of every contact (all sliding) leaves the condensed
    shear stiffness far below the affine one: the grains roll and slip."""
    from femdem_cli.dem.stiffness import contact_operator

    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    c_sticking = contact_operator(st, mat, condensed=True)
    c_affine = contact_operator(st, mat, condensed=False)
    assert c_sticking[1, 1] < c_affine[1, 1]
    free = mat.with_(kt=0.0)
    c_free = contact_operator(st, free, condensed=True)
    assert c_free[1, 1] < 0.5 * c_sticking[1, 1]


def test_coupled_machinery_with_an_elastic_stand_in_reproduces_the_fe_elastic_run(tmp_path):
    """DemLaw + executor + co-rotational frames with a linear elastic "REV" give the FE
    issue's linear elastic biaxial result (the homogeneous test has no rotation, so the frame
    maps are exact identities here)."""
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
    from femdem_cli.io.fem_file import read_fem

    from .conftest import ROOT

    cfg = load_config(ROOT / "configs/smoke/fe_elastic.yaml", FemBiaxialConfig,
                      ["loading.max_axial_strain=0.004"])
    run_fem_biaxial(cfg, tmp_path / "fe.h5")
    stand_in = DemLaw({"elastic": dummy_states(1)[0]}, {"elastic": -np.eye(2)},
                      {"elastic": 0.0},
                      lambda st: make_executor("process", st, None, FAST, 2,
                                               shard_class=ElasticShard),
                      how="perturbation", PM=1e-6)
    run_fem_biaxial(cfg, tmp_path / "coupled.h5", law=stand_in)
    a, b = read_fem(tmp_path / "fe.h5"), read_fem(tmp_path / "coupled.h5")
    assert a.n_steps == b.n_steps > 3
    assert np.array_equal(a.steps["iterations"], b.steps["iterations"])
    for k in ("q_over_p", "volumetric_strain", "axial_strain"):
        assert np.allclose(a.steps[k], b.steps[k], rtol=1e-8, atol=1e-10), k
    assert np.allclose(a.fields["gp_stress"], b.fields["gp_stress"], rtol=1e-8, atol=1e-10)
