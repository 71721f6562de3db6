"""Bad input is never exit 3 (issue 19, item 7): sweep grid values that cannot name a run as
they are, a dask extra that is not installed, a cluster keyword dask does not take, a cluster
kind we do not know, a scheduler address nobody listens on. Each is exit 2, one line, before
any file is written."""

from __future__ import annotations

import shutil
import socket
import sys

import pytest
import yaml

from femdem_cli.config.base import load_config
from femdem_cli.config.sweep import SweepConfig
from femdem_cli.experiments.sweep import plan
from tests.faults.conftest import SMOKE
from tests.faults.helpers import one_line


def _sweep(tmp_path, grid, base=None):
    base = base or {"revs": str(tmp_path / "missing.h5"), "labels": ["CN-A"],
                    "max_axial_strain": 0.01, "executor": {"kind": "serial"}}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump({"name": "s", "experiment": "dem-biaxial", "base": base,
                                 "grid": grid, "reference": {"name": "ref", "set": {}}},
                                sort_keys=False))
    return p


def test_grid_values_that_are_lists_or_hold_a_slash_name_runs(tmp_path):
    p = _sweep(tmp_path, {"revs": ["a/b.h5", "../c d.h5"], "labels": [["CN-A"], ["RS-A"]]})
    runs, _ = plan(load_config(p, SweepConfig), p)
    names = [r.name for r in runs if not r.reference]
    assert names == ["revs=a_b.h5,labels=CN-A", "revs=a_b.h5,labels=RS-A",
                     "revs=.._c_d.h5,labels=CN-A", "revs=.._c_d.h5,labels=RS-A"]
    from femdem_cli.experiments.sweep import _fmt
    assert _fmt([1.0e-4, "x y"]) == "0.0001+x_y" and _fmt({"a": [1, 2]}) == "a_1+2"
    # the values themselves are what the runs get
    assert runs[1].overrides == {"revs": "a/b.h5", "labels": ["CN-A"]}


def test_grid_list_values_reach_the_runs_not_a_crash(cli, tmp_path):
    """Before: pydantic ValidationError in the name builder, exit 3. Now the sweep plans and
    the first run says its REV file is missing: exit 2."""
    p = _sweep(tmp_path, {"labels": [["CN-A"], ["RS-A"]]})
    r = cli("sweep", p, "--out", tmp_path / "s.h5", "-q")
    assert r.exit_code == 2, r.output
    assert "missing.h5: file not found" in one_line(r.output)


def test_grid_values_that_read_alike_are_refused_as_twice_given_names(cli, tmp_path):
    p = _sweep(tmp_path, {"revs": ["a/b.h5", "a_b.h5"]})
    r = cli("sweep", p, "--out", tmp_path / "s.h5", "-q")
    assert r.exit_code == 2
    # the file that gives them (issue 29: the line named no file)
    assert one_line(r.output) == f"error: {p}: runs: names given twice: revs=a_b.h5"
    assert not (tmp_path / "s.h5").exists()


def _dem(cli, tmp_path, smoke_files, executor: str):
    return cli("dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", smoke_files[1],
               "--set", f"executor={executor}", "--out", tmp_path / "bx.h5")


@pytest.mark.parametrize("module,executor", [
    ("dask_jobqueue", "{kind: dask, cluster: {kind: slurm, cores: 1, memory: 1GB}}"),
    ("dask.distributed", "{kind: dask, workers: 2}"),
])
def test_a_missing_dask_extra_names_the_extra(cli, tmp_path, smoke_files, monkeypatch, module,
                                              executor):
    monkeypatch.setitem(sys.modules, module, None)  # import raises ImportError
    r = _dem(cli, tmp_path, smoke_files, executor)
    assert r.exit_code == 2, r.output
    line = one_line(r.output)
    assert f"needs the optional package {module.split('.')[0]}" in line
    assert 'pip install ".[dask]"' in line
    assert not (tmp_path / "bx.h5").exists()


@pytest.mark.parametrize("cluster,expected", [
    ("{nosuch_keyword: 1}", "executor.cluster.nosuch_keyword: not a keyword of dask's LocalCluster"),
    ("{n_workers: 4}", "executor.cluster.n_workers: is set by executor.workers"),
    # without sbatch on PATH the run fails first on that, naming it (no silent wait)
    ("{kind: slurm, cores: 1, memory: 1GB, nosuch: 2}",
     "executor.cluster.nosuch: not a keyword of dask's SLURMCluster" if shutil.which("sbatch")
     else "slurm submits its workers with sbatch, which is not on PATH"),
])
def test_a_bad_cluster_keyword_is_one_line(cli, tmp_path, smoke_files, cluster, expected):
    r = _dem(cli, tmp_path, smoke_files, f"{{kind: dask, workers: 2, cluster: {cluster}}}")
    assert r.exit_code == 2, r.output
    assert expected in one_line(r.output)
    assert not (tmp_path / "bx.h5").exists()


def test_an_unknown_cluster_kind_is_refused_by_the_config(cli, tmp_path, smoke_files):
    r = cli("show-config", SMOKE / "dem_biaxial.yaml", "--set",
            "executor={kind: dask, cluster: {kind: nosuch}}")
    assert r.exit_code == 2, r.output
    assert "cluster.kind 'nosuch' is not one of local, slurm" in one_line(r.output)


def test_address_and_cluster_together_are_refused(cli, tmp_path, smoke_files):
    r = _dem(cli, tmp_path, smoke_files,
             "{kind: dask, address: 'tcp://127.0.0.1:1', cluster: {kind: local}}")
    assert r.exit_code == 2 and "not both" in one_line(r.output)


def test_an_address_nobody_listens_on_is_exit_2_before_any_file(cli, tmp_path, smoke_files):
    with socket.socket() as s:  # a port that was free a moment ago: nobody listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = _dem(cli, tmp_path, smoke_files, f"{{kind: dask, address: 'tcp://127.0.0.1:{port}'}}")
    assert r.exit_code == 2, r.output
    assert f"executor.address: no dask scheduler answers at tcp://127.0.0.1:{port}" in one_line(r.output)
    assert not (tmp_path / "bx.h5").exists()
    r = _dem(cli, tmp_path, smoke_files, "{kind: dask, address: 'tcp://nohostport'}")
    assert r.exit_code == 2 and "is not host:port" in one_line(r.output)
