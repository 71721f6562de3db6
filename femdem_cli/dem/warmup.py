"""Compile (or load from the cache) every time-loop kernel once, before anything is timed.

Without it the first REV of each worker would carry the JIT cost in its reported wall time.
"""

from __future__ import annotations

import numpy as np

from femdem_cli.dem import protocols
from femdem_cli.dem.equilibrium import N_CRIT
from femdem_cli.dem.state import DemParams, Packed, RevState

_done: set[str] = set()


def warm_up(integrator: str = "verlet") -> None:
    """Run each kernel for a step on two touching disks (once per process and integrator)."""
    if integrator in _done:
        return
    p = DemParams(integrator=integrator)
    st = RevState.new(np.array([0.5, 0.5]), np.array([[0.25, 0.5], [0.74, 0.5]]), np.diag([2.0, 2.0]))
    pk = Packed(st, p)
    crit, sig = np.zeros(N_CRIT), np.zeros((2, 2))
    protocols.shake(pk.st, pk.prm, np.zeros(2), np.zeros(2), 1)
    protocols.compress(pk.st, pk.prm, 1e-3, 1e9, 1)
    protocols.relax(pk.st, pk.prm, protocols.make_hold(
        mask=protocols.BOTH_AXES, target=-np.eye(2), gain=0.1, ki=0.0, max_rate=1e-3, level=2,
        min_steps=1, max_steps=1, check_every=1, stress_tol=1e-3), crit, sig)
    protocols.apply_h(pk.st, pk.prm, np.zeros((2, 2)), 1)
    protocols.biaxial(pk.st, pk.prm, 1e-3, False, False, -1.0, 0.5, 1e-2, 1e-9, 1e-9,
                      np.zeros((2, 6 + N_CRIT)), np.zeros(6))
    protocols.measure(pk.st, pk.prm, crit, sig)
    _done.add(integrator)
