"""FEM×DEM through `femdem fem-biaxial`: a plausible smoke response, every pattern kind, the
input errors, the writer lock, and kill-and-resume at several moments (a checkpoint write
included) against an uninterrupted run."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml

from femdem_cli.errors import InputError
from femdem_cli.experiments.fem_biaxial import run_fem_biaxial
from femdem_cli.io.fem_file import read_fem
from femdem_cli.io.locks import OutputLock, holder
from tests.faults.helpers import here

from .conftest import SMOKE, same_results, smoke_dict


def write(tmp_path, name="c.yaml", **changes):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(smoke_dict(**changes)))
    return p


def test_smoke_fem_dem_rises_from_equilibrium(cli, tmp_path, selected):
    out = tmp_path / "h.h5"
    r = cli("fem-biaxial", SMOKE, "--revs", selected, "--out", out, "-q")
    assert r.exit_code == 0, r.output
    res = read_fem(out)
    assert res.status == "completed"
    q = res.steps["q_over_p"]
    ea = res.steps["axial_strain"]
    assert abs(q[0]) < 5e-3                     # the REVs' own equilibrium: |σxx − σyy| ≤ 2e-3 P
    assert ea[-1] == pytest.approx(0.004, rel=1e-9)
    assert q[1] > 0.1 and q[-1] > q[1]          # loading raises the deviator
    assert np.all(res.steps["dem_steps"][1:] > 0)
    # every iterate evaluates 8 Gauss points of 40 grains, each call at least min_iterations
    assert np.all(res.steps["dem_steps"][1:] >= 8 * 40 * 500 * res.steps["iterations"][1:])
    assert np.all(np.isfinite(res.fields["gp_cn"][1:])) and res.fields["gp_cn"][1:].min() > 2
    assert np.all(res.steps["material_time"][1:] > 0) and np.all(res.steps["fe_time"][1:] > 0)
    assert res.attrs["dem_steps_total"] == pytest.approx(np.sum(res.steps["dem_steps"]))


@pytest.mark.parametrize("pattern", [
    {"kind": "checkerboard", "labels": ["CN-B", "CN-A"]},
    {"kind": "random", "labels": ["strong", "weak"], "weak_fraction": 0.5, "seed": 3},
    {"kind": "imperfection", "labels": ["strong", "weak"], "element": [0, 1]},
    {"kind": "map", "rows": [["RS-A"], ["weak"]]},
])
def test_every_pattern_kind_end_to_end(cli, tmp_path, selected, ranking, pattern):
    cfg = write(tmp_path, pattern=pattern, ranking=str(ranking),
                **{"loading.max_axial_strain": 0.0015})
    out = tmp_path / "p.h5"
    r = cli("fem-biaxial", cfg, "--revs", selected, "--out", out, "-q")
    assert r.exit_code == 0, r.output
    res = read_fem(out)
    strong, weak = "PF-A", "CN-B"          # the ranking fixture's peaks: PF-A > CN-B
    expected = {"checkerboard": ["CN-B", "CN-A"], "random": None,
                "imperfection": [strong, weak], "map": [weak, "RS-A"]}[pattern["kind"]]
    labels = list(res.mesh["element_rev"])
    if expected is not None:
        assert labels == expected
    else:
        assert sorted(labels) == sorted([strong, weak])
    assert res.status == "completed" and res.steps["q_over_p"][-1] > 0.1


def test_ranking_file_decides_strong_and_weak(tmp_path, selected, ranking):
    from femdem_cli.io.dem_biaxial_file import read_ranking

    rk = read_ranking(ranking)
    from femdem_cli.experiments.fem_biaxial import element_labels
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig

    cfg = load_config(write(tmp_path, pattern={"kind": "imperfection", "labels": ["strong", "weak"],
                                               "element": [0, 0]}, ranking=str(ranking),
                            revs=str(selected)), FemBiaxialConfig)
    assert list(element_labels(cfg)) == [rk["weak"], rk["strong"]]


@pytest.mark.parametrize("changes, revs_kind, message", [
    ({"pattern": {"kind": "homogeneous", "labels": ["XX-Z"]}}, "selected", "no REV labelled XX-Z"),
    ({"pattern": {"kind": "imperfection", "labels": ["CN-B", "CN-A"], "element": [3, 0]}},
     "selected", "outside the 1 x 2 mesh"),
    ({}, "dem_biaxial", "expected 'revs' or 'selected'"),
    ({"pattern": {"kind": "checkerboard", "labels": ["strong", "weak"]}}, "selected",
     "need `ranking`"),
])
def test_bad_inputs_exit_2(cli, tmp_path, selected, ranking, changes, revs_kind, message):
    revs = selected if revs_kind == "selected" else ranking
    out = tmp_path / "x.h5"
    r = cli("fem-biaxial", write(tmp_path, **changes), "--revs", revs, "--out", out)
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert not out.exists()


def test_a_file_being_written_is_refused_and_left_untouched(cli, tmp_path, selected):
    out = tmp_path / "h.h5"
    short = ["--set", "loading.max_axial_strain=0.001"]
    assert cli("fem-biaxial", SMOKE, "--revs", selected, "--out", out, "-q", *short).exit_code == 0
    before = out.read_bytes()
    with OutputLock.acquire(out):          # a live writer (this process, another descriptor)
        r = cli("fem-biaxial", SMOKE, "--revs", selected, "--out", out, "--overwrite", *short)
        assert r.exit_code == 2 and "is being written by run PID" in r.output
        assert f"PID {os.getpid()}" in r.output
        assert holder(out)["pid"] == os.getpid()      # readers see who writes it
    assert out.read_bytes() == before


def test_overwrite_replaces_only_when_finished(tmp_path, fem_cfg):
    cfg = fem_cfg(**{"loading.max_axial_strain": 0.001})
    out = tmp_path / "h.h5"
    run_fem_biaxial(cfg, out)
    before = out.read_bytes()

    class Stop(Exception):
        pass

    from femdem_cli.experiments import fem_biaxial as runner
    real = runner.FemWriter.append
    calls = [0]

    def failing(self, *a, **k):
        calls[0] += 1
        if calls[0] == 2:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    runner.FemWriter.append = failing
    try:
        with pytest.raises(KeyboardInterrupt):
            run_fem_biaxial(cfg, out, overwrite=True)
    finally:
        runner.FemWriter.append = real
    assert out.read_bytes() == before                     # the old result is intact
    part = out.with_name(out.name + ".part")
    assert read_fem(part).status == "interrupted"
    assert run_fem_biaxial(cfg, out, resume=True) == "completed"
    assert not part.exists()
    with pytest.raises(InputError, match="already exists"):
        run_fem_biaxial(cfg, out)


def _spawned_workers(orphans_only: bool = False) -> set[int]:
    """PIDs of live multiprocessing spawn workers on this machine (with ``orphans_only``,
    those whose parent is gone: reparented to init; other runs' workers keep their parent)."""
    from pathlib import Path

    out = set()
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and b"spawn_main" in (d / "cmdline").read_bytes():
                stat = (d / "stat").read_text()
                ppid = int(stat[stat.rindex(")") + 2:].split()[1])
                if not orphans_only or ppid == 1:
                    out.add(int(d.name))
        except (OSError, ValueError):
            pass
    return out


def _orphans_gone(before: set[int], wait_s: float = 5.0) -> bool:
    """The killed run's workers die with it (within the watchdog's period)."""
    import time

    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        if not (_spawned_workers(orphans_only=True) - before):
            return True
        time.sleep(0.2)
    return False


KILLER = textwrap.dedent("""
    import os, signal, sys, threading
    import h5py
    from femdem_cli.io import fem_file
    mode, n = sys.argv[1], int(sys.argv[2])
    count = [0]
    def die():
        os.kill(os.getpid(), signal.SIGKILL)
    if mode == "checkpoint":            # in the middle of writing a checkpoint
        real = h5py.Group.create_group
        def create_group(self, name, *a, **k):
            if name == "checkpoint":
                count[0] += 1
                if count[0] == n:
                    die()
            return real(self, name, *a, **k)
        h5py.Group.create_group = create_group
    elif mode == "rename":              # the new file complete, not yet renamed into place
        real = fem_file.os.replace
        def replace(a, b):
            count[0] += 1
            if count[0] == n:
                die()
            return real(a, b)
        fem_file.os.replace = replace
    else:                               # at a seeded moment
        threading.Timer(n / 1000.0, die).start()
    sys.argv = ["femdem"] + sys.argv[3:]
    from femdem_cli.cli import main
    main()
""")


def test_kill_and_resume_equals_uninterrupted(tmp_path, selected, fem_cfg):
    # a checkpoint written after every step, so that each seeded kill lands between writes
    cfg_path = write(tmp_path, "k.yaml", revs=str(selected),
                     **{"executor": {"kind": "process", "workers": 2},
                        "fem.checkpoint_every": 0.0})
    from femdem_cli.config.base import load_config
    from femdem_cli.config.fem_biaxial import FemBiaxialConfig

    ref = tmp_path / "ref.h5"
    run_fem_biaxial(load_config(cfg_path, FemBiaxialConfig), ref)
    a = read_fem(ref)
    env = dict(os.environ)
    rng = np.random.default_rng(2016)
    moments = [("checkpoint", 3), ("rename", 4), ("timer", int(rng.integers(4000, 7000)))]
    before = _spawned_workers()
    for mode, n in moments:
        out = tmp_path / f"{mode}.h5"
        p = subprocess.run([sys.executable, "-c", KILLER, mode, str(n), "fem-biaxial",
                            str(cfg_path), "--out", str(out), "-q"], env=env,
                           capture_output=True, text=True, timeout=300)
        if p.returncode == 0:        # the seeded moment came after the end: nothing to resume
            assert mode == "timer"
            continue
        assert p.returncode == -9, (mode, p.returncode, p.stderr[-2000:])
        assert _orphans_gone(before), mode
        if mode == "timer" and not out.exists():
            pass  # on a loaded machine the timer can fire before the first row: --resume starts it
        else:
            killed = read_fem(out)
            if mode != "timer" or killed.status != "completed":  # (a timer may fire at the exit)
                assert killed.status == "interrupted" and "--resume" in killed.cause
            assert killed.n_steps >= 1
        r = here("fem-biaxial", cfg_path, "--out", out, "--resume", "-q")  # (no kill: in here)
        assert r.returncode == 0, r.stderr[-2000:]
        b = read_fem(out)
        assert b.status == "completed"
        assert same_results(a, b) == [], mode
        assert not list(tmp_path.glob(f"{mode}.h5.tmp"))


def test_kill_between_checkpoints_resumes_bitwise(tmp_path, fem_cfg, monkeypatch):
    """fem.checkpoint_every > 0 (the default scheme of writing): the file on disk after row 3
    is still the one of row 0 (what a SIGKILL there leaves), and --resume from it redoes every
    step to the same bits, REV states included."""
    import shutil

    from femdem_cli.io import fem_file

    cfg = fem_cfg(**{"fem.checkpoint_every": 3600.0})
    ref, snap = tmp_path / "ref.h5", tmp_path / "killed.h5"
    real = fem_file.FemWriter.append

    def append(self, *a, **k):
        dt = real(self, *a, **k)
        if self.n_rows == 4:
            shutil.copyfile(self.path, snap)
        return dt

    monkeypatch.setattr(fem_file.FemWriter, "append", append)
    run_fem_biaxial(cfg, ref)
    monkeypatch.undo()
    a = read_fem(ref)
    assert a.n_steps > 4 and read_fem(snap).n_steps == 1
    assert run_fem_biaxial(cfg, snap, resume=True) == "completed"
    assert same_results(a, read_fem(snap)) == []


def test_an_unstable_rev_cuts_the_step_and_names_its_gauss_points(cli, tmp_path, selected):
    out = tmp_path / "u.h5"
    r = cli("fem-biaxial", SMOKE, "--revs", selected, "--out", out, "-q",
            "--set", "dem.f_dt=2.0", "--set", "dem.allow_unstable=true")
    assert r.exit_code == 1, r.output
    res = read_fem(out)
    assert res.status == "min_step_reached"
    assert "material failure at Gauss point(s) [0, 1, 2, 3, 4" in res.cause
    assert "REV " in res.cause and ("blow-up" in res.cause or "unstable" in res.cause)
    assert "cannot be cut below min_step" in res.cause
    assert res.n_steps == 1                       # nothing converged; the initial state is kept
