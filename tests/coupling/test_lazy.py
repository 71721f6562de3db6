"""Lazy REVs (fem.explicit.lazy, coupling/lazy.py): the predictor explains an unloading
increment, a run whose points never stay lazy is the plain run bit for bit, and a run with
lazy points resumes and runs on every backend to the same bits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.coupling.frames import to_rev_frame
from femdem_cli.coupling.lazy import broyden, compose, major_strain, predict, stress_ratio
from femdem_cli.errors import InputError
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.io.fem_file import read_fem

from .conftest import ROOT, same_results, smoke_dict
from .test_explicit_runs import interrupt_at

EXPLICIT = ROOT / "configs/smoke/fem_explicit.yaml"
# lazy wherever the stress ratio is below its highest (margin 0): most points of the smoke
# specimen then stay lazy for a few steps at a time (what the mechanics tests need)
EAGER = {"threshold": 1.0e-4, "ratio_margin": 0.0, "check_every": 2, "check_share": 0.5}


def config(tmp_path: Path, selected: Path, name: str = "c.yaml", **changes) -> FemBiaxialConfig:
    d = smoke_dict(EXPLICIT, revs=str(selected), **changes)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(d))
    return load_config(p, FemBiaxialConfig)


def test_compose_is_the_product_of_the_increments():
    rng = np.random.default_rng(0)
    h, a = 1e-2 * rng.standard_normal((2, 5, 2, 2))
    eye = np.eye(2)
    assert np.allclose(compose(h, a), (eye + h) @ (eye + a) - eye, rtol=0, atol=1e-15)
    assert np.array_equal(compose(h, np.zeros_like(a)), h)     # exact: no I + h - I rounding


def test_major_strain_and_stress_ratio():
    a = np.array([[[1e-4, 0.0], [0.0, -3e-4]], [[0.0, 2e-4], [2e-4, 0.0]]])
    assert np.allclose(major_strain(a), [3e-4, 2e-4])
    sig = np.array([[[-1.0, 0.0], [0.0, -3.0]], [[-2.0, 0.0], [0.0, -2.0]]])
    assert np.allclose(stress_ratio(sig), [0.5, 0.0])         # q = 1, p = 2; isotropic


def loaded_rev(selected):
    """(law, state, step): the smoke CN-A REV as a one-point DemLaw, loaded by 40 explicit
    calls of the step (axial compression 1e-4, lateral extension 0.5e-4) at IN 1e-3."""
    from femdem_cli.coupling.executors import make_executor
    from femdem_cli.coupling.rev_law import DemLaw
    from femdem_cli.dem.rev import PointParams
    from femdem_cli.io.revs_file import load_revs

    (_, st, mat, attrs), = load_revs(selected, ["CN-A"])
    mat = mat.with_(integrator="verlet")
    law = DemLaw({"A": st}, {"A": np.asarray(attrs["stress"])}, {"A": 1.0},
                 lambda states: make_executor("serial", states, mat, PointParams(IN=1e-3), 1))
    s = law.initial_state(np.array(["A"], dtype=object), 1.0)
    load = np.diag([0.5e-4, -1e-4])[None]
    for k in range(40):
        s = law.advance(s, load, refresh=k == 0).state
    return law, s, load


def test_the_predictor_explains_an_unloading_increment(selected):
    """An REV loaded in compression, then unloaded by an increment 5x the loading step: the
    DEM's stress change is 0.23 p on the 40-disk smoke REV; the condensed operator's prediction
    leaves under a third of it (measured 0.053 p: what remains is the REV's own stress
    fluctuation, which stays ~0.04 p whatever the increment)."""
    law, s, load = loaded_rev(selected)
    try:
        c_r = law.executor.operator("committed", True)
        a = -5.0 * load
        pred = predict(s, c_r, a)
        got = law.advance(s, a).stress
    finally:
        law.close()
    p = -0.5 * np.trace(got[0])
    change = np.linalg.norm(got[0] - s["stress"][0]) / p
    miss = np.linalg.norm(got[0] - pred[0]) / p
    assert change > 0.1                   # the increment is not lost in the REV's noise
    assert miss < change / 3


def test_broyden_returns_the_response_it_was_given_and_nothing_else():
    rng = np.random.default_rng(1)
    c = rng.standard_normal((3, 4, 4))
    h, dsig, other = rng.standard_normal((3, 3, 2, 2))
    other -= (np.sum(other * h, axis=(1, 2)) / np.sum(h * h, axis=(1, 2)))[:, None, None] * h
    s = broyden(c, h, dsig)
    assert np.allclose((s @ h.reshape(3, 4, 1)).reshape(3, 2, 2), dsig, rtol=0, atol=1e-12)
    assert np.allclose(s @ other.reshape(3, 4, 1), c @ other.reshape(3, 4, 1), rtol=0,
                       atol=1e-12)


def test_the_secant_predictor_follows_a_loading_rev(selected):
    """A loading REV is plastic: the condensed (elastic) operator overshoots its next loading
    increment, the operator corrected by the REV's answer to the one before does not. On the
    40-disk smoke REV after 40 loading calls, a call of 10 of them changes the stress by 0.17 p;
    measured misses 0.135 p (elastic) and 0.011 p (secant; after 200 calls 0.021 and 0.006)."""
    law, s, load = loaded_rev(selected)
    try:
        elastic = law.executor.operator("committed", True)
        a = 10.0 * load
        s1 = law.advance(s, a).state
        h_r, _ = to_rev_frame(a, s["rotation"])
        secant = broyden(elastic, h_r, s1["stress_rev"] - s["stress_rev"])
        got = law.advance(s1, a).stress[0]
    finally:
        law.close()
    p = -0.5 * np.trace(got)
    change = np.linalg.norm(got - s1["stress"][0]) / p
    miss = {k: np.linalg.norm(got - predict(s1, c, a)[0]) / p
            for k, c in (("elastic", elastic), ("secant", secant))}
    assert change > 0.1
    assert miss["elastic"] > change / 2          # plastic: the elastic operator is far off
    assert miss["secant"] < miss["elastic"] / 4 and miss["secant"] < change / 5


def test_a_threshold_no_point_stays_under_is_the_plain_run(tmp_path, selected):
    """threshold 1e-12: every point runs the DEM at every call, through the lazy law's own
    path (the accumulated increment, per-point rebuilds, the active mask): bitwise the plain
    run, whose file has no lazy columns."""
    plain, lazy = tmp_path / "plain.h5", tmp_path / "lazy.h5"
    run_fem_biaxial(config(tmp_path, selected, "p.yaml", **{"loading.max_axial_strain": 0.002}),
                    plain)
    run_fem_biaxial(config(tmp_path, selected, "l.yaml", **{
        "loading.max_axial_strain": 0.002, "fem.explicit.lazy": {"threshold": 1e-12}}), lazy)
    a, b = read_fem(plain), read_fem(lazy)
    assert same_results(a, b) == []
    assert "lazy_share" not in a.steps
    assert np.all(b.steps["lazy_share"][1:] == 0.0)


@pytest.fixture(scope="module")
def eager(tmp_path_factory, selected):
    tmp = tmp_path_factory.mktemp("lazy")
    out = tmp / "eager.h5"
    run_fem_biaxial(config(tmp, selected, **{"fem.explicit.lazy": EAGER}), out)
    return read_fem(out)


def test_lazy_points_save_dem_work_and_are_checked(eager, tmp_path, selected):
    """Lazy points take no DEM step: the run costs less than the plain one; checks ran and
    their errors are recorded; the shards' work is reported."""
    s = eager.steps
    assert eager.status == "completed"
    # measured 0.11 of the point calls (0.79 in the ramp's first row), and some in the rows
    # after 7, where the resume test cuts the run
    assert np.nanmean(s["lazy_share"][1:]) > 0.05 and (s["lazy_share"][8:] > 0).any()
    assert np.nansum(s["lazy_checks"]) > 0 and np.isfinite(np.nanmax(s["lazy_error_max"]))
    assert np.all(np.isfinite(s["shard_imbalance"][1:]))
    plain = tmp_path / "plain.h5"
    run_fem_biaxial(config(tmp_path, selected), plain)
    assert s["dem_steps"].sum() < read_fem(plain).steps["dem_steps"].sum()


def test_secant_lazy_points_include_loading_ones(tmp_path, selected):
    """predictor: secant lets loading points stay lazy: the smoke run hardens to its end, every
    point loads, and the elastic rule keeps none lazy from its fourth row; with the secant one
    over half the point calls of every row are lazy (measured 0.52–0.94), and the checks find
    the predictor within the 40-disk REV's own fluctuation (~0.04 p; measured 0.016 p)."""
    out = tmp_path / "secant.h5"
    run_fem_biaxial(config(tmp_path, selected, **{
        "fem.explicit.lazy": {"predictor": "secant", "check_every": 2}}), out)
    r = read_fem(out)
    s = r.steps
    assert r.status == "completed"
    pre = np.arange(len(s["q_over_p"])) <= np.argmax(s["q_over_p"])
    assert np.all(s["lazy_share"][1:][pre[1:]] > 0.5)
    assert np.nansum(s["lazy_checks"]) > 0 and np.nanmax(s["lazy_error_max"]) < 0.04


def test_a_lazy_run_resumes_bitwise_on_another_backend(tmp_path, selected, eager, monkeypatch):
    """Ctrl-C after row 7 of a process-executor run with a checkpoint each row, then --resume:
    the same bits as the uninterrupted serial run (lazy state, owed rebuilds and the checks'
    draws all restart from the checkpoint)."""
    cfg = config(tmp_path, selected, **{"fem.explicit.lazy": EAGER, "fem.checkpoint_every": 0.0,
                                        "executor": {"kind": "process", "workers": 2}})
    out = tmp_path / "r.h5"
    interrupt_at(monkeypatch, 7, cfg, out)
    assert read_fem(out).n_steps == 8
    run_fem_biaxial(cfg, out, resume=True)
    # shard_imbalance describes the executor (one shard serial, two here), not the answer
    timing = ("wall_time", "material_time", "fe_time", "io_time")
    got = read_fem(out)
    assert same_results(eager, got, skip=timing + ("shard_imbalance",)) == []
    assert np.all(eager.steps["shard_imbalance"][1:] == 0.0)


def test_lazy_needs_the_explicit_scheme_and_rev_points(tmp_path, selected):
    with pytest.raises(InputError, match="fem.explicit.lazy"):
        config(tmp_path, selected, **{"fem.scheme": "implicit", "fem.explicit.lazy": {}})
