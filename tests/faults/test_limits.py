"""Memory has a bound (issue 19, item 5, in part): YAML aliases expand at most to a stated
size, and a mesh whose memory estimate exceeds ``--max-memory`` is refused before anything is
allocated (``femdem_cli/config/limits.py``, ``config/base.MAX_ALIAS_EXPANSION``). The
absurd declared dataset sizes are in test_hostile_data.py."""

from __future__ import annotations

import time

import pytest

from femdem_cli.config import limits
from femdem_cli.config.base import MAX_ALIAS_EXPANSION, load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.errors import InputError
from tests.faults.conftest import SMOKE

ELASTIC = SMOKE / "fe_elastic.yaml"

# 283 bytes that expand to 9**9 (3.9e8) strings: 1.2 GB in the line map before the bound
BOMB = "\n".join(["a: &a [" + ",".join(['"x"'] * 9) + "]"]
                 + [f"{c}: &{c} [" + ",".join([f"*{p}"] * 9) + "]"
                    for p, c in zip("abcdefgh", "bcdefghi")]) + "\n"


def one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


@pytest.mark.parametrize("command", ["fem-biaxial", "sweep", "dem-biaxial", "show-config"])
def test_an_alias_bomb_is_refused_at_once(cli, tmp_path, command):
    p = tmp_path / "bomb.yaml"
    p.write_text(BOMB)
    t0 = time.monotonic()
    r = cli(command, p)
    assert r.exit_code == 2
    assert f"{p}: its YAML aliases expand to 4.9e+08 values from 28 written" in one_line(r.output)
    assert time.monotonic() - t0 < 5  # expanding it takes minutes and gigabytes


def test_an_alias_bomb_in_a_set_value(cli, tmp_path):
    bomb = "[&a [1,1,1,1,1,1,1,1,1,1], &b [" + ",".join(["*a"] * 10) + "], &c [" + ",".join(
        ["*b"] * 10) + "], &d [" + ",".join(["*c"] * 10) + "], &e [" + ",".join(["*d"] * 10) + "]]"
    r = cli("show-config", ELASTIC, "--set", f"name={bomb}")
    assert r.exit_code == 2 and "its YAML aliases expand to" in one_line(r.output)


def test_aliases_within_the_bound_are_read(tmp_path):
    text = ELASTIC.read_text() + "\n"
    p = tmp_path / "ok.yaml"
    # a config that uses an anchor for a block it repeats
    p.write_text(text.replace("executor: {kind: serial, workers: 1}",
                              "executor: &ex {kind: serial, workers: 1}\n"))
    cfg = load_config(p, FemBiaxialConfig)
    assert cfg.executor.kind == "serial"
    assert MAX_ALIAS_EXPANSION >= 10_000  # room for real configs


def test_nesting_too_deep_is_one_line(cli, tmp_path):
    p = tmp_path / "deep.yaml"
    p.write_text("a: " + "[" * 50_000 + "]" * 50_000 + "\n")
    r = cli("show-config", p)
    assert r.exit_code == 2 and "nested too deeply" in one_line(r.output)


def test_a_mesh_beyond_the_memory_limit_is_refused_before_any_work(cli, tmp_path):
    out = tmp_path / "fem.h5"
    t0 = time.monotonic()
    r = cli("fem-biaxial", ELASTIC, "--set", "mesh.nx=1000", "--set", "mesh.ny=1000",
            "--out", out, "--max-memory", "64G")
    assert r.exit_code == 2
    line = one_line(r.output)
    assert line.startswith("error: mesh.nx=1000, mesh.ny=1000: 1000000 elements need about ")
    assert "more than --max-memory, 64.0 GiB (6.87e+10 bytes)" in line
    assert not out.exists() and time.monotonic() - t0 < 5


def test_the_limit_from_the_environment_and_the_machine(cli, tmp_path, monkeypatch):
    args = ("fem-biaxial", ELASTIC, "--set", "mesh.nx=100", "--set", "mesh.ny=100",
            "--out", tmp_path / "fem.h5")
    monkeypatch.setenv("FEMDEM_MAX_MEMORY", "1G")
    r = cli(*args)
    assert r.exit_code == 2 and "more than FEMDEM_MAX_MEMORY, 1.0 GiB" in one_line(r.output)
    monkeypatch.setenv("FEMDEM_MAX_MEMORY", "lots")
    r = cli(*args)
    assert r.exit_code == 2 and "FEMDEM_MAX_MEMORY 'lots': give bytes" in one_line(r.output)
    monkeypatch.delenv("FEMDEM_MAX_MEMORY")
    r = cli(*args[:-2], "--set", "mesh.nx=1000", "--set", "mesh.ny=1000", "--out", tmp_path / "f.h5")
    if limits.default_max_memory() is not None and limits.default_max_memory() < 1.5e11:
        assert r.exit_code == 2 and "the default --max-memory (80%" in one_line(r.output)


def test_the_estimate_grows_with_the_mesh_and_its_steps():
    small = load_config(ELASTIC, FemBiaxialConfig)
    big = load_config(ELASTIC, FemBiaxialConfig, ["mesh.nx=80", "mesh.ny=80"])
    long = load_config(ELASTIC, FemBiaxialConfig, ["mesh.nx=80", "mesh.ny=80",
                                                   "loading.max_axial_strain=0.1"])
    # the measured 80 x 80 peak was 1.09 GB (1.0 GB above the imports): the estimate is within 20 %
    assert 0.9e9 < limits.fem_memory_bytes(big) < 1.3e9
    assert limits.fem_memory_bytes(small) < limits.fem_memory_bytes(big) < limits.fem_memory_bytes(long)
    with pytest.raises(InputError):
        limits.parse_bytes("-1G")
    assert limits.parse_bytes("1.5G") == int(1.5 * 2**30) and limits.parse_bytes("2e9") == 2 * 10**9


@pytest.mark.parametrize("config", ["fem_homogeneous.yaml", "fem_explicit.yaml"])
def test_a_rev_call_too_long_to_stop_is_refused_naming_dem_IN(cli, tmp_path, smoke_files,
                                                             config):
    """dem.IN=1e-9 would make one REV call run for hours inside compiled code (no Ctrl-C):
    exit 2 before anything is written, naming dem.IN and the steps it asks; IN 1e-3 runs."""
    out = tmp_path / "f.h5"
    r = cli("fem-biaxial", SMOKE / config, "--revs", smoke_files[1], "--out", out,
            "--set", "dem.IN=1e-9")
    assert r.exit_code == 2, r.output
    assert "dem.IN=1e-09 asks" in one_line(r.output) and "DEM steps per REV call" in r.output
    assert not out.exists()


def test_the_estimate_counts_the_revs_read_from_their_file(cli, tmp_path, smoke_files):
    """A DEM run's REVs (one per Gauss point, grains from the REV file) and its workers are in
    the estimate: the smoke REVs have 40 disks; a mesh whose REVs alone exceed the limit is
    refused naming them, while the same mesh with an elastic material is not."""
    base = ["revs=" + str(smoke_files[1]), "executor.kind=process", "executor.workers=2"]
    cfg = load_config(SMOKE / "fem_explicit.yaml", FemBiaxialConfig, base)
    assert limits.rev_grains(cfg) == 40
    more = load_config(SMOKE / "fem_explicit.yaml", FemBiaxialConfig,
                       base + ["mesh.nx=20", "mesh.ny=40"])
    # 3200 REVs of 40 grains at 5.5 kB a grain: 0.7 GB more than an elastic mesh of 800 elements
    elastic = load_config(ELASTIC, FemBiaxialConfig, ["mesh.nx=20", "mesh.ny=40"])
    assert limits.fem_memory_bytes(more) - limits.fem_memory_bytes(elastic) > 0.7e9
    args = ("fem-biaxial", SMOKE / "fem_explicit.yaml", "--revs", smoke_files[1],
            "--set", "mesh.nx=20", "--set", "mesh.ny=40", "--max-memory", "500M")
    r = cli(*args, "--out", tmp_path / "f.h5")
    assert r.exit_code == 2
    assert "800 elements with 3200 REVs of 40 grains need about" in one_line(r.output)
    assert not (tmp_path / "f.h5").exists()
    r = cli("fem-biaxial", ELASTIC, "--set", "mesh.nx=20", "--set", "mesh.ny=40",
            "--max-memory", "500M", "--out", tmp_path / "e.h5", "--set", "loading.max_axial_strain=1e-4")
    assert r.exit_code == 0, r.output
