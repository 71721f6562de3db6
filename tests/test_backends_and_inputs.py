"""Backends give bitwise the same REVs; inconsistent inputs and unsafe requests exit 2."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from femdem_cli.config.base import load_config
from femdem_cli.config.revs import GenerateConfig
from femdem_cli.errors import InputError
from femdem_cli.experiments.generate import run_generate
from femdem_cli.experiments.select import run_select
from femdem_cli.io.h5 import reseal

ROOT = Path(__file__).resolve().parents[1]
TINY = ["count=3", "n_particles=24", "preparation.shake_diameters=5",
        "preparation.min_iterations=500"]


def positions(path):
    with h5py.File(path) as f:
        return {k: (f["revs"][k]["position"][()], f["revs"][k]["cell"][()]) for k in f["revs"]}


def test_serial_threads_and_dask_give_identical_revs(tmp_path):
    out = {}
    for kind, workers in (("serial", 1), ("threads", 2), ("dask", 2)):
        cfg = load_config(ROOT / "configs/smoke/revs.yaml", GenerateConfig,
                          TINY + [f"executor.kind={kind}", f"executor.workers={workers}"])
        run_generate(cfg, tmp_path / f"{kind}.h5")
        out[kind] = positions(tmp_path / f"{kind}.h5")
    for kind in ("threads", "dask"):
        assert out[kind].keys() == out["serial"].keys()
        for k in out["serial"]:
            assert np.array_equal(out[kind][k][0], out["serial"][k][0]), (kind, k)
            assert np.array_equal(out[kind][k][1], out["serial"][k][1]), (kind, k)


def test_rev_group_missing_an_attribute_exits_2(cli, tmp_path, smoke_files):
    sel = tmp_path / "s.h5"
    shutil.copy(smoke_files[1], sel)
    with h5py.File(sel, "a") as f:
        del f["revs/PF-A"].attrs["kn"]
    r = cli("dem-biaxial", ROOT / "configs/smoke/dem_biaxial.yaml", "--revs", sel, "--out",
            tmp_path / "bx.h5")
    assert r.exit_code == 2, r.output
    assert "PF-A" in r.output and "kn" in r.output


def test_summary_naming_a_missing_group_exits_2(cli, tmp_path, smoke_files):
    revs = tmp_path / "r.h5"
    shutil.copy(smoke_files[0], revs)
    with h5py.File(revs, "a") as f:
        del f["revs/002"]
    r = cli("select", revs, "--out", tmp_path / "s.h5")
    assert r.exit_code == 2 and "002" in r.output and "inconsistent" in r.output


def test_select_leaves_out_revs_not_in_equilibrium(tmp_path):
    cfg = load_config(ROOT / "configs/smoke/revs.yaml", GenerateConfig,
                      TINY[1:] + ["count=8", "executor.kind=serial"])
    src = tmp_path / "r.h5"
    run_generate(cfg, src)
    with h5py.File(src) as f:
        ids = [x.decode() for x in f["summary"]["id"]]
    chosen = {r["id"] for r in run_select(src, tmp_path / "a.h5")}
    victim = sorted(chosen)[0]
    with h5py.File(src, "a") as f:
        summ = f["summary"][()]
        summ["equilibrium"][ids.index(victim)] = False
        f["summary"][...] = summ
        reseal(f["summary"])  # a deliberate edit, not damage (which readers refuse)
    again = {r["id"] for r in run_select(src, tmp_path / "b.h5")}
    assert victim not in again and len(again) == 6
    with h5py.File(tmp_path / "b.h5") as f:
        assert f.attrs["excluded_not_in_equilibrium"] == 1


def test_demo_refuses_a_folder_it_did_not_make(cli, tmp_path):
    folder = tmp_path / "precious"
    folder.mkdir()
    (folder / "revs.h5").write_bytes(b"results")
    r = cli("demo", "--out", folder, "-q")
    assert r.exit_code == 2 and "not a demo folder" in r.output
    assert (folder / "revs.h5").read_bytes() == b"results"


def test_unstable_time_step_needs_allow_unstable(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text("dem: {integrator: gear3, f_dt: 0.1}\n")
    with pytest.raises(InputError, match=r"g\.yaml:1: dem: .*stable limit 0.05 of gear3"):
        load_config(p, GenerateConfig)
    cfg = load_config(p, GenerateConfig, ["dem.allow_unstable=true"])
    assert cfg.dem.f_dt == 0.1


def test_an_interrupt_hidden_behind_a_lock_error_is_raised_as_the_interrupt():
    """Ctrl-C inside a lock's acquire/release (dask's as_completed) surfaces as a RuntimeError
    raised while handling it: pmap re-raises the interrupt, so the run exits 130, not 3."""
    from femdem_cli.errors import Terminated
    from femdem_cli.parallel.dask_client import reraise_interrupt

    for interrupt in (KeyboardInterrupt(), Terminated()):
        try:
            try:
                raise interrupt
            except KeyboardInterrupt:
                raise RuntimeError("cannot release un-acquired lock")
        except RuntimeError as exc:
            with pytest.raises(type(interrupt)):
                reraise_interrupt(exc)
    try:  # an error with no interrupt behind it is left to its caller
        try:
            raise ValueError("x")
        except ValueError:
            raise RuntimeError("y")
    except RuntimeError as exc:
        assert reraise_interrupt(exc) is None
