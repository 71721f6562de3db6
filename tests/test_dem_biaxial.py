"""Pure DEM biaxial test on smoke REVs: servo accuracy, isochoric option, reproducibility."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.experiments.dem_biaxial import peak_and_residual, run_dem_biaxial
from femdem_cli.io.dem_biaxial_file import read_ranking, read_runs


def run(tmp_path, selected, name, **kw):
    base = dict(labels=["PF-A", "CN-B"], IN=1e-4, max_axial_strain=0.004, sample_every=1e-4,
                executor={"kind": "serial", "workers": 1})
    base.update(kw)
    cfg = DemBiaxialConfig(**base)
    out = tmp_path / name
    runs = run_dem_biaxial(cfg, out, revs=selected)
    return out, runs


@pytest.fixture(scope="module")
def stress_run(tmp_path_factory, smoke_files):
    return run(tmp_path_factory.mktemp("bx"), smoke_files[1], "bx.h5")


def test_servo_holds_lateral_stress(stress_run):
    out, runs = stress_run
    for r in read_runs(out):
        sxx = r["stress"][:, 0, 0]
        # SPEC 5: |sigma_xx + sigma0| <= 1% of sigma0 throughout, mean error <= 0.5% at IN 1e-4
        assert r["lateral_error_max"] <= 0.01, r["label"]
        assert r["lateral_error_mean"] <= 0.005, r["label"]
        assert np.max(np.abs(sxx + 1.0)) <= 0.01


def test_stress_ratio_rises_from_zero(stress_run):
    out, _ = stress_run
    for r in read_runs(out):
        q = r["q_over_p"]
        # sample 0 is the REV at rest: |q| within the preparation tolerance |s_ii + P| <= 1e-3 P
        assert abs(q[0]) <= 2e-3
        # loading branch: strictly increasing over the first samples (elastic regime)
        assert np.all(np.diff(q[:8]) > 0), q[:8]
        assert r["axial_strain"][0] == 0.0
        # a sample is taken at the first step past each multiple of sample_every (1e-4):
        # never before it, and at most one step's strain (rate * dt < 1e-6 here) after it
        lag = r["axial_strain"] - 1e-4 * np.arange(len(q))
        assert np.all(lag >= -1e-12) and np.all(lag < 1e-6)


def test_peak_and_residual_agree_with_curve(stress_run):
    out, _ = stress_run
    for r in read_runs(out):
        eps, q = r["axial_strain"], r["q_over_p"]
        assert r["peak_q"] == pytest.approx(q.max(), rel=1e-12)
        assert r["strain_at_peak"] == pytest.approx(eps[np.argmax(q)], rel=1e-12)
        # a 0.4% test is shorter than 4%: the residual is the mean over its last half, the
        # samples from 0.2% on (written out here, not taken from the code under test)
        tail = eps >= 0.002 - 1e-12
        assert tail.sum() >= 20  # half of the ~41 samples
        assert r["residual_q"] == pytest.approx(q[tail].mean(), rel=1e-12)
    ranks = read_ranking(out)
    peaks = {r["label"]: r["peak_q"] for r in read_runs(out)}
    assert ranks["strong"] == max(peaks, key=peaks.get)
    assert ranks["weak"] == min(peaks, key=peaks.get)


def test_process_pool_gives_identical_curves(tmp_path, smoke_files, stress_run):
    # the serial run of the fixture against a 2-worker spawn pool: bitwise the same curves
    out2, _ = run(tmp_path, smoke_files[1], "pool.h5", executor={"kind": "process", "workers": 2})
    a, b = read_runs(stress_run[0]), read_runs(out2)
    assert [r["label"] for r in a] == [r["label"] for r in b]
    for ra, rb in zip(a, b):
        assert np.array_equal(ra["stress"], rb["stress"])
        assert np.array_equal(ra["q_over_p"], rb["q_over_p"])


def test_constant_volume_keeps_area(tmp_path, smoke_files):
    out, _ = run(tmp_path, smoke_files[1], "cv.h5", lateral="constant_volume", labels=["CN-A"])
    (r,) = read_runs(out)
    # the cell area is exactly preserved per step; only round-off accumulates (~1e-16 per step)
    assert np.max(np.abs(r["volumetric_strain"])) < 1e-11
    assert np.isnan(r["lateral_error_max"])
    # not stress controlled: the lateral stress is free to change
    assert np.ptp(r["stress"][:, 0, 0]) > 1e-3


def test_peak_and_residual_on_a_sloped_tail():
    # peak 1.5 at 1%, then a straight softening line to the end: q(0.06) = 1.0, q(0.08) = 0.8.
    # The residual is the mean over the last 2% of strain, eps in [0.06, 0.08]: on a straight
    # line, the value at its middle, q(0.07) = 0.9. (A 3% window would give 0.95, a 1% one
    # 0.85, the last sample 0.8: a flat tail could not tell them apart.)
    eps = np.linspace(0, 0.08, 801)
    q = np.where(eps < 0.01, 150 * eps, 1.5 - 10 * (eps - 0.01))
    pr = peak_and_residual(eps, q, 0.08)
    assert pr["peak_q"] == pytest.approx(1.5, rel=1e-12)
    assert pr["strain_at_peak"] == pytest.approx(0.01, rel=1e-12)
    assert pr["residual_q"] == pytest.approx(0.9, rel=1e-9)


def test_residual_of_a_short_test_is_the_mean_over_its_last_half():
    # 3% < 4%: the window is the last half, eps in [0.015, 0.03]; on the line q = 2 - 20 eps
    # after a peak at 0.5%, its middle eps = 0.0225 gives 1.55
    eps = np.linspace(0, 0.03, 301)
    q = np.where(eps < 0.005, 380 * eps, 2.0 - 20 * eps)
    pr = peak_and_residual(eps, q, 0.03)
    assert pr["peak_q"] == pytest.approx(1.9, rel=1e-12)
    assert pr["strain_at_peak"] == pytest.approx(0.005, rel=1e-12)
    assert pr["residual_q"] == pytest.approx(1.55, rel=1e-9)


def test_file_layout(stress_run):
    out, _ = stress_run
    with h5py.File(out) as f:
        assert f.attrs["kind"] == "dem_biaxial" and f.attrs["status"] == "completed"
        g = f["runs/PF-A"]
        k = len(g["axial_strain"])
        assert g["stress"].shape == (k, 2, 2)
        for name in ("q_over_p", "volumetric_strain", "pf", "cn", "sliding_fraction"):
            assert g[name].shape == (k,)
        assert 0.5 < g["pf"][0] < 0.95 and 3.0 < g["cn"][0] < 6.0


def test_free_shear_holds_the_shear_stress_at_zero(tmp_path, smoke_files, stress_run):
    """``shear: free`` servoes sigma_xy to 0 (the cell shears, as a homogeneous FE specimen
    between smooth platens lets its Gauss points do); ``fixed`` keeps the cell's shear, so an
    anisotropic REV carries a shear stress under load. Same REV, same loading otherwise."""
    out, _ = run(tmp_path, smoke_files[1], "free.h5", shear="free", labels=["CN-B"])
    (free,) = read_runs(out)
    (fixed,) = [r for r in read_runs(stress_run[0]) if r["label"] == "CN-B"]
    sxy_free = np.abs(free["stress"][1:, 0, 1])        # under load (sample 0 is at rest)
    sxy_fixed = np.abs(fixed["stress"][1:, 0, 1])
    # the servo's tolerance is the lateral one (SPEC 5: 1 % of sigma0 at every step, mean 0.5 %)
    assert free["shear_error_max"] <= 0.01 and free["shear_error_mean"] <= 0.005
    assert np.max(np.abs(free["stress"][:, 0, 1])) <= 0.01   # released at rest already
    # this 40-disk REV carries -0.17 sigma0 of shear stress at rest in a fixed cell, and keeps it
    assert np.min(sxy_fixed) > 0.05 and np.min(sxy_fixed) > 5 * np.max(sxy_free)
    assert np.isnan(fixed["shear_error_max"])
    assert free["lateral_error_max"] <= 0.01             # the lateral servo unaffected
