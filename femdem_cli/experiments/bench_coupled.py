"""The coupled figures of ``femdem bench`` (SPEC §13): a real FEM×DEM run of the paper's size.

* ``fem_dem_iterations_per_s`` and ``fem_dem_particle_steps_per_s``: a couple of load steps of
  the 5 × 10 mesh (200 Gauss points, each a copy of the bench REV) on all cores with the
  default executor (process, resident REVs), tangent runs included;
* ``paper_scale_estimate_h``: SPEC §13's 1.2e12 particle-steps at that rate;
* ``state_transfer``: one evaluation of the 200 REVs with REV states kept resident in the
  workers (send h, receive σ) against shipping the committed states to the workers and the
  trial states back at every call — the wall times and what shipping costs on top.
``quick`` shrinks it (the caller's small REV, a 1 × 2 mesh, 500 minimum iterations).
"""

from __future__ import annotations

import os
import time

import numpy as np

from femdem_cli.coupling.executors import ProcessExecutor, make_executor
from femdem_cli.coupling.rev_law import DemLaw
from femdem_cli.dem.prepare import measures
from femdem_cli.dem.rev import PointParams
from femdem_cli.dem.state import DemParams, RevState
from femdem_cli.fem.biaxial import BiaxialSimulation
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.fem.newton import NewtonOptions, StepController, TangentPolicy
from femdem_cli.progress import SILENT, Reporter

PAPER_PARTICLE_STEPS = 1.2e12   # SPEC §13: 200 Gauss points × 400 disks × ~1 500 calls × ~1e4


class ShippingExecutor(ProcessExecutor):
    """The process executor without residency, for ``state_transfer`` only: stateless
    workers, sent the committed states with every call that reads them and asked for the
    trial states back, which this driver holds (what a pool of stateless tasks would do).
    Bitwise the resident executor's answers (tests/coupling/test_executors.py)."""

    def __init__(self, states, material, point, workers: int = 2, **kw):
        super().__init__(states, material, point, workers, **kw)
        self.held = [st.copy() for st in states]
        self.trial_held = None

    def _call(self, op, args):
        if op in ("evaluate", "perturb", "operator"):
            # ship the states the call starts from with it
            src = self.held
            if op == "operator" and args[0][0] == "trial" and self.trial_held is not None:
                src, args = self.trial_held, [("committed",) + a[1:] for a in args]
            self._rpc("load", [(part,) for part in self.pick(src)])
            out = self._rpc(op, args)
            if op == "evaluate":
                # the trial states back: the shard promotes them and hands them over (the
                # next call ships its own states first, so nothing the workers keep is read)
                self._rpc("commit", [()] * len(args))
                self.trial_held = self.gather(self._rpc("states", [()] * len(args)))
            return out
        if op == "commit":
            self.held, self.trial_held = self.trial_held, None
            return [None] * len(args)
        if op == "states":
            return [[st.copy() for st in part] for part in self.pick(self.held)]
        if op == "load":
            self.held = [st.copy() for st in self.gather([a[0] for a in args])]
        return self._rpc(op, args)


def _law(st, mat, point, workers, resident=True) -> DemLaw:
    m = measures(st, mat)

    def executor(states):
        if resident:
            return make_executor("process", states, mat, point, workers)
        return ShippingExecutor(states, mat, point, workers)

    return DemLaw({"bench": st}, {"bench": np.asarray(m["stress"])}, {"bench": float(m["cn"])},
                  executor)


def coupled_run(st, mat, point, workers, nx, ny, steps) -> dict:
    mesh = rectangle_mesh(1.0, 2.0, nx, ny)
    labels = np.full(mesh.n_elements, "bench", dtype=object)
    law = _law(st, mat, point, workers)
    try:
        sim = BiaxialSimulation(mesh, labels, law, 1.0, "smooth",
                                TangentPolicy("averaged_first_n", 10), NewtonOptions(ED=0.01),
                                StepController(5e-4, 5e-5, 5e-4))
        its: list[int] = []
        t0 = time.perf_counter()
        status, cause = sim.run(steps * 5e-4, lambda rec: its.append(rec.scalars["iterations"]))
        wall = time.perf_counter() - t0
        iterations = int(sum(its))
    finally:
        law.close()
    return {"status": status, "cause": cause, "wall_s": wall, "iterations": iterations,
            "particle_steps": law.particle_steps, "gauss_points": mesh.n_gauss}


def state_transfer(st, mat, point, workers, n_points) -> dict:
    """Wall time of one evaluation of n_points REVs, resident against shipped states."""
    out = {}
    h = np.tile(np.diag([2e-4, -5e-4]), (n_points, 1, 1))
    for resident in (True, False):
        law = _law(st, mat, point, workers, resident)
        try:
            s0 = law.initial_state(np.full(n_points, "bench", dtype=object), 1.0)
            law.evaluate(s0, 0.1 * h)                     # workers warm
            t0 = time.perf_counter()
            law.evaluate(s0, h)
            out["resident_s" if resident else "shipped_s"] = time.perf_counter() - t0
        finally:
            law.close()
    out["shipping_overhead"] = out["shipped_s"] / out["resident_s"] - 1.0
    out["state_bytes_per_call"] = 2 * n_points * sum(
        a.nbytes for a in st.to_arrays().values())
    return out


def run_coupled_bench(st: RevState, mat: DemParams, quick: bool = False,
                      reporter: Reporter = SILENT) -> dict:
    workers = os.cpu_count() or 1
    point = (PointParams(IN=1e-3, LE=1, min_iterations=500, max_iterations=20000) if quick
             else PointParams(IN=1e-4, LE=2, min_iterations=10_000, max_iterations=200_000))
    res: dict = {}
    nx, ny = (1, 2) if quick else (5, 10)
    run = coupled_run(st, mat, point, workers, nx, ny, 1 if quick else 2)
    rate = run["particle_steps"] / run["wall_s"]
    res["fem_dem_run"] = run
    res["fem_dem_particle_steps_per_s"] = rate
    res["fem_dem_iterations_per_s"] = run["iterations"] / run["wall_s"]
    res["paper_scale_estimate_h"] = PAPER_PARTICLE_STEPS / rate / 3600.0
    reporter.log(f"coupled {nx}x{ny}: {run['particle_steps']:.3g} particle-steps in "
                 f"{run['wall_s']:.1f} s -> paper scale {res['paper_scale_estimate_h']:.2f} h")
    res["state_transfer"] = state_transfer(st, mat, point, workers, 4 * nx * ny)
    reporter.log(f"state transfer: {res['state_transfer']}")
    return res
