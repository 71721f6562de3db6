"""`femdem fem-biaxial`: smoke configs, file layout, exit codes, --resume."""

from pathlib import Path

import h5py
import numpy as np
import pytest
import typer
import yaml
from typer.testing import CliRunner

import femdem_cli.commands.fem_biaxial  # noqa: F401  (registers the command)
from femdem_cli.commands.common import app
from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.fem.materials_elastic import LinearElastic
from femdem_cli.io.fem_file import read_fem

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke" / "fe_elastic.yaml"


def cli():
    """A group app holding the registered commands (a lone Typer command has no subcommand name)."""
    group = typer.Typer()
    group.callback()(lambda: None)
    group.registered_commands.extend(app.registered_commands)
    return group


def invoke(*args):
    return CliRunner().invoke(cli(), [str(a) for a in args])


def write_cfg(tmp_path, **changes):
    data = yaml.safe_load(SMOKE.read_text())
    for key, value in changes.items():
        cur = data
        *head, last = key.split(".")
        for h in head:
            cur = cur.setdefault(h, {})
        cur[last] = value
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_smoke_elastic_run_writes_the_fem_layout(tmp_path):
    out = tmp_path / "fe.h5"
    r = invoke("fem-biaxial", SMOKE, "--out", out, "-q")
    assert r.exit_code == 0, r.output
    assert "completed" in r.output
    with h5py.File(out) as f:
        assert f.attrs["kind"] == "fem_biaxial" and f.attrs["status"] == "completed"
        assert f.attrs["sign_convention"] == "tension_positive"
        assert f["mesh/nodes"].shape == (181, 2) and f["mesh/elements"].shape == (50, 8)
        assert f["mesh/gauss_points"].shape == (200, 2) and f["mesh/element_rev"].shape == (50,)
        k = f["steps/axial_strain"].shape[0]
        for name in ("q_over_p", "volumetric_strain", "top_force", "iterations", "step_size",
                     "ED", "EF", "wall_time", "dem_steps"):
            assert f["steps"][name].shape == (k,)
        assert f["fields/displacement"].shape == (k, 181, 2)
        assert f["fields/gp_stress"].shape == (k, 200, 2, 2)
        for name in ("gp_dev_strain", "gp_cn", "gp_localisation"):
            assert f["fields"][name].shape == (k, 200)
    res = read_fem(out)
    s = res.steps
    assert s["axial_strain"][0] == 0 and s["top_force"][0] == pytest.approx(1.0)
    assert s["axial_strain"][-1] == pytest.approx(0.01, rel=1e-12)
    assert np.all(s["ED"][1:] <= 0.01) and np.all(s["EF"][1:] <= 0.02)
    # linear elastic, homogeneous: q/σ0 ≈ E/(1−ν²)·ε_a/σ0 for small strain
    assert s["q_over_p"][-1] == pytest.approx(400 / (1 - 0.04) * 0.01, rel=0.02)
    assert np.all(res.fields["gp_localisation"] > 0)          # elastic: elliptic everywhere
    assert np.all(np.isnan(res.fields["gp_cn"]))
    assert out.with_suffix(".xdmf").exists()


def test_default_out_and_refusal_to_overwrite(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = write_cfg(tmp_path, **{"loading.max_axial_strain": 0.001})
    assert invoke("fem-biaxial", cfg, "-q").exit_code == 0
    out = tmp_path / "results" / "fem_smoke-fe-elastic.h5"
    assert out.exists()
    r = invoke("fem-biaxial", cfg, "-q")
    assert r.exit_code == 2 and "--overwrite" in r.output
    assert invoke("fem-biaxial", cfg, "-q", "--overwrite").exit_code == 0


@pytest.mark.parametrize("changes,key", [
    ({"mesh.nx": 0}, "mesh.nx"),
    ({"mesh.width": -1.0}, "mesh.width"),
    ({"pattern": {"kind": "imperfection", "labels": ["s", "w"], "element": [5, 0]}}, "pattern.element"),
    ({"pattern": {"kind": "checkerboard", "labels": ["s"]}}, "pattern.labels"),
    ({"pattern": {"kind": "map", "rows": [["a"] * 5] * 9}}, "pattern.rows"),
    ({"pattern": {"kind": "spiral"}}, "pattern.kind"),
    ({"mesh.nz": 3}, "mesh.nz"),
    ({"fem.min_step": 1e-3}, "min_step"),
    ({"fem.ED": None, "fem.EF": None}, "ED and EF cannot both be null"),
    ({"material": {"kind": "neo_hookean", "E": 1.0, "nu": 0.3}}, "material.E"),
])
def test_bad_mesh_pattern_or_range_exits_2_naming_the_key(tmp_path, changes, key):
    r = invoke("fem-biaxial", write_cfg(tmp_path, **changes), "--out", tmp_path / "x.h5")
    assert r.exit_code == 2, r.output
    assert key in r.output
    assert not (tmp_path / "x.h5").exists()


def test_set_override_is_validated(tmp_path):
    r = invoke("fem-biaxial", SMOKE, "--out", tmp_path / "x.h5", "--set", "mesh.ny=0")
    assert r.exit_code == 2 and "--set mesh.ny" in r.output


def test_dem_material_without_a_rev_file_exits_2(tmp_path):
    cfg = write_cfg(tmp_path, material={"kind": "dem"})
    assert load_config(cfg, FemBiaxialConfig).material.kind == "dem"
    r = invoke("fem-biaxial", cfg, "--out", tmp_path / "x.h5")
    assert r.exit_code == 2 and "needs a REV file" in r.output
    assert not (tmp_path / "x.h5").exists()


def test_stopped_run_exits_1_with_a_valid_file(tmp_path):
    # max_iterations 1 cannot converge (a step needs a predictor and a check): every step is
    # cut down to min_step and the run stops
    out = tmp_path / "x.h5"
    r = invoke("fem-biaxial", SMOKE, "--out", out, "-q", "--set", "fem.max_iterations=1")
    assert r.exit_code == 1, r.output
    res = read_fem(out)
    assert res.status == "min_step_reached" and "no convergence in 1 iterations" in res.cause
    assert res.n_steps == 1                                # the initial state only


class Interrupting(LinearElastic):
    """Raises KeyboardInterrupt at the n-th evaluation (a Ctrl-C mid-run)."""

    def __init__(self, E, nu, n):
        super().__init__(E, nu)
        self.left = n

    def evaluate(self, state, h):
        self.left -= 1
        if self.left < 0:
            raise KeyboardInterrupt
        return super().evaluate(state, h)


def run_and_cut(cfg, folder: Path) -> tuple[Path, Path]:
    """(ref.h5: ``cfg`` run whole, cut.h5: the same run stopped by a Ctrl-C in its tenth law
    call), both in ``folder``."""
    ref, out = folder / "ref.h5", folder / "cut.h5"
    run_fem_biaxial(cfg, ref)
    with pytest.raises(KeyboardInterrupt):
        run_fem_biaxial(cfg, out, law=Interrupting(400.0, 0.2, 9))
    assert read_fem(out).status == "interrupted"
    return ref, out


def test_resume_after_interruption_equals_uninterrupted(tmp_path):
    cfg = load_config(SMOKE, FemBiaxialConfig, ["fem.tangent.method=perturbation_averaged",
                                                "fem.tangent.n_steps=3"])
    ref, out = run_and_cut(cfg, tmp_path)
    # where the work runs is no part of what may be resumed (config.base.resume_key): the run
    # started serial continues on threads, and `sweep --resume -j 4` continues its fem run
    elsewhere = load_config(SMOKE, FemBiaxialConfig, ["fem.tangent.method=perturbation_averaged",
                                                      "fem.tangent.n_steps=3",
                                                      "executor.kind=threads",
                                                      "executor.workers=3"])
    assert run_fem_biaxial(elsewhere, out, resume=True) == "completed"
    a, b = read_fem(ref), read_fem(out)
    for k in ("axial_strain", "q_over_p", "volumetric_strain", "top_force", "iterations", "step_size"):
        assert np.array_equal(a.steps[k], b.steps[k]), k
    for k in ("displacement", "gp_stress", "gp_dev_strain", "gp_localisation"):
        assert np.array_equal(a.fields[k], b.fields[k]), k
    # the run totals count the steps made before the interruption too
    for k in ("newton_iterations_total", "step_cuts_total"):
        assert a.attrs[k] == b.attrs[k], k
    assert a.attrs["newton_iterations_total"] == int(np.sum(a.steps["iterations"]))
    r = invoke("fem-biaxial", SMOKE, "--out", out, "--resume", "--set", "fem.tangent.n_steps=3")
    assert r.exit_code == 0 and "already completed" in r.output


def _killed_at(cfg, out, row: int, monkeypatch) -> tuple[Path, int]:
    """Run cfg into out; return what a SIGKILL right after row ``row`` would leave on disk (a
    copy of the file at that moment) and how many times the whole file was written."""
    import shutil

    from femdem_cli.io import fem_file

    snap = out.with_name("killed.h5")
    real_append, real_write = fem_file.FemWriter.append, fem_file.FemWriter.write
    writes = [0]

    def append(self, *a, **k):
        dt = real_append(self, *a, **k)
        if self.n_rows == row + 1:
            shutil.copyfile(self.path, snap)
        return dt

    def write(self, *a, **k):
        writes[0] += 1
        return real_write(self, *a, **k)

    monkeypatch.setattr(fem_file.FemWriter, "append", append)
    monkeypatch.setattr(fem_file.FemWriter, "write", write)
    run_fem_biaxial(cfg, out)
    monkeypatch.undo()
    return snap, writes[0]


@pytest.mark.parametrize("every,rows_on_disk", [(0.0, 5), (3600.0, 1)])
def test_implicit_checkpoints_every_seconds_and_a_kill_resumes_bitwise(tmp_path, monkeypatch,
                                                                       every, rows_on_disk):
    """Implicit scheme: the file is written at most every fem.checkpoint_every seconds and at
    the end (0: after every step); a SIGKILL between writes leaves the last written file, and
    --resume from it redoes the rest to the same bits."""
    cfg = load_config(SMOKE, FemBiaxialConfig, [f"fem.checkpoint_every={every}"])
    ref = tmp_path / "ref.h5"
    snap, writes = _killed_at(cfg, ref, 4, monkeypatch)
    a = read_fem(ref)
    assert a.status == "completed" and a.n_steps > 5
    # every row written (row 0 and each step) and the final status; or the first and the end
    assert writes == (a.n_steps + 1 if every == 0 else 2)
    killed = read_fem(snap)
    assert killed.status == "interrupted" and killed.n_steps == rows_on_disk
    assert run_fem_biaxial(cfg, snap, resume=True) == "completed"
    b = read_fem(snap)
    skip = ("wall_time", "material_time", "fe_time", "io_time")
    for k in a.steps:
        if k not in skip:
            assert np.array_equal(a.steps[k], b.steps[k]), k
    for k in a.fields:   # gp_cn is NaN for a law without grains
        assert np.array_equal(a.fields[k], b.fields[k], equal_nan=True), k


def test_resume_refuses_a_different_config(tmp_path):
    out = tmp_path / "x.h5"
    assert invoke("fem-biaxial", SMOKE, "--out", out, "-q", "--set", "loading.max_axial_strain=0.001").exit_code == 0
    r = invoke("fem-biaxial", SMOKE, "--out", out, "--resume")
    assert r.exit_code == 2 and "different config" in r.output


def test_reader_rejects_foreign_and_truncated_files(tmp_path):
    from femdem_cli.errors import InputError
    p = tmp_path / "junk.h5"
    p.write_bytes(b"not hdf5")
    with pytest.raises(InputError, match="not a readable HDF5"):
        read_fem(p)
    q = tmp_path / "other.h5"
    with h5py.File(q, "w") as f:
        f.attrs["schema"] = "femdem/1"
        f.attrs["kind"] = "revs"
    with pytest.raises(InputError, match="expected 'fem_biaxial'"):
        read_fem(q)
