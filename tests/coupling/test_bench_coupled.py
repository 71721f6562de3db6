"""The coupled figures of `femdem bench` are what they say they are (ranges and identities,
never timings against a threshold)."""

from __future__ import annotations

import time
from pathlib import Path

import yaml

from femdem_cli.experiments.bench_coupled import PAPER_PARTICLE_STEPS, run_coupled_bench
from femdem_cli.io.revs_file import load_revs

PAPER = Path(__file__).resolve().parents[2] / "configs" / "paper"


def test_quick_coupled_bench(selected):
    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    t0 = time.perf_counter()
    res = run_coupled_bench(st, mat, quick=True)
    outer = time.perf_counter() - t0     # measured here, around the whole bench
    run = res["fem_dem_run"]
    assert run["status"] == "completed" and run["gauss_points"] == 8
    assert run["iterations"] >= 2                     # a predictor and a check at least
    # every iterate runs 8 REVs for at least min_iterations (500) steps, plus tangent runs
    assert run["particle_steps"] >= 8 * st.n * 500 * run["iterations"]
    # the rates are over the run's own time, a part of what the clock here saw (the state
    # transfer runs after it): faster than the particle-steps over the whole call, and the
    # paper-scale estimate shorter than those steps would take at that slower rate
    tr = res["state_transfer"]
    assert 0 < run["wall_s"] and run["wall_s"] + tr["resident_s"] + tr["shipped_s"] < outer
    assert res["fem_dem_particle_steps_per_s"] > run["particle_steps"] / outer
    assert res["fem_dem_iterations_per_s"] > run["iterations"] / outer
    slowest = run["particle_steps"] / outer
    assert 0 < res["paper_scale_estimate_h"] * 3600 < PAPER_PARTICLE_STEPS / slowest
    assert tr["resident_s"] > 0 and tr["shipped_s"] > 0 and tr["shipping_overhead"] > -1
    assert tr["state_bytes_per_call"] == 2 * 8 * sum(a.nbytes for a in st.to_arrays().values())


def test_paper_estimate_counts_the_calls_of_the_paper_config(selected):
    """The call count behind ``fem_dem_paper_estimate_h`` against the paper's homogeneous
    config and the law's own number of perturbation runs (the bench said 4; DemLaw runs one per
    component of its symmetric basis, 3), with the bench's stated 3 Newton iterations a step."""
    from femdem_cli.coupling.rev_law import _SYM
    from femdem_cli.experiments.bench import paper_fem_dem_estimate

    cfg = yaml.safe_load((PAPER / "fem_homogeneous_CN-A.yaml").read_text())
    mesh, fem = cfg["mesh"], cfg["fem"]
    gauss_points = 4 * mesh["nx"] * mesh["ny"]                                    # Q8: 2 x 2
    steps = round(cfg["loading"]["max_axial_strain"] * mesh["height"] / fem["initial_step"])
    perturbation_runs = len(_SYM)
    assert (gauss_points, steps, perturbation_runs) == (200, 320, 3)
    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    est = paper_fem_dem_estimate(st, mat, 1, 1.0, quick=True)
    assert est["fem_dem_paper_calls"] == gauss_points * (
        steps * 3 + fem["tangent"]["n_steps"] * perturbation_runs)
