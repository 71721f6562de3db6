"""The coupled figures of `femdem bench` are what they say they are (ranges and identities,
never timings against a threshold)."""

from __future__ import annotations

import numpy as np

from femdem_cli.experiments.bench_coupled import PAPER_PARTICLE_STEPS, run_coupled_bench
from femdem_cli.io.revs_file import load_revs


def test_quick_coupled_bench(selected):
    (_, st, mat, _), = load_revs(selected, ["CN-A"])
    res = run_coupled_bench(st, mat, quick=True)
    run = res["fem_dem_run"]
    assert run["status"] == "completed" and run["gauss_points"] == 8
    assert run["iterations"] >= 2                     # a predictor and a check at least
    # every iterate runs 8 REVs for at least min_iterations (500) steps, plus tangent runs
    assert run["particle_steps"] >= 8 * st.n * 500 * run["iterations"]
    rate = run["particle_steps"] / run["wall_s"]
    assert np.isclose(res["fem_dem_particle_steps_per_s"], rate)
    assert np.isclose(res["paper_scale_estimate_h"], PAPER_PARTICLE_STEPS / rate / 3600)
    assert np.isclose(res["fem_dem_iterations_per_s"], run["iterations"] / run["wall_s"])
    tr = res["state_transfer"]
    assert tr["resident_s"] > 0 and tr["shipped_s"] > 0
    assert np.isclose(tr["shipping_overhead"], tr["shipped_s"] / tr["resident_s"] - 1)
    assert tr["state_bytes_per_call"] == 2 * 8 * sum(a.nbytes for a in st.to_arrays().values())
