"""A signal at any moment, from start-up to exit, is exit 130 / 143, one line, and a file that
``--resume`` continues (issue 29, item 6).

Before: SIGINT 0.3 s after start printed a 43-line KeyboardInterrupt traceback (it landed in
the imports, before any handler); a storm of SIGINTs (every 1-10 ms) killed the process by the
signal (rc -2: a second KeyboardInterrupt in the clean-up, or Python's finalization putting the
default handler back), left the file ``running`` with a ``.tmp`` beside it, and at 1 ms
printed a traceback. The moments are seeded; the storm is the first signal followed by more
while the process stops.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from femdem_cli.io.fem_file import read_fem

from tests.faults.conftest import GEN, SMOKE, sets
from tests.faults.helpers import ROOT, env, femdem, here, read_until
from tests.faults.helpers import one_line as helpers_one_line

# about 60 implicit steps of 10-30 ms each, the file written after every one
FEM = ["fem-biaxial", SMOKE / "fe_elastic.yaml", *sets(["loading.max_axial_strain=0.06",
                                                         "fem.checkpoint_every=0"])]
CODE = {signal.SIGINT: 130, signal.SIGTERM: 143}


def one_line(text: str) -> str:
    """helpers.one_line, and no "Exception ignored" either (what a signal in a finaliser says)."""
    assert "Exception ignored" not in text, text
    return helpers_one_line(text)


def storm(p, sig, rng: random.Random, lo: float, hi: float, limit_s: float = 30.0) -> int:
    """Send ``sig`` to ``p`` every ``lo``-``hi`` s until it exits; how many were sent."""
    sent, end = 0, time.monotonic() + limit_s
    while p.poll() is None and time.monotonic() < end:
        try:
            os.kill(p.pid, sig)
        except ProcessLookupError:
            break
        sent += 1
        time.sleep(rng.uniform(lo, hi))
    return sent


def assert_same_numbers(a, b) -> None:
    """Two fem results hold the same rows, bit for bit (their timings aside)."""
    ra, rb = read_fem(a), read_fem(b)
    assert ra.status == rb.status == "completed"
    for k in ra.steps:
        if k not in ("wall_time", "material_time", "fe_time", "io_time"):
            assert np.array_equal(ra.steps[k], rb.steps[k]), k
    for k in ra.fields:   # gp_cn is NaN for a law without grains
        assert np.array_equal(ra.fields[k], rb.fields[k], equal_nan=True), k


def leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir()
                  if p.name.endswith((".tmp", ".part", ".lock")))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_in_the_start_up_second_is_one_line(tmp_path, sig):
    """From 0.1 s (the interpreter is up) to the first row: imports, parsing, the config."""
    rng = random.Random(29 + sig)
    for delay in sorted(rng.uniform(0.1, 1.5) for _ in range(4)) + [0.3]:
        out = tmp_path / f"s{delay:.3f}.h5"
        # -q: on a fast machine the first rows come within the window, and their progress
        # lines are not what this test is about
        p = femdem(*FEM, "--out", out, "-q")
        time.sleep(delay)
        os.kill(p.pid, sig)
        _, err = p.communicate(timeout=120)
        assert p.returncode == CODE[sig], (delay, p.returncode, err)
        assert one_line(err).startswith("interrupted"), (delay, err)
        assert not leftovers(tmp_path), delay


def _reference(tmp_path):
    # the runs before and after the storm, in this process: theirs is not the subject
    ref = tmp_path / "ref.h5"
    r = here(*FEM, "--out", ref)
    assert r.returncode == 0, r.stderr
    return ref


@pytest.mark.parametrize("case", ["fresh", "overwrite"])
def test_a_storm_of_signals_stops_once_and_resume_continues(tmp_path, case):
    """SIGINT every 1-10 ms from the third row on: one stop, one line, the file (or the
    replacement) says interrupted with no .tmp beside it, and --resume ends in the bits of
    an uninterrupted run."""
    ref = _reference(tmp_path)
    out = tmp_path / "s.h5"
    if case == "overwrite":
        assert here(*FEM, "--out", out, "--set", "loading.max_axial_strain=0.01").returncode == 0
    rng = random.Random(290 + len(case))
    for attempt in range(2):
        p = femdem(*FEM, "--out", out, *(["--overwrite"] if case == "overwrite" else []))
        read_until(p, f"step {rng.randint(3, 20)} ", 1, timeout=300)
        sent = storm(p, signal.SIGINT, rng, 0.001, 0.01)
        _, err = p.communicate(timeout=120)
        assert p.returncode == 130, (attempt, p.returncode, err)
        assert one_line(err).startswith("interrupted"), err
        assert sent >= 2, sent  # a storm, not one signal
        work = out.with_name(out.name + ".part") if case == "overwrite" else out
        assert leftovers(tmp_path) == ([work.name] if case == "overwrite" else [])
        with h5py.File(work, "r") as f:
            assert f.attrs["status"] == "interrupted"
        r = here(*FEM, "--out", out, "--resume")
        assert r.returncode == 0, r.stderr
        assert not leftovers(tmp_path)
        assert_same_numbers(out, ref)
        if case == "overwrite":  # again over the completed result
            continue
        out.unlink()


@pytest.mark.parametrize("command", ["fem-biaxial", "generate-revs"])
def test_a_one_millisecond_storm_from_the_start(tmp_path, command):
    """SIGINT every millisecond from 0.05-1.5 s after start, whatever the process is doing
    (imports, its first write, numba loading, a DEM item): 130, one line, and whatever file
    it left --resume completes."""
    rng = random.Random(2906 + len(command))
    args = (FEM if command == "fem-biaxial" else
            ["generate-revs", SMOKE / "revs.yaml", *sets(GEN)])
    for attempt in range(3):
        out = tmp_path / f"m{attempt}.h5"
        p = femdem(*args, "--out", out, "-q")   # progress lines are not the subject
        time.sleep(rng.uniform(0.05, 1.5))
        storm(p, signal.SIGINT, rng, 0.001, 0.001)
        _, err = p.communicate(timeout=120)
        assert p.returncode == 130, (attempt, p.returncode, err)
        assert one_line(err).startswith("interrupted"), err
        assert [n for n in leftovers(tmp_path)] == []
        r = here(*args, "--out", out, "--resume", "-q")   # the file, not the process
        assert r.returncode == 0, r.stderr


def test_a_signal_whose_exception_was_lost_still_stops_the_command(cli, tmp_path):
    """A SIGTERM in the start-up second whose Terminated was raised where Python drops it (a
    weakref callback during an h5py close: seen as exit 0 in a fresh-clone CI run) is kept by
    the command's own install and stops it: exit 143, nothing written; the next command in the
    same process starts with a clean record."""
    import signal

    from femdem_cli import interrupts

    interrupts.install()
    try:
        interrupts._on_stop(signal.SIGTERM, None)   # recorded, its exception then lost
    except KeyboardInterrupt:
        pass
    out = tmp_path / "revs.h5"
    r = cli("generate-revs", SMOKE / "revs.yaml", "--out", out, "-q")
    assert r.exit_code == 143 and "interrupted" in r.output and not out.exists()
    r = cli("show-config", SMOKE / "revs.yaml")
    assert r.exit_code == 0, r.output


SLOW_SOCKET = """\
import importlib.util, sys, sysconfig, time
time.sleep(1.0)   # the moment the test's SIGINT lands in
spec = importlib.util.spec_from_file_location("socket", sysconfig.get_paths()["stdlib"] + "/socket.py")
mod = importlib.util.module_from_spec(spec)
sys.modules["socket"] = mod
spec.loader.exec_module(mod)
"""


def test_a_signal_in_the_signal_handlers_own_imports_is_one_line(tmp_path):
    """The handlers' module imports socket and threading before it can install anything; a
    SIGINT there (made certain here by a socket module that takes a second to import) is
    ``interrupted``, exit 130, not a KeyboardInterrupt traceback and death by the signal
    (rc -2: what a CI run's millisecond storm once hit)."""
    (tmp_path / "socket.py").write_text(SLOW_SOCKET)
    e = env()
    e["PYTHONPATH"] = os.pathsep.join([str(tmp_path), *filter(None, [e.get("PYTHONPATH")])])
    p = subprocess.Popen([sys.executable, "-m", "femdem_cli.cli", "show-config",
                          str(SMOKE / "fe_elastic.yaml")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=e, cwd=ROOT,
                         start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(0.5)
    os.kill(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, (p.returncode, err)
    assert one_line(err) == "interrupted"
    assert out == ""

