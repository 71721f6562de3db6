"""SIGINT and SIGTERM stop a command inside its compiled DEM loops within 2 s, work kept.

Each case's settings make one compiled call last far beyond the bound (a shake over 20 000
diameters, on two threads; a biaxial test at IN 1e-6; implicit REV calls of about 1e6 steps;
explicit resident-REV calls of about 1e6 steps at IN 2e-8), so a loop deaf to signals exits
only when its call ends: 8 s to minutes after the signal, measured before the fix. A first,
tiny run of the same command loads the numba cache and times start-up; the long run gets the
signal at a seeded moment after that time, i.e. inside its DEM phase, and the 2 s are
measured from the signal. What is kept is what each command promises: an
existing result untouched by an interrupted ``--overwrite`` (the replacement, if it started,
is a ``.part`` file saying ``interrupted``), else a file saying ``interrupted`` that
``--resume`` continues (fem-biaxial before its first row: no file, and it says so).
"""

from __future__ import annotations

import random
import signal
import subprocess
import time

import h5py
import pytest

from tests.faults.conftest import SMOKE, sets
from tests.faults.helpers import femdem, run

STOP_WITHIN_S = 2.0
COLD_CACHE_S = 20.0  # a tiny run this long compiled the kernels (minutes when cold, seconds warm)

# (name, command, config, takes --revs, long settings, tiny settings of the warm run)
COMMANDS = {
    "generate-revs": ("generate-revs", "revs.yaml", False,
                      # two REVs on two threads: both kernels must stop, not only the main one
                      ["count=2", "n_particles=24", "preparation.shake_diameters=20000",
                       "executor.kind=threads", "executor.workers=2"],
                      ["count=1", "n_particles=24", "preparation.shake_diameters=5",
                       "preparation.min_iterations=500"]),
    "dem-biaxial": ("dem-biaxial", "dem_biaxial.yaml", True,
                    ["labels=[PF-A, CN-B]", "IN=1.0e-6"],
                    ["labels=[PF-A]", "max_axial_strain=0.001"]),
    "fem-implicit": ("fem-biaxial", "fem_homogeneous.yaml", True,
                     ["dem.IN=3.0e-7", "fem.tangent.method=contact_stiffness"],
                     ["loading.max_axial_strain=0.001", "fem.tangent.method=contact_stiffness"]),
    "fem-explicit": ("fem-biaxial", "fem_explicit.yaml", True,
                     # rows of 7e6 DEM steps at dem.IN 2e-8, calls of ~1e6 (8 REVs: ~10 s);
                     # no platen ramp, whose first calls are short; to 0.2 %, within the run
                     # length a config may ask (experiments/fem_dem.MAX_STEPS_PER_REV)
                     ["dem.IN=2.0e-8", "fem.explicit.ramp_transits=0",
                      "loading.max_axial_strain=0.002"],
                     ["loading.max_axial_strain=0.0005"]),
}
# (case, signal, over an existing result, seed)
CASES = [("generate-revs", signal.SIGINT, False, 1), ("dem-biaxial", signal.SIGTERM, True, 2),
         ("fem-implicit", signal.SIGTERM, False, 3), ("fem-explicit", signal.SIGINT, True, 4)]


def _args(name: str, out, revs, settings) -> list:
    cmd, config, takes_revs, _, _ = COMMANDS[name]
    return [cmd, SMOKE / config, *(["--revs", revs] if takes_revs else []), "--out", out,
            *sets(settings)]


def _status(path) -> str:
    with h5py.File(path, "r") as f:
        return str(f.attrs["status"])


def _tiny_run(name: str, out, revs) -> float:
    """Seconds a tiny run of the command takes (start-up, numba cache load, a little DEM, the
    writes): longer than the long run's way to its DEM phase. Run again when the first one
    compiled (a cold cache), so that the compile time is not taken for start-up."""
    for attempt in range(2):
        t0 = time.monotonic()
        r = run(*_args(name, out, revs, COMMANDS[name][4]), *(["--overwrite"] if attempt else []),
                timeout=900)
        took = time.monotonic() - t0
        assert r.returncode == 0, r.stderr
        if took < COLD_CACHE_S:
            break
    return took


@pytest.mark.parametrize("name,sig,over_old,seed", CASES, ids=[c[0] for c in CASES])
def test_signal_in_a_compiled_loop_stops_within_2_s(tmp_path, smoke_files, name, sig, over_old,
                                                    seed):
    revs = smoke_files[1]
    old = tmp_path / "old.h5"
    startup = _tiny_run(name, old, revs)

    out = tmp_path / "out.h5"
    extra = []
    if over_old:
        out.write_bytes(old.read_bytes())
        extra = ["--overwrite"]
    before = out.read_bytes() if over_old else None
    p = femdem(*_args(name, out, revs, COMMANDS[name][3]), *extra)
    try:
        time.sleep(startup + random.Random(seed).uniform(0.2, 1.5))
        assert p.poll() is None, p.communicate()  # still in its DEM phase (nothing ends it soon)
        sent = time.monotonic()
        p.send_signal(sig)
        try:
            _, err = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{name}: still running 30 s after the signal")
        took = time.monotonic() - sent
        print(f"{name}: exit {p.returncode} {took:.2f} s after {signal.Signals(sig).name}")
    finally:
        if p.poll() is None:  # never left behind, whatever failed
            p.kill()
            p.communicate()
    assert p.returncode == 128 + sig, err
    assert took <= STOP_WITHIN_S, f"{name}: exit {took:.2f} s after the signal"
    lines = err.strip().splitlines()
    assert lines[-1].startswith("interrupted") and "Traceback" not in err, err

    part = out.with_name(out.name + ".part")
    if over_old:
        assert out.read_bytes() == before            # the old result, byte for byte
        if part.exists():
            assert _status(part) == "interrupted"
    elif out.exists():  # resumable: a batch command says how, fem-biaxial keeps its checkpoint
        assert _status(out) == "interrupted", err
        if COMMANDS[name][0] != "fem-biaxial":
            assert "--resume" in lines[-1], err
    else:  # only fem-biaxial stopped before its first row keeps nothing, and says just that
        assert COMMANDS[name][0] == "fem-biaxial" and lines[-1] == "interrupted", err
    assert not out.with_name(out.name + ".lock").exists()
