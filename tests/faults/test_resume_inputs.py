"""--resume checks what decides the answer (issue 19, item 8): a result records the content
hashes of the input files it read (``io/inputs.py``), and a resume whose inputs changed since
is exit 2 in one line naming the input; the same bytes, copied elsewhere or touched, resume.
Interrupted runs are made the way the kill-and-resume tests make them (a signal to the CLI,
or a KeyboardInterrupt at a chosen moment in this process)."""

from __future__ import annotations

import os
import shutil
import signal

import h5py
import pytest

from femdem_cli.errors import InputError
from femdem_cli.io.inputs import ATTR
from tests.faults.conftest import BX, SMOKE, sets
from tests.faults.helpers import here, one_line, run
from tests.faults.test_kill_resume import kill_after, status


@pytest.fixture(scope="session")
def other_selected(tmp_path_factory, reference_revs):
    """The six labelled REVs of another population (GEN, not the smoke one): same labels,
    other grains."""
    from femdem_cli.experiments.select import run_select

    out = tmp_path_factory.mktemp("other") / "selected.h5"
    run_select(reference_revs, out)
    return out


def replace(path, by) -> None:
    """Put ``by``'s bytes at ``path`` as a new file (new inode and time, as `cp` over it)."""
    tmp = path.with_name(path.name + ".new")
    shutil.copyfile(by, tmp)
    os.replace(tmp, path)


def test_dem_biaxial_resume_refuses_other_revs_and_takes_the_same_bytes(tmp_path, smoke_files,
                                                                        other_selected):
    revs = tmp_path / "selected.h5"
    shutil.copyfile(smoke_files[1], revs)
    out = tmp_path / "bx.h5"
    args = ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", revs, "--out", out, *sets(BX)]
    rc, err = kill_after(args, "peak", 1, 0.0, signal.SIGINT)
    assert rc == 130, err
    with h5py.File(out, "r") as f:
        assert ATTR in f.attrs and f.attrs["status"] == "interrupted"
    before = out.read_bytes()

    replace(revs, other_selected)                 # another REV set under the same name
    r = here(*args, "--resume", "--set", "executor.kind=process", "-j", "2")
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert str(revs) in line and "changed since the run" in line
    assert out.read_bytes() == before              # refused before anything was written

    elsewhere = tmp_path / "copy" / "selected.h5"  # the original bytes, under another path
    elsewhere.parent.mkdir()
    shutil.copyfile(smoke_files[1], elsewhere)
    r = here(*args[:3], elsewhere, *args[4:], "--resume")
    assert r.returncode in (0, 1), r.stderr        # 1: a test failed, recorded in the file
    assert status(out) in ("completed", "partial")
    with h5py.File(out, "r") as f:
        assert len(f["runs"]) + len(f["failures"]) == 6


def _interrupted_fem(cfg, out, after_rows: int = 2):
    """A fem-biaxial run stopped by Ctrl-C when it appends row ``after_rows`` (row 0: the
    initial state)."""
    from femdem_cli.experiments import fem_biaxial as runner
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial

    real = runner.FemWriter.append
    calls = [0]

    def stopping(self, *a, **k):
        calls[0] += 1
        if calls[0] > after_rows:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    runner.FemWriter.append = stopping
    try:
        with pytest.raises(KeyboardInterrupt):
            run_fem_biaxial(cfg, out)
    finally:
        runner.FemWriter.append = real


def _fem_cfg(tmp_path, revs):
    import yaml

    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig

    d = yaml.safe_load((SMOKE / "fem_homogeneous.yaml").read_text())
    d["revs"] = str(revs)
    d["loading"]["max_axial_strain"] = 0.002
    p = tmp_path / "fem.yaml"
    p.write_text(yaml.safe_dump(d))
    return load_config(p, FemBiaxialConfig)


def test_fem_biaxial_resume_refuses_other_revs_and_takes_them_touched(tmp_path, smoke_files,
                                                                      other_selected):
    from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
    from femdem_cli.io.fem_file import read_fem

    revs = tmp_path / "selected.h5"
    shutil.copyfile(smoke_files[1], revs)
    cfg = _fem_cfg(tmp_path, revs)
    out = tmp_path / "fem.h5"
    _interrupted_fem(cfg, out)
    assert read_fem(out).status == "interrupted"
    before = out.read_bytes()

    replace(revs, other_selected)
    with pytest.raises(InputError, match="changed since the run") as exc:
        run_fem_biaxial(cfg, out, resume=True)
    assert str(exc.value).startswith(f"{revs}:") and "\n" not in str(exc.value)
    assert out.read_bytes() == before

    replace(revs, smoke_files[1])                  # the same bytes again, a new file
    os.utime(revs, (1e9, 1e9))
    other = cfg.model_copy(update={"executor": cfg.executor.model_copy(
        update={"kind": "threads", "workers": 2})})  # the executor never decides
    assert run_fem_biaxial(other, out, resume=True) == "completed"


def test_sweep_resume_refuses_a_replaced_revs_file(tmp_path, smoke_files, other_selected,
                                                   monkeypatch):
    import yaml

    from femdem_cli.config.base import load_config
    from femdem_cli.config.sweep import SweepConfig
    from femdem_cli.experiments import sweep as sweep_mod

    revs = tmp_path / "selected.h5"
    shutil.copyfile(smoke_files[1], revs)
    data = {"name": "t", "experiment": "dem-biaxial",
            "base": {"revs": str(revs), "labels": ["PF-A"], "IN": 1.0e-3,
                     "max_axial_strain": 0.004, "sample_every": 2.0e-4,
                     "executor": {"kind": "serial", "workers": 1}},
            "runs": [{"name": "f0.2", "set": {"dem.f_dt": 0.2}}],
            "reference": {"name": "ref", "set": {"dem.f_dt": 0.05}}}
    cfg_path = tmp_path / "sweep.yaml"
    cfg_path.write_text(yaml.safe_dump(data, sort_keys=False))
    cfg = load_config(cfg_path, SweepConfig)
    real = sweep_mod.run_one
    calls = []

    def stop_at_second(run, *a, **k):
        calls.append(run.name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(run, *a, **k)

    out = tmp_path / "s.h5"
    monkeypatch.setattr(sweep_mod, "run_one", stop_at_second)
    with pytest.raises(Exception, match="keeps 1 finished item"):
        sweep_mod.run_sweep(cfg, out, config_path=cfg_path)
    monkeypatch.setattr(sweep_mod, "run_one", real)
    before = out.read_bytes()

    replace(revs, other_selected)   # the reference tested one REV set, the rest would another
    with pytest.raises(InputError, match="changed since the run"):
        sweep_mod.run_sweep(cfg, out, config_path=cfg_path, resume=True)
    assert out.read_bytes() == before

    replace(revs, smoke_files[1])
    rows = sweep_mod.run_sweep(cfg, out, config_path=cfg_path, resume=True, workers=2)
    assert [r["name"] for r in rows] == ["ref", "f0.2"] and all(r["finished"] for r in rows)


def test_fem_biaxial_resumes_with_its_revs_given_by_another_path(tmp_path, smoke_files):
    """Issue 29 item 5: a run started with `--revs selected.h5` (relative) resumes with
    `--revs /abs/selected.h5` or a copy elsewhere (docs/cli.md: the same bytes resume), and with
    another fem.checkpoint_every (it changes no number); a key that changes the numbers is
    refused naming it and both values."""
    import yaml

    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig
    from femdem_cli.io.fem_file import read_fem

    shutil.copyfile(smoke_files[1], tmp_path / "selected.h5")
    d = yaml.safe_load((SMOKE / "fem_homogeneous.yaml").read_text())
    d["loading"]["max_axial_strain"] = 0.002
    conf = tmp_path / "fem.yaml"
    conf.write_text(yaml.safe_dump(d))
    out = tmp_path / "fem.h5"
    cwd = os.getcwd()
    os.chdir(tmp_path)   # the path as a user types it, relative to where the run starts
    try:
        _interrupted_fem(load_config(conf, FemBiaxialConfig, ["revs=selected.h5"]), out)
    finally:
        os.chdir(cwd)
    assert read_fem(out).status == "interrupted"
    before = out.read_bytes()

    elsewhere = tmp_path / "copy" / "selected.h5"
    elsewhere.parent.mkdir()
    shutil.copyfile(smoke_files[1], elsewhere)
    args = ["fem-biaxial", conf, "--out", out, "--resume", "-q"]
    r = run(*args, "--revs", elsewhere, "--set", "loading.max_axial_strain=0.003")
    assert r.returncode == 2, r.stderr
    assert one_line(r.stderr) == (
        f"error: {out}: was written with a different config: loading.max_axial_strain (0.002 "
        "in the file, 0.003 now); cannot --resume it (pass --overwrite to start again)")
    assert out.read_bytes() == before

    r = run(*args, "--revs", tmp_path / "selected.h5", "--set", "fem.checkpoint_every=0")
    assert r.returncode == 0, r.stderr
    assert read_fem(out).status == "completed"
