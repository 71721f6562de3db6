"""femdem sweep: costs, errors against the reference, Pareto front, failures kept, resume."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.sweep import SweepConfig
from femdem_cli.errors import InputError
from femdem_cli.experiments import sweep as sweep_mod
from femdem_cli.io.sweep_metrics import curve_error, pareto_front
from femdem_cli.io.sweep_file import read_sweep

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------------------ metrics
def test_curve_error_constant_offset_over_the_common_range():
    ea = np.linspace(0.0, 0.02, 41)
    short = np.linspace(0.0, 0.01, 7)  # coarser and shorter: compared only up to 0.01
    rms, peak, end = curve_error(ea, 1 + 50 * ea, short, 1 + 50 * short + 0.1)
    assert rms == pytest.approx(0.1, rel=1e-12)
    assert peak == pytest.approx(0.1, rel=1e-12)
    assert end == pytest.approx(0.01)


def test_curve_error_of_a_sine_difference_is_its_rms():
    ea = np.linspace(0.0, 1.0, 2001)
    rms, peak, _ = curve_error(ea, np.zeros_like(ea), ea, 0.3 * np.sin(2 * np.pi * ea))
    assert rms == pytest.approx(0.3 / np.sqrt(2), rel=2e-3)  # 401 samples of a full period
    assert peak == pytest.approx(0.3, rel=1e-3)


def test_curve_error_without_overlap_is_nan():
    assert np.isnan(curve_error([0, 1], [0, 1], [2, 3], [0, 1])).all()
    assert np.isnan(curve_error([0, 1], [0, 1], [0.5], [0.5])).all()


def test_pareto_front_on_a_constructed_case():
    cost = [1, 2, 3, 4, 2, 0.5, 1]
    error = [4, 3, 1, 1, 3.5, np.nan, 0.1]
    finished = [True, True, True, True, True, True, False]
    # (4, 1) is dominated by (3, 1) (equal error, lower cost); (2, 3.5) by (2, 3); the NaN run and
    # the unfinished one (which would dominate everything) are never on the front
    assert pareto_front(cost, error, finished).tolist() == [True, True, True, False, False,
                                                            False, False]


def test_equal_points_do_not_dominate_each_other():
    assert pareto_front([1, 1], [2, 2], [True, True]).tolist() == [True, True]


# ------------------------------------------------------------------------------ planning
def _write(tmp_path, data, name="sweep.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _dem_sweep(tmp_path, selected, **over):
    data = {"name": "t", "experiment": "dem-biaxial",
            "base": {"revs": str(selected), "labels": ["PF-A"], "IN": 1.0e-3,
                     "max_axial_strain": 0.004, "sample_every": 2.0e-4,
                     "dem": {"LE": 2, "f_dt": 0.1, "allow_unstable": True},
                     "executor": {"kind": "serial", "workers": 1}},
            "runs": [{"name": "f0.2", "set": {"dem.f_dt": 0.2}},
                     {"name": "unstable", "set": {"dem.f_dt": 1.5}}],
            "reference": {"name": "ref", "set": {"dem.f_dt": 0.05}}}
    data.update(over)
    return _write(tmp_path, data)


def test_grid_names_reference_first_and_reuse(tmp_path):
    data = {"name": "g", "experiment": "dem-biaxial",
            "base": {"revs": "x.h5", "labels": ["PF-A"]},
            "grid": {"IN": [1e-3, 1e-4], "dem.LE": [1, 2]},
            "reference": {"name": "ignored", "set": {"IN": 1e-4, "dem.LE": 2}}}
    cfg = load_config(_write(tmp_path, data), SweepConfig)
    runs, _ = sweep_mod.plan(cfg, tmp_path / "sweep.yaml")
    names = [r.name for r in runs]
    # the reference equals a grid point, so that point is the reference and runs first
    assert names == ["IN=0.0001,LE=2", "IN=0.001,LE=1", "IN=0.001,LE=2", "IN=0.0001,LE=1"]
    assert [r.reference for r in runs] == [True, False, False, False]
    assert runs[0].config.IN == 1e-4 and runs[0].config.dem.LE == 2


def test_a_bad_override_is_refused_before_anything_runs(tmp_path, cli):
    data = {"name": "b", "experiment": "dem-biaxial", "base": {"revs": "x.h5", "labels": ["A"]},
            "runs": [{"name": "bad", "set": {"dem.f_dt": -1}}], "reference": "bad"}
    r = cli("sweep", _write(tmp_path, data), "--out", tmp_path / "s.h5")
    assert r.exit_code == 2
    assert "run bad" in r.output and "dem.f_dt" in r.output
    assert not (tmp_path / "s.h5").exists()


def test_set_overrides_one_dotted_key_of_set_and_grid(tmp_path, cli):
    data = {"name": "g", "experiment": "dem-biaxial",
            "base": {"revs": "x.h5", "labels": ["PF-A"]}, "set": {"dem.LE": 2},
            "grid": {"IN": [1e-3, 1e-4]}, "reference": {"name": "r", "set": {"IN": 1e-4}}}
    path = _write(tmp_path, data)
    cfg = load_config(path, SweepConfig, ["set.max_axial_strain=0.012", "grid.IN=[2.0e-4]",
                                          "name=h"])
    # the file's own set key stays; the grid key is replaced; a plain key as everywhere
    assert cfg.set == {"dem.LE": 2, "max_axial_strain": 0.012}
    assert cfg.grid == {"IN": [2.0e-4]} and cfg.name == "h"
    runs, _ = sweep_mod.plan(cfg, path)
    assert [(r.config.IN, r.config.max_axial_strain, r.config.dem.LE) for r in runs] == [
        (1e-4, 0.012, 2), (2e-4, 0.012, 2)]
    # on the command line: a bad value set that way is refused, naming the key, before anything
    r = cli("sweep", path, "--set", "set.dem.f_dt=-1", "--out", tmp_path / "s.h5")
    assert r.exit_code == 2 and "dem.f_dt" in r.output
    assert not (tmp_path / "s.h5").exists()


def test_an_unknown_base_key_names_the_key(tmp_path):
    data = {"name": "b", "experiment": "fem-biaxial", "base": {"name": "x", "meshh": {}},
            "runs": [{"name": "a"}], "reference": "a"}
    cfg = load_config(_write(tmp_path, data), SweepConfig)
    with pytest.raises(InputError, match="meshh: unknown key"):
        sweep_mod.plan(cfg, tmp_path / "sweep.yaml")


def test_reference_must_be_a_run(tmp_path):
    data = {"name": "b", "experiment": "dem-biaxial", "base": {"labels": ["A"]},
            "runs": [{"name": "a"}], "reference": "nope"}
    cfg = load_config(_write(tmp_path, data), SweepConfig)
    with pytest.raises(InputError, match="reference: 'nope' is not one of the runs"):
        sweep_mod.plan(cfg, tmp_path / "sweep.yaml")


# ------------------------------------------------------------------------------ real runs
def test_sweep_records_costs_errors_failures_and_pareto(tmp_path, smoke_files, cli):
    _, selected = smoke_files
    r = cli("sweep", _dem_sweep(tmp_path, selected), "--out", tmp_path / "s.h5", "-q")
    assert r.exit_code == 0, r.output
    s = read_sweep(tmp_path / "s.h5")
    rows = {row["name"]: row for row in s["summary"]}
    assert [row["name"] for row in s["summary"]] == ["ref", "f0.2", "unstable"]
    ref, ok, bad = rows["ref"], rows["f0.2"], rows["unstable"]
    assert ref["reference"] and ref["error_rms"] == 0.0 and ref["error_peak"] == 0.0
    assert ref["status"] == ok["status"] == "completed"
    # the coarser time step: fewer particle-steps (4x larger dt, settling included) and a
    # different curve, but one of the same material: well within 10 % of the peak
    assert 0 < ok["dem_steps"] < ref["dem_steps"]
    assert 0 < ok["error_rms"] <= ok["error_peak"] < 0.1 * ref["peak_q"]
    assert ok["common_strain"] == pytest.approx(0.004, rel=0.06)
    # the unstable one is a recorded failure with its cause, and the sweep went on after it
    assert bad["status"] == "failed" and "unstable" in bad["cause"]
    assert np.isnan(bad["error_rms"]) and not bad["pareto"]
    expect = pareto_front([x["dem_steps"] for x in s["summary"]],
                          [x["error_rms"] for x in s["summary"]],
                          [x["status"] == "completed" for x in s["summary"]])
    assert [x["pareto"] for x in s["summary"]] == expect.tolist() == [True, True, False]
    # each run's own result is kept beside the sweep, and the record says where
    assert (tmp_path / s["runs"]["ref"]["result"]).is_file()
    assert s["runs"]["f0.2"]["overrides"] == {"dem.f_dt": 0.2}
    assert s["attrs"]["reference"] == "ref"


def test_resume_does_not_rerun_recorded_runs(tmp_path, smoke_files, monkeypatch):
    _, selected = smoke_files
    cfg_path = _dem_sweep(tmp_path, selected)
    cfg = load_config(cfg_path, SweepConfig)
    real = sweep_mod.run_one
    calls = []

    def stop_at_third(run, *a, **k):
        calls.append(run.name)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(run, *a, **k)

    monkeypatch.setattr(sweep_mod, "run_one", stop_at_third)
    with pytest.raises(Exception, match="keeps 2 finished item"):
        sweep_mod.run_sweep(cfg, tmp_path / "s.h5", config_path=cfg_path)
    with h5py.File(tmp_path / "s.h5") as f:
        assert f.attrs["status"] == "interrupted" and sorted(f["runs"]) == ["f0.2", "ref"]
    calls.clear()
    monkeypatch.setattr(sweep_mod, "run_one", lambda run, *a, **k: (calls.append(run.name),
                                                                      real(run, *a, **k))[1])
    rows = sweep_mod.run_sweep(cfg, tmp_path / "s.h5", config_path=cfg_path, resume=True)
    assert calls == ["unstable"]
    fresh = sweep_mod.run_sweep(cfg, tmp_path / "fresh.h5", config_path=cfg_path)
    for a, b in zip(rows, fresh):
        assert a["name"] == b["name"] and a["status"] == b["status"]
        assert a["dem_steps"] == b["dem_steps"]
        np.testing.assert_array_equal(a["error_rms"], b["error_rms"])  # bitwise: DEM is deterministic


def test_a_changed_base_cannot_be_resumed(tmp_path, smoke_files):
    _, selected = smoke_files
    cfg_path = _dem_sweep(tmp_path, selected)
    cfg = load_config(cfg_path, SweepConfig)
    sweep_mod.run_sweep(cfg, tmp_path / "s.h5", config_path=cfg_path)
    changed = load_config(_dem_sweep(tmp_path, selected, name="t"), SweepConfig)
    changed.base["IN"] = 2.0e-3
    # the key named, dotted through the stored base, with both values (issue 29 item 5)
    with pytest.raises(InputError, match=r"different config: base\.IN \(0\.001 in the file, "
                                         r"0\.002 now\); cannot --resume"):
        sweep_mod.run_sweep(changed, tmp_path / "s.h5", config_path=cfg_path, resume=True)


def test_shipped_sweep_configs_plan(tmp_path):
    """Every shipped sweep config loads and plans (every run's config validates)."""
    paths = sorted((ROOT / "configs" / "sweeps").rglob("*.yaml"))
    assert len(paths) >= 12
    for p in paths:
        cfg = load_config(p, SweepConfig)
        runs, _ = sweep_mod.plan(cfg, p)
        assert sum(r.reference for r in runs) == 1, p
        assert len({r.name for r in runs}) == len(runs)


def test_a_run_that_stopped_early_is_compared_as_far_as_it_went():
    ea = np.linspace(0, 0.01, 11)
    rec = lambda status, n, off: {"status": status, "cause": "", "finished": status == "completed",
                                 "axial_strain": ea[:n], "q_over_p": 100 * ea[:n] + off,
                                 "wall_time": 1.0, "dem_steps": 10.0, "iterations": 1,
                                 "step_cuts": 0, "peak_q": 1.0, "reached_strain": ea[n - 1]}
    runs = [sweep_mod.Run(0, "ref", {}, None, True), sweep_mod.Run(1, "short", {}, None),
            sweep_mod.Run(2, "none", {}, None)]
    records = {"ref": rec("min_step_reached", 9, 0.0), "short": rec("min_step_reached", 5, 0.02),
               "none": {**rec("failed", 1, 0.0), "axial_strain": np.zeros(0),
                        "q_over_p": np.zeros(0)}}
    rows = {r["name"]: r for r in sweep_mod.summary_rows(runs, records)}
    assert rows["ref"]["error_rms"] == 0.0 and rows["ref"]["common_strain"] == pytest.approx(0.008)
    assert rows["short"]["error_rms"] == pytest.approx(0.02)
    assert rows["short"]["common_strain"] == pytest.approx(0.004)
    assert np.isnan(rows["none"]["error_rms"])
    assert not any(r["pareto"] for r in rows.values())   # none finished


def test_a_damaged_sweep_file_is_refused_by_plot_and_resume(tmp_path, smoke_files, cli):
    """One flipped bit in a finished sweep's summary: `plot` and `sweep --resume` both stop with
    exit 2 naming the file and the dataset (issue 19 item 4: before, --resume rewrote the
    summary from the damaged numbers and plot drew them)."""
    import h5py

    _, selected = smoke_files
    cfg = _dem_sweep(tmp_path, selected)
    out = tmp_path / "s.h5"
    assert cli("sweep", cfg, "--out", out, "-q").exit_code == 0
    with h5py.File(out, "r") as f:
        offset = f["summary"].id.get_offset()
    assert offset is not None                      # contiguous: its bytes are where we flip one
    data = bytearray(out.read_bytes())
    data[offset + 3] ^= 0x10
    out.write_bytes(bytes(data))
    before = out.read_bytes()
    for args in (("plot", out, "--out", tmp_path / "figs"), ("sweep", cfg, "--out", out, "--resume")):
        r = cli(*args)
        assert r.exit_code == 2, r.output
        lines = [ln for ln in r.output.strip().splitlines() if ln.strip()]
        assert len(lines) == 1 and str(out) in lines[0] and "summary" in lines[0], r.output
    assert out.read_bytes() == before
