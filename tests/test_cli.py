"""The CLI end to end on smoke inputs: subcommands, exit codes, refusal to overwrite."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs/smoke"


def test_generate_and_select(cli, tmp_path):
    out = tmp_path / "revs.h5"
    r = cli("generate-revs", SMOKE / "revs.yaml", "--out", out, "--set", "count=6",
            "--set", "n_particles=30", "-q")
    assert r.exit_code == 0, r.output
    assert "6 REVs" in r.output and "PF" in r.output
    with h5py.File(out) as f:
        assert f.attrs["schema"] == "femdem/1" and f.attrs["kind"] == "revs"
        assert f.attrs["sign_convention"] == "tension_positive"
        assert len(f["summary"]) == 6 and len(f["revs"]) == 6
        assert "n_particles: 30" in f.attrs["config"]
    sel = tmp_path / "selected.h5"
    r = cli("select", out, "--out", sel)
    assert r.exit_code == 0, r.output
    assert "| PF-A |" in r.output and "| RS-B |" in r.output
    with h5py.File(sel) as f:
        assert f.attrs["kind"] == "selected"
        assert sorted(f["revs"]) == sorted(["PF-A", "PF-B", "CN-A", "CN-B", "RS-A", "RS-B"])
        ids = [f["revs"][k].attrs["source_id"] for k in f["revs"]]
        assert len(set(ids)) == 6
    assert sel.with_suffix(".table3.md").read_text().count("\n") == 8
    # refusing to overwrite, then --overwrite
    before = out.stat().st_mtime_ns
    r = cli("generate-revs", SMOKE / "revs.yaml", "--out", out)
    assert r.exit_code == 2 and "already exists" in r.output
    assert out.stat().st_mtime_ns == before


def test_bad_config_exits_2_naming_file_line_key(cli, tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("count: 3\nn_particles: 20\ndem:\n  frictoin: 0.4\n")
    r = cli("generate-revs", p, "--out", tmp_path / "x.h5")
    assert r.exit_code == 2
    assert f"{p}:4: dem.frictoin: unknown key" in r.output
    assert not (tmp_path / "x.h5").exists()
    r = cli("generate-revs", tmp_path / "missing.yaml")
    assert r.exit_code == 2 and "not found" in r.output
    r = cli("generate-revs", p, "--set", "count=-1")
    assert r.exit_code == 2 and "--set count=-1" in r.output


def test_wrong_and_truncated_hdf5_exit_2(cli, tmp_path, smoke_files):
    revs, selected = smoke_files
    r = cli("select", selected, "--out", tmp_path / "s.h5")  # a selected file is not a revs file
    assert r.exit_code == 2 and "'selected'" in r.output and "expected 'revs'" in r.output
    trunc = tmp_path / "trunc.h5"
    data = Path(revs).read_bytes()
    trunc.write_bytes(data[: len(data) // 3])
    r = cli("select", trunc, "--out", tmp_path / "s.h5")
    assert r.exit_code == 2 and str(trunc) in r.output
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.arange(3)
    r = cli("select", foreign, "--out", tmp_path / "s.h5")
    assert r.exit_code == 2 and "not a femdem result file" in r.output


def test_dem_biaxial_cli_and_unknown_label(cli, tmp_path, smoke_files):
    _, selected = smoke_files
    out = tmp_path / "bx.h5"
    r = cli("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", selected, "--out", out,
            "--set", "max_axial_strain=0.004", "--set", "sample_every=0.001")
    assert r.exit_code == 0, r.output
    with h5py.File(out) as f:
        assert f.attrs["kind"] == "dem_biaxial"
        assert sorted(f["runs"]) == ["CN-B", "PF-A"]
    r = cli("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", selected, "--out",
            tmp_path / "bx2.h5", "--set", 'labels=["CN-A", "XX-Z"]')
    assert r.exit_code == 2 and "XX-Z" in r.output
    assert not (tmp_path / "bx2.h5").exists()


def test_show_config_prints_resolved_values(cli):
    r = cli("show-config", SMOKE / "revs.yaml", "--set", "seed=11")
    assert r.exit_code == 0, r.output
    assert "seed: 11" in r.output and "kt_over_kn: 1.0" in r.output


def test_demo_runs_the_pipeline_at_toy_size(cli, tmp_path, warm_kernels):
    out = tmp_path / "demo"
    toy = []
    for kv in ("generate.count=6", "generate.n_particles=24",
               "generate.preparation.shake_diameters=5", "generate.executor.kind=serial",
               "dem_biaxial.max_axial_strain=0.004", "dem_biaxial.sample_every=0.001",
               "dem_biaxial.executor.kind=serial",
               "fem_homogeneous.loading.max_axial_strain=0.002",
               "fem_homogeneous.executor.kind=serial",
               "fem_explicit.loading.max_axial_strain=0.002",
               "fem_explicit.executor.kind=serial",
               "fem_imperfection.loading.max_axial_strain=0.002",
               "fem_imperfection.executor.kind=serial",
               "sweep.set={loading.max_axial_strain: 0.002, executor.kind: serial}"):
        toy += ["--set", kv]
    r = cli("demo", "--out", out, "-q", *toy)
    assert r.exit_code == 0, r.output
    six = {"PF-A", "PF-B", "CN-A", "CN-B", "RS-A", "RS-B"}
    with h5py.File(out / "revs.h5") as f:
        assert (f.attrs["kind"], f.attrs["status"]) == ("revs", "completed")
        assert len(f["summary"]) == 6 and len(f["revs"]) == 6
    with h5py.File(out / "selected.h5") as f:
        assert (f.attrs["kind"], f.attrs["status"]) == ("selected", "completed")
        assert set(f["revs"]) == six
    with h5py.File(out / "dem_biaxial.h5") as f:
        assert (f.attrs["kind"], f.attrs["status"]) == ("dem_biaxial", "completed")
        runs = f["runs"]
        assert set(runs) == six
        peaks = {k: float(runs[k].attrs["peak_q"]) for k in runs}
        # the ranking names the extremes of the stored peaks
        assert f.attrs["strong"] == max(peaks, key=peaks.get)
        assert f.attrs["weak"] == min(peaks, key=peaks.get)
        weak, strong = f.attrs["weak"], f.attrs["strong"]
        for k in runs:
            # each test ran to its final strain 0.4%; its last sample is at most one sample
            # interval (0.1%) short of it (protocols.biaxial may end at 0.4% before sampling it)
            assert 0.003 - 1e-12 <= runs[k]["axial_strain"][-1] < 0.004 + 1e-5, k
            assert len(runs[k]["axial_strain"]) in (4, 5), k
            assert runs[k].attrs["status"] == "completed"
    # FEM×DEM on the demo's own REVs: the weak one everywhere, and one weak element in strong
    for name, labels in (("demo-homogeneous", {weak}), ("demo-explicit", {weak}),
                         ("demo-imperfection", {weak, strong})):
        with h5py.File(out / f"fem_{name}.h5") as f:
            assert (f.attrs["kind"], f.attrs["status"]) == ("fem_biaxial", "completed"), name
            assert f["steps/axial_strain"][-1] == pytest.approx(0.002, rel=1e-9)
            assert {s.decode() for s in f["mesh/element_rev"][()]} == labels
            assert f.attrs["dem_steps_total"] > 0
    with h5py.File(out / "sweep.h5") as f:
        assert (f.attrs["kind"], f.attrs["status"]) == ("sweep", "completed")
        assert [r.decode() for r in f["summary"]["name"]] == ["reference", "min_iterations=0",
                                                              "min_iterations=1000"]
    figs = sorted(p.name for p in (out / "figures").iterdir())
    for name in ("dem_biaxial_strength.png", "fem_demo-imperfection_fields.png",
                 "compare_fig9-12_fem_demo-imperfection.png",
                 "compare_schemes_fem_demo-explicit.png", "sweep_pareto.png",
                 "sweep_failures.png"):
        assert name in figs, name
    assert any(n.startswith("compare_fig6_") for n in figs)
    assert all((out / "figures" / n).stat().st_size > 0 for n in figs)
    # a second demo into its own folder is allowed (it replaces its own output): its first
    # stages are enough to show it (the rest would only redo the run above)
    before = (out / "revs.h5").stat().st_mtime_ns
    stages = [a for k in ("dem_biaxial", "fem_homogeneous", "fem_explicit", "fem_imperfection",
                          "sweep") for a in ("--set", f"{k}=null")]
    r = cli("demo", "--out", out, "-q", *toy[:8], *stages)     # generate.* only
    assert r.exit_code == 0, r.output
    assert (out / "revs.h5").stat().st_mtime_ns > before
    with h5py.File(out / "revs.h5") as f:
        assert f.attrs["status"] == "completed"
    # and never into a folder it did not make
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    r = cli("demo", "--out", other, "-q", *toy)
    assert r.exit_code == 2 and "not a demo folder" in r.output
    assert (other / "keep.txt").read_text() == "mine"
