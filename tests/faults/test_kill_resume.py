"""A run killed at any moment keeps what finished; --resume gives the uninterrupted file.

Each case starts the real CLI in a child process, kills it (SIGKILL, SIGINT or SIGTERM) at a
seeded moment after some items finished, resumes it, with another executor and worker count,
and compares every dataset and attribute bitwise with an uninterrupted run (only the command
line and the wall times differ between any two runs).
"""

from __future__ import annotations

import os
import random
import signal
import time

import h5py
import pytest

from tests.faults.conftest import BX, GEN, SMOKE, sets
from tests.faults.helpers import assert_same_file, femdem, here, read_until

RESUME_ELSEWHERE = ["--set", "executor.kind=process", "-j", "2"]


def status(path) -> str:
    with h5py.File(path, "r") as f:
        return str(f.attrs["status"])


def kill_after(args, marker: str, after: int, delay: float, sig,
               group: bool = False) -> tuple[int, str]:
    """Start ``femdem ARGS``, wait for ``after`` finished items and ``delay`` s, send ``sig``
    (to the whole process group, workers included, as a terminal's Ctrl-C does, if ``group``)."""
    p = femdem(*args)
    read_until(p, marker, after)
    time.sleep(delay)
    if group:
        os.killpg(p.pid, sig)
    else:
        p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    return p.returncode, err


@pytest.mark.parametrize("seed", [1, 2])
def test_generate_revs_sigkilled_then_resumed_equals_uninterrupted(tmp_path, reference_revs, seed):
    rng = random.Random(seed)
    out = tmp_path / "revs.h5"
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN)]
    code, _ = kill_after(args, "rev ", rng.randint(1, 4), rng.uniform(0.0, 0.4), signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert status(out) == "running"            # the file opens, and says it is unfinished
    with h5py.File(out, "r") as f:
        kept = len(f["revs"])
    assert 1 <= kept < 6
    again = here(*args)                          # not without --resume: exit 2, file untouched
    assert again.returncode == 2 and "--resume" in again.stderr
    done = here(*args, "--resume", *RESUME_ELSEWHERE)
    assert done.returncode == 0, done.stderr
    assert f"{kept} of 6 REVs done" in done.stderr
    assert_same_file(out, reference_revs)
    assert not out.with_name("revs.h5.lock").exists()


# SIGINT to a process pool (stopped at once, workers included), SIGTERM to a serial run,
# Ctrl-C as a terminal sends it (to every process of the group) to a dask cluster
@pytest.mark.parametrize("sig,code,executor,group", [
    (signal.SIGINT, 130, ["--set", "executor.kind=process", "-j", "2"], False),
    (signal.SIGTERM, 143, [], False),
    (signal.SIGINT, 130, ["--set", "executor.kind=dask", "-j", "2"], True)])
def test_generate_revs_interrupted_says_so_and_resumes(tmp_path, reference_revs, sig, code,
                                                       executor, group):
    out = tmp_path / "revs.h5"
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN), *executor]
    rc, err = kill_after(args, "rev ", 1, 0.0, sig, group)
    assert rc == code, err
    said = [ln for ln in err.strip().splitlines() if not ln.startswith("generate-revs:")]
    assert len(said) == 1, err  # one line, no worker's warning, no traceback
    assert said[0].startswith("interrupted:") and "--resume" in said[0]
    assert status(out) == "interrupted"
    done = here("generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN), "--resume")
    assert done.returncode == 0, done.stderr
    assert_same_file(out, reference_revs)


@pytest.mark.parametrize("seed", [3])
def test_dem_biaxial_sigkilled_then_resumed_equals_uninterrupted(tmp_path, smoke_files,
                                                                 reference_biaxial, seed):
    rng = random.Random(seed)
    out = tmp_path / "bx.h5"
    args = ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", smoke_files[1], "--out", out,
            *sets(BX)]
    code, _ = kill_after(args, "peak", rng.randint(1, 4), rng.uniform(0.0, 0.2), signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert status(out) == "running"
    done = here(*args, "--resume", *RESUME_ELSEWHERE)
    assert done.returncode in (0, 1), done.stderr  # 1: a test failed, recorded in the file
    assert_same_file(out, reference_biaxial)


def test_dem_biaxial_sigint_keeps_finished_tests(tmp_path, smoke_files, reference_biaxial):
    out = tmp_path / "bx.h5"
    args = ["dem-biaxial", SMOKE / "dem_biaxial.yaml", "--revs", smoke_files[1], "--out", out,
            *sets(BX)]
    rc, err = kill_after(args, "peak", 2, 0.0, signal.SIGINT)
    assert rc == 130 and err.strip().splitlines()[-1].startswith("interrupted:"), err
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "interrupted" and len(f["runs"]) + len(f["failures"]) >= 2
    done = here(*args, "--resume")
    assert done.returncode in (0, 1), done.stderr
    assert_same_file(out, reference_biaxial)


def test_killed_overwrite_leaves_the_old_result_whole(tmp_path, reference_revs):
    """--overwrite writes beside the old file; a kill leaves the old one byte for byte."""
    out = tmp_path / "revs.h5"
    out.write_bytes(reference_revs.read_bytes())
    before = out.read_bytes()
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN), "--set", "seed=8",
            "--overwrite"]
    code, _ = kill_after(args, "rev ", 2, 0.1, signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert out.read_bytes() == before
    part = tmp_path / "revs.h5.part"
    assert part.exists() and status(part) == "running"
    # --resume continues the replacement, and only its end replaces the old file
    done = here(*args[:-1], "--resume")
    assert done.returncode == 0, done.stderr
    assert not part.exists()
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed" and f.attrs["seed"] == 8 and len(f["revs"]) == 6


@pytest.mark.parametrize("seed", [5])
def test_generate_revs_sigkilled_at_a_random_instant(tmp_path, reference_revs, seed):
    """Not only between REVs: any moment from start-up to the end (before the file exists,
    while a REV is being written, during the summary); resuming always gives the same file."""
    out = tmp_path / "revs.h5"
    args = ["generate-revs", SMOKE / "revs.yaml", "--out", out, *sets(GEN)]
    p = femdem(*args)
    time.sleep(random.Random(seed).uniform(0.5, 6.0))
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    done = here(*args, "--resume")
    assert done.returncode == 0, done.stderr
    assert_same_file(out, reference_revs)
