"""`femdem bench --quick`: one run of the real command (module fixture), and what its JSON must
be: every figure of SPEC 13 measured (present, finite, positive), each derived figure the
ratio it says it is of the figures beside it, and the coupled and explicit figures taken over
their own runs. Never a timing against a threshold: a loaded machine moves any fixed bound."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest
import yaml

PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper"
# one worker runs them all, so that the bench runs once (--dist loadgroup)
pytestmark = pytest.mark.xdist_group("bench")


@pytest.fixture(scope="module")
def bench(tmp_path_factory, warm_kernels):
    """(the JSON of one ``femdem bench --quick``, the seconds the command took)."""
    from typer.testing import CliRunner

    import femdem_cli.cli  # noqa: F401  (registers every subcommand)
    from femdem_cli.commands.common import app

    out = tmp_path_factory.mktemp("bench") / "bench.json"
    t0 = time.perf_counter()
    r = CliRunner().invoke(app, ["bench", "--quick", "--out", str(out), "-q"])
    outer = time.perf_counter() - t0
    assert r.exit_code == 0, r.output
    return json.loads(out.read_text()), outer


def _measured(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def test_every_dem_figure_is_measured_and_each_ratio_is_of_its_figures(bench):
    res, _ = bench
    assert res["machine"]["cores"] >= 1 and res["threads"] >= 1
    for key in ("dem_step_us", "batched_rev_steps_per_s", "batched_rev_steps_per_s_4",
                "batched_rev_steps_per_s_4_1thread", "single_rev_steps_per_s_1thread",
                "parallel_efficiency", "fe_iteration_ms", "dem_biaxial_s", "rev_call_s"):
        assert _measured(res[key]), key
    assert res["dem_biaxial_steps"] > 0
    # the quick batch is of 4 REVs: the headline figures are that batch's
    assert res["batched_rev_steps_per_s"] == res["batched_rev_steps_per_s_4"]
    assert res["parallel_efficiency"] == res["parallel_efficiency_4"]
    assert res["batch_cost_ratio"] == pytest.approx(
        res["single_rev_steps_per_s_1thread"] / res["batched_rev_steps_per_s_4_1thread"])
    # one REV's speed measured twice (a bare engine step, REV calls through rev_point, the
    # size series' first figure): the bench reports the ratios; their values are timings
    assert set(res["dem_step_us_by_n"]) == {"100", "400"}          # the REV and its 2 x 2 tiling
    per = res["dem_step_ns_per_particle_by_n"]
    for n, us in res["dem_step_us_by_n"].items():
        assert _measured(us) and per[n] == pytest.approx(1e3 * us / int(n))
    assert res["dem_step_per_particle_ratio"] == pytest.approx(per["400"] / per["100"])
    assert res["single_rev_vs_step_ratio"] == pytest.approx(
        res["single_rev_steps_per_s_1thread"] * res["dem_step_us"] / 1e6)
    assert res["dem_step_repeat_ratio"] == pytest.approx(
        res["dem_step_us_by_n"]["100"] / res["dem_step_us"])
    assert res["rev_call_ms"] == pytest.approx(1e3 * res["rev_call_s"])
    assert 0 < res["rev_state_bytes"] <= res["rev_state_target_bytes"]
    assert res["rev_contacts_pairs"] > res["n_particles"]           # a dense packing
    for key in ("load_average_before", "load_average_after", "load_average_end"):
        assert len(res[key]) == 3 and all(x >= 0 for x in res[key]), key


def test_the_coupled_figures_are_of_the_coupled_run(bench):
    res, outer = bench
    run, tr = res["fem_dem_run"], res["state_transfer"]
    assert run["status"] == "completed" and run["gauss_points"] == 8
    assert run["iterations"] >= 2                     # a predictor and a check at least
    # every iterate runs 8 REVs for at least min_iterations (500) steps, plus tangent runs
    assert run["particle_steps"] >= 8 * res["n_particles"] * 500 * run["iterations"]
    # the rates are over the run's own time, a part of what the command took
    assert _measured(run["wall_s"]) and _measured(tr["resident_s"]) and _measured(tr["shipped_s"])
    assert run["wall_s"] + tr["resident_s"] + tr["shipped_s"] < outer
    assert res["fem_dem_particle_steps_per_s"] == pytest.approx(run["particle_steps"] / run["wall_s"])
    assert res["fem_dem_iterations_per_s"] == pytest.approx(run["iterations"] / run["wall_s"])
    from femdem_cli.experiments.bench_coupled import PAPER_PARTICLE_STEPS

    assert res["paper_scale_estimate_h"] == pytest.approx(
        PAPER_PARTICLE_STEPS / res["fem_dem_particle_steps_per_s"] / 3600)
    assert tr["shipping_overhead"] == pytest.approx(tr["shipped_s"] / tr["resident_s"] - 1)
    # both directions of every REV's state, at each of the 8 Gauss points
    assert tr["state_bytes_per_call"] == 2 * 8 * res["rev_state_bytes"]


def test_the_paper_estimate_counts_the_calls_of_the_paper_config(bench):
    """The call count behind ``fem_dem_paper_estimate_h`` against the paper's homogeneous
    config and the law's own number of perturbation runs (the bench said 4; DemLaw runs one per
    component of its symmetric basis), with the bench's stated 3 Newton iterations a step."""
    from femdem_cli.coupling.rev_law import _SYM

    res, _ = bench
    cfg = yaml.safe_load((PAPER / "fem_homogeneous_CN-A.yaml").read_text())
    mesh, fem = cfg["mesh"], cfg["fem"]
    gauss_points = 4 * mesh["nx"] * mesh["ny"]                                    # Q8: 2 x 2
    steps = round(cfg["loading"]["max_axial_strain"] * mesh["height"] / fem["initial_step"])
    assert res["fem_dem_paper_calls"] == gauss_points * (
        steps * 3 + fem["tangent"]["n_steps"] * len(_SYM))
    # the calls at the measured call time, spread over the threads (efficiency at most 1)
    assert res["fem_dem_paper_estimate_h"] == pytest.approx(
        res["fem_dem_paper_calls"] * res["rev_call_s"]
        / (res["threads"] * min(res["parallel_efficiency"], 1.0)) / 3600)


def test_the_explicit_figures_are_of_the_explicit_run(bench):
    res, outer = bench
    run, prof = res["explicit_run"], res["explicit_call_profile"]
    assert run["status"] == "completed" and run["gauss_points"] == 8
    assert res["explicit_strain"] == pytest.approx(0.002, rel=1e-6)   # the quick run's strain
    assert 0 < run["kernel_s"] and run["wall_s"] < outer and run["particle_steps"] > 0
    # the projection to 8 % adds the rest of the strain at the measured cost: more than the run
    assert res["explicit_paper_scale_min"] * 60 > run["wall_s"]
    assert res["explicit_floor_ratio"] == pytest.approx(
        res["explicit_paper_scale_min"] * 60 / res["explicit_floor_s"])
    # a macro step's time, split: the law's call (inside the kernel and outside), FE, the rest
    assert prof["macro_steps"] == run["macro_steps"] > 0
    assert prof["ms_per_macro_step"] == pytest.approx(1e3 * run["wall_s"] / run["macro_steps"])
    assert prof["dem_kernel_ms"] + prof["law_outside_kernel_ms"] == pytest.approx(prof["law_call_ms"])
    assert prof["law_call_ms"] + prof["fe_ms"] + prof["rest_ms"] == pytest.approx(
        prof["ms_per_macro_step"])
    assert res["explicit_call_points"] == 8 and res["explicit_call_steps"] > 0
    assert 0 < res["explicit_call_kernel_ms"] and _measured(res["explicit_call_ms"])
    assert res["explicit_call_overhead_fraction"] == pytest.approx(
        1 - res["explicit_call_kernel_ms"] / res["explicit_call_ms"])


def test_the_localised_figures_are_of_their_runs(bench):
    """The past-the-peak keys: each ratio is its run's particle-steps over the floor of that
    run (both runs to the same strain, over the same points), the lazy run's share recorded."""
    res, _ = bench
    full, lazy = res["explicit_localised"], res["explicit_localised_lazy"]
    for run in (full, lazy):
        assert run["status"] == "completed" and run["elements"] == 2
        assert run["strain"] == pytest.approx(0.001, rel=1e-6)     # the quick run's
        assert run["floor_ratio"] == pytest.approx(run["particle_steps"]
                                                   / run["floor_particle_steps"])
    assert lazy["floor_particle_steps"] == pytest.approx(full["floor_particle_steps"])
    assert res["explicit_localised_floor_ratio"] == full["floor_ratio"]
    assert res["explicit_localised_lazy_floor_ratio"] == lazy["floor_ratio"]
    assert 0 <= lazy["lazy_share_past_peak"] <= 1 or math.isnan(lazy["lazy_share_past_peak"])
    assert math.isfinite(res["explicit_localised_lazy_rms"])
