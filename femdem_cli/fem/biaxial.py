"""The biaxial FE problem as a stepping object: mesh + BCs + law + committed state.

Independent of configs and files (the runner in experiments/ adds those), so tests and the
FEM×DEM coupling drive it directly. Everything that defines the run's state lies in
:meth:`BiaxialSimulation.checkpoint` as plain arrays (total displacement, committed Gauss-point
states, cumulative deviatoric strain, operator policy, step controller).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from femdem_cli import interrupts
from femdem_cli.fem import measures
from femdem_cli.fem.assembly import Assembler
from femdem_cli.fem.boundary import biaxial_bc
from femdem_cli.fem.material import GaussPointLaw
from femdem_cli.fem.mesh import RectangleMesh, element_of_gauss_point
from femdem_cli.fem.record import RowRecord
from femdem_cli.fem.newton import NewtonOptions, StepController, StepResult, TangentPolicy, solve_step
from femdem_cli.status import Status


class BiaxialSimulation:
    """The implicit scheme (a :class:`~femdem_cli.fem.record.Scheme`): a row per converged step."""

    checkpoint_each_row = True

    def __init__(self, mesh: RectangleMesh, element_labels: np.ndarray, law: GaussPointLaw,
                 sigma0: float, platens: str = "smooth", policy: TangentPolicy | None = None,
                 newton: NewtonOptions | None = None, controller: StepController | None = None,
                 regularisation=None):
        self.mesh = mesh
        self.sg = regularisation      # a second_gradient.SecondGradient, or None
        self.law = law
        self.sigma0 = float(sigma0)
        self.bc = biaxial_bc(mesh, platens)
        self.asm = Assembler(mesh, self.bc.fixed, self.sigma0)
        self.policy = policy or TangentPolicy("exact")
        self.newton = newton or NewtonOptions()
        self.controller = controller or StepController(5e-4, 5e-5, 2e-3)
        self.gp_labels = np.asarray(element_labels, dtype=object)[element_of_gauss_point(mesh)]
        self.committed = law.initial_state(self.gp_labels, self.sigma0)
        self.u = np.zeros((mesh.n_nodes, 2))
        self.dev_strain = np.zeros(mesh.n_gauss)
        self.row = 0
        self.area0 = mesh.width * mesh.height

    # -- state -----------------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        return self.mesh.nodes + self.u

    @property
    def top_displacement(self) -> float:
        """Downward displacement of the top platen (> 0 in compression)."""
        return float(-self.u[self.mesh.top, 1].mean()) + 0.0

    def checkpoint(self) -> dict:
        # "step": the row counter's name in the files
        out = {"u": self.u.copy(), "dev_strain": self.dev_strain.copy(), "step": np.array(self.row)}
        out.update({f"state/{k}": v for k, v in self.law.state_arrays(self.committed).items()})
        out.update({f"policy/{k}": v for k, v in self.policy.state().items()})
        out.update({f"controller/{k}": v for k, v in self.controller.state().items()})
        return out

    def restore(self, d: dict) -> None:
        self.u = np.array(d["u"])
        self.dev_strain = np.array(d["dev_strain"])
        self.row = int(d["step"])
        self.committed = self.law.restore_state(
            {k[6:]: np.array(v) for k, v in d.items() if k.startswith("state/")})
        self.policy.load_state({k[7:]: np.array(v) for k, v in d.items() if k.startswith("policy/")})
        self.controller.load_state({k[11:]: v for k, v in d.items() if k.startswith("controller/")})
        if self.row == 0:
            # the operator of step 1 is computed with row 0 (initial_record) and counted in
            # row 0; the checkpoint does not hold it, so compute it the same way again, or
            # step 1 would compute it and count it twice (dem_steps not the uninterrupted run's)
            self.policy.step_operator(self.law, self.committed, self.row)

    def _cost(self) -> tuple[float, int]:
        return float(self.law.particle_steps), int(self.law.not_equilibrium_calls)

    # -- stepping --------------------------------------------------------------------------
    def initial_record(self) -> RowRecord:
        geo = self.asm.geometry(self.x)
        kin = self.asm.kinematics(geo, np.zeros_like(self.u))
        sig = self.committed["stress"].reshape(-1, 4, 2, 2)
        r = self.asm.residual(geo, kin, sig, np.zeros_like(self.u))
        if self.sg is not None:
            r = r + self.sg.force_flat(self.u)
        # the operator of step 1 is computed here: its DEM work is row 0's, so that the rows
        # add up to the whole run's cost (tangent runs of an elastic policy included)
        cost0 = self._cost()[0]
        c = self.policy.step_operator(self.law, self.committed, self.row)
        dem0 = self._cost()[0] - cost0
        return self._record(r, kin.dv.sum(), c, {"iterations": 0, "step_size": 0.0, "ED": 0.0,
                                                 "EF": 0.0, "wall_time": 0.0, "dem_steps": dem0,
                                                 "step_cuts": 0, "material_time": 0.0,
                                                 "fe_time": 0.0, "dem_not_equilibrium": 0},
                            None, [])

    def attempt(self, delta: float) -> StepResult:
        """Try one step of top displacement increment delta; the state is not changed.

        At the minimum step a growing error does not end the attempt (there is no smaller
        step to retreat to, so stopping early would only end the run): only max_iterations,
        NaN or a blow-up do. Past the peak, E_F doubles and recovers within a few iterations
        as REVs slip (measured: runs stopped there on "diverging" iterations otherwise)."""
        geo = self.asm.geometry(self.x)
        opts = self.newton
        if delta <= self.controller.minimum * (1.0 + 1e-9):
            opts = dataclasses.replace(opts, max_growth=opts.max_iterations)  # never met
        return solve_step(self.asm, self.bc, self.law, self.committed, geo, delta, self.policy,
                          self.row, opts, self.sg, self.u)

    def commit(self, res: StepResult, info: dict) -> RowRecord:
        """Accept a converged step: new displacement, committed states, ε_d; return its record."""
        self.law.commit(res.trial)
        self.u = self.u + res.du
        sig0 = self.committed["stress"]
        self.committed = res.trial.state
        self.dev_strain = self.dev_strain + measures.deviatoric_strain_increment(res.h)
        self.policy.converged(res.operator)       # the step operator unless the policy is exact
        self.row += 1
        secant = measures.secant_operator(res.operator, res.h,
                                          self.committed["stress"] - sig0)
        return self._record(res.residual, res.dv.sum(), secant, info, res.trial, res.history)

    def _record(self, r, area, c, info, trial, history) -> RowRecord:
        """c (ng, 4, 4): the operator whose localisation indicator the row carries."""
        scal = measures.global_response(self.x, self.u, r, self.mesh.top, self.bc.top_v, float(area),
                                        self.area0, self.mesh.height, self.sigma0)
        scal.update(info)
        cn = np.full(self.mesh.n_gauss, np.nan)
        if trial is not None and "cn" in trial.stats:
            cn = np.asarray(trial.stats["cn"], dtype=float)
        extra = {} if self.sg is None else self.sg.gauss_fields(self.u)
        return RowRecord(self.row, scal, self.u.copy(), self.committed["stress"].copy(),
                          self.dev_strain.copy(), cn, measures.localisation(c), history, extra)

    def run(self, target: float, on_row: Callable[[RowRecord], None] | None = None,
            on_note: Callable[[str], None] | None = None) -> tuple[str, str]:
        """Step the top down to displacement ``target``; ``on_row`` gets each converged
        step's record, ``on_note`` a line for each cut step. Returns (status, cause) with
        status ``completed`` or ``min_step_reached``."""
        tol = 1e-12 * self.mesh.height
        while self.top_displacement < target - tol:
            t0, (cost0, neq0), cuts, tm, tf = time.perf_counter(), self._cost(), 0, 0.0, 0.0
            while True:
                interrupts.check()
                delta = self.controller.propose(target - self.top_displacement)
                res = self.attempt(delta)
                tm += res.material_time
                tf += res.fe_time
                if res.converged:
                    break
                cuts += 1
                if on_note is not None:
                    on_note(f"step {self.row + 1}: size {delta:.3g} failed: {res.cause}")
                if not self.controller.failed(delta):
                    return Status.MIN_STEP_REACHED.value, (
                        f"step {self.row + 1} at axial strain {self.top_displacement / self.mesh.height:.6g}: "
                        f"{res.cause}; step {delta:.3g} cannot be cut below min_step "
                        f"{self.controller.minimum:.3g}")
            self.controller.accepted(res.iterations)
            cost, neq = self._cost()
            rec = self.commit(res, {"iterations": res.iterations, "step_size": delta, "ED": res.ED,
                                    "EF": res.EF, "wall_time": time.perf_counter() - t0,
                                    "dem_steps": cost - cost0, "step_cuts": cuts,
                                    "material_time": tm, "fe_time": tf,
                                    "dem_not_equilibrium": neq - neq0})
            if on_row is not None:
                on_row(rec)
        return Status.COMPLETED.value, ""
