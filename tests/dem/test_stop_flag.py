"""interrupts.STOP stops every DEM path within a step, and the Python side raises the signal's
exception instead of recording a half-done REV (the CLI-level bound: tests/faults/
test_stop_in_kernels.py)."""

from __future__ import annotations

import signal

import numpy as np
import pytest

from femdem_cli import interrupts
from femdem_cli.dem import engine, protocols
from femdem_cli.dem.equilibrium import N_CRIT
from femdem_cli.dem.resident import ResidentBatch
from femdem_cli.dem.rev import PointParams, rev_point, rev_point_batch
from femdem_cli.dem.state import Packed
from femdem_cli.errors import Terminated

H = np.array([[0.0, 0.0], [0.0, -1e-3]])


@pytest.fixture
def stopped():
    """STOP set as the watcher sets it on SIGTERM; cleared after (it is process-wide)."""
    interrupts.STOP[0] = signal.SIGTERM
    try:
        yield
    finally:
        interrupts.STOP[0] = 0


def test_every_time_loop_returns_stopped_before_a_step(dense, stopped):
    st, mat = dense
    before = st.copy()
    pk = Packed(st, mat)
    crit, sig = np.zeros(N_CRIT), np.zeros((2, 2))
    # each would run N steps (a biaxial step strains by 1e-2 dt, about 1.6e-5) if not stopped
    n = 1000
    hold = protocols.make_hold(mask=protocols.BOTH_AXES, target=-np.eye(2), gain=0.2, ki=0.002,
                               max_rate=1e-3, level=5, min_steps=10, max_steps=n,
                               check_every=100, stress_tol=1e-3)
    samples, err = np.zeros((10, 6 + N_CRIT)), np.zeros(6)
    runs = {
        "shake": protocols.shake(pk.st, pk.prm, np.full(st.n, np.inf), np.zeros(st.n), n),
        "compress": protocols.compress(pk.st, pk.prm, 1e-6, 1e9, n),
        "relax": protocols.relax(pk.st, pk.prm, hold, crit, sig),
        "apply_h": protocols.apply_h(pk.st, pk.prm, H, n),
        "biaxial": protocols.biaxial(pk.st, pk.prm, 1e-2, False, False, -1.0, 0.5, 1e-1,
                                     n * 1e-2 * pk.dt, 1.0, samples, err),
    }
    for name, r in runs.items():
        assert r[0] == engine.STOPPED and r[1] <= 1, (name, r)
    # the one step each loop began returned before moving a grain
    assert np.array_equal(st.s, before.s) and np.array_equal(st.hc, before.hc)


def test_the_python_side_raises_the_signal_not_a_failed_rev(dense, stopped):
    st, mat = dense
    with pytest.raises(Terminated):
        rev_point(st, H, mat, PointParams())
    with pytest.raises(Terminated):
        rev_point_batch([st, st.copy()], np.stack([H, H]), mat, PointParams())
    with pytest.raises(Terminated):
        ResidentBatch([st.copy()], mat, 1e-3).advance(H[None])
    interrupts.STOP[0] = signal.SIGINT
    with pytest.raises(KeyboardInterrupt) as exc:
        rev_point(st, H, mat, PointParams())
    assert not isinstance(exc.value, Terminated)


def test_without_a_signal_the_same_calls_run(dense):
    st, mat = dense
    sig, new, stats = rev_point(st, H, mat, PointParams(min_iterations=50, max_iterations=100))
    assert stats.status == engine.OK and stats.steps > 1 and not np.array_equal(new.s, st.s)


def test_a_signal_before_numpy_is_loaded_reaches_the_stop_flag_made_later():
    """The watcher never imports numpy (in the start-up second the main thread may be half-way
    through importing it: the watcher got the half-made module, a traceback on stderr): the
    signal it saw is kept, and STOP, made on first use, starts with it."""
    import subprocess
    import sys
    from pathlib import Path

    code = ("import os, signal, sys, time\n"
            "from femdem_cli import interrupts\n"
            "interrupts.install(); interrupts.absorb()\n"
            "os.kill(os.getpid(), signal.SIGTERM)\n"
            "time.sleep(0.5)\n"
            "assert 'numpy' not in sys.modules, 'the watcher imported numpy'\n"
            "print(int(interrupts.STOP[0]))\n")
    root = Path(__file__).resolve().parents[2]
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                       timeout=60, env={**__import__("os").environ, "PYTHONPATH": str(root)})
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(int(signal.SIGTERM))] and r.stderr == "", r.stderr
