"""A stop whose exception Python lost still stops a run of a continuum law.

The first SIGINT/SIGTERM raises in the main thread; the ones after it are absorbed while the
process stops (femdem_cli/interrupts.py). When the main thread is inside a ``__del__`` as the
signal lands, the KeyboardInterrupt is raised there, printed as "Exception ignored" and
dropped: the stop is recorded but nothing raises. A DEM run stops anyway at its next kernel
call (every step reads ``interrupts.STOP``); a run of a verification law has no kernel, and
before ``interrupts.check`` in the FEM loops it went on to its end (both schemes: "finished
completed" here).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.faults.helpers import ROOT, env

CHILD = r"""
import os, signal, sys, threading, time
from femdem_cli import interrupts
from femdem_cli.config.base import load_config
from femdem_cli.config.fem_biaxial import FemBiaxialConfig
from femdem_cli.experiments.fem_biaxial import build_simulation

interrupts.install()


class Finaliser:
    def __del__(self):
        time.sleep(2.0)   # the signal lands here: its KeyboardInterrupt cannot propagate


threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
f = Finaliser()
del f
assert interrupts.stopped_by() == signal.SIGINT     # recorded, and nothing raised
cfg = load_config(sys.argv[1], FemBiaxialConfig, sys.argv[2:])
sim = build_simulation(cfg)
sim.initial_record()
try:
    print("finished", sim.run(cfg.loading.max_axial_strain * sim.mesh.height)[0])
except KeyboardInterrupt:
    print("stopped")
"""


@pytest.mark.parametrize("scheme", [[], ["fem.scheme=explicit"]])   # the config's law: elastic
def test_a_lost_stop_still_stops_a_run_without_dem(scheme):
    r = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "configs/smoke/fe_elastic.yaml"),
                        *scheme], env=env(), cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Exception ignored" in r.stderr and "KeyboardInterrupt" in r.stderr  # it was lost
    assert r.stdout.split() == ["stopped"], r.stdout
