"""Explicit quasi-static biaxial test: central differences on the Q8 mesh, each Gauss point's
law advanced once per macro step (SPEC §7b; ``fem.scheme: explicit``).

Same mesh, element, Gauss points, boundary conditions (bottom fixed, smooth or rough platens,
follower pressure σ0 on the current lateral faces) and co-rotational REV frames as the
implicit scheme (``biaxial.py``); only the way the specimen is advanced differs. One macro step
of the time step dt, from u_n, v_{n−1/2} and the Gauss-point stresses σ_n::

    r_n      = f_int(x_n, σ_n) − f_ext(x_n)             (explicit_kernels; assembly.py's formulas)
    f        = −r_n on free dofs, minus local damping α |f| sign(v_{n−1/2})
    v_{n+½}  = v_{n−½} + dt f / m      (free dofs; the platens prescribe theirs)
    Δu       = dt v_{n+½},   h = ∂Δu/∂x_n at every Gauss point
    σ_{n+1}  = law.advance(h)          (an REV: ⌈|h| / (rate dt_DEM)⌉ DEM steps at dem.IN)
    u_{n+1}  = u_n + Δu

Decisions (docs/fem.md, "Explicit scheme"):

* **Mass**: HRZ-lumped (``lumped_mass.py``: positive for Q8, unlike row sums), of density
  ρ = 1. ρ is fictitious: with the loading rate given as a dimensionless number the answer does
  not depend on it (time only rescales).
* **Loading rate**: ``transit_strain`` λ, the axial strain the platen applies while a P wave
  crosses the specimen: V = λ c with c = sqrt(M / ρ), M the largest C_yyyy of the initial
  stiffness bound. Quasi-static needs λ small next to the strains that matter; the row
  diagnostics say how well that held. The platen starts from rest, V(t) = V (1 − cos(π t/t_r))/2
  over t_r = ``ramp_transits`` transit times, then V.
* **Damping**: local non-viscous (Cundall): each free dof's unbalanced force is reduced by
  α |f| against the sign of its velocity. It acts on the *unbalanced* force only, so it adds
  nothing once the specimen is in equilibrium — the static answer is not biased (a viscous
  dashpot on the nodes would resist the steady deformation itself).
* **Time step**: dt = safety · 2/ω_max with ω_max from the element bound
  (``lumped_mass.stable_time_step``) of the law's ``stiffness_bound`` (for REVs the affine
  contact operator, stiffer than the true one), re-estimated at every output row.
* **Guard**: the run stops with status ``unstable`` and its cause when a displacement, velocity
  or stress is not finite, an element inverts, a law point fails (e.g. an unstable REV), or
  the kinetic energy exceeds ``kinetic_limit`` times the platen work done so far plus σ0² A0/M
  (what the REVs' initial imbalance against σ0 can release): a stable quasi-static run keeps
  it a small fraction; above the time-step bound it grows exponentially and trips within tens
  of steps.

Diagnostics per row: ``EF`` the out-of-balance ratio ‖r̄_free‖/‖r̄_constrained‖ of the residual
r̄ averaged over the row's macro steps (the E_F of the implicit scheme; averaged because each
REV's stress carries its own fluctuation, which an instantaneous residual would report as
imbalance — measured: 0.08 instantaneous past the peak of a 1 × 2 RS-A specimen), ``kinetic_ratio`` kinetic energy over platen work,
``macro_steps`` since the last row, ``dem_steps`` the particle-steps since the last row.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem import explicit_kernels as kern
from femdem_cli.fem import measures
from femdem_cli.fem.assembly import element_stiffness, kinematics, step_geometry
from femdem_cli.fem.boundary import biaxial_bc
from femdem_cli.fem.biaxial import StepRecord
from femdem_cli.fem.lumped_mass import element_masses, stable_time_step
from femdem_cli.fem.material import GaussPointLaw
from femdem_cli.fem.mesh import RectangleMesh, element_of_gauss_point
from femdem_cli.fem.quadrature import gauss_1d, gauss_square
from femdem_cli.status import Status

DENSITY = 1.0


@dataclass(frozen=True)
class ExplicitOptions:
    transit_strain: float = 2.0e-4
    ramp_transits: float = 10.0
    damping: float = 0.7
    safety: float = 0.5
    row_every: float = 5.0e-4
    kinetic_limit: float = 1.0
    max_macro_steps: int = 10_000_000


class ExplicitSimulation:
    """The explicit biaxial test as a stepping object (cf. ``biaxial.BiaxialSimulation``)."""

    def __init__(self, mesh: RectangleMesh, element_labels: np.ndarray, law: GaussPointLaw,
                 sigma0: float, platens: str = "smooth", options: ExplicitOptions | None = None):
        self.mesh, self.law = mesh, law
        self.sigma0 = float(sigma0)
        self.opt = options or ExplicitOptions()
        self.bc = biaxial_bc(mesh, platens)
        self.gp_labels = np.asarray(element_labels, dtype=object)[element_of_gauss_point(mesh)]
        self.state = law.initial_state(self.gp_labels, self.sigma0)
        self.me = element_masses(mesh.nodes, mesh.elements, DENSITY)
        m = np.bincount(mesh.elements.ravel(), self.me.ravel(), mesh.n_nodes)
        self.inv_m = np.repeat(1.0 / m, 2)                       # (ndof,)
        self.free = ~self.bc.fixed
        self.area0 = mesh.width * mesh.height
        pts, self._w = gauss_square(2)
        self._dn = np.ascontiguousarray(q8.shape_grad(pts))
        s_e, self._ew = gauss_1d(2)
        self._en, self._edn = (np.ascontiguousarray(a) for a in q8.edge_shape(s_e))
        self._elements = np.ascontiguousarray(mesh.elements)
        self._edges = np.ascontiguousarray(mesh.lateral_edges)
        self._grad = np.zeros((mesh.n_elements, 4, 8, 2))
        self._dv = np.zeros((mesh.n_elements, 4))
        self._r = np.zeros(mesh.n_dofs)
        self._h = np.zeros((mesh.n_gauss, 2, 2))
        # run state (the checkpoint)
        self.u = np.zeros((mesh.n_nodes, 2))
        self.v = np.zeros(mesh.n_dofs)                           # v_{n-1/2}
        self.dev_strain = np.zeros(mesh.n_gauss)
        self.t = 0.0
        self.macro_step = 0
        self.row = 0
        self.work = 0.0                                          # platen work
        self.dt = np.nan
        self.c_wave = np.nan
        self.step = 0                                            # rows written after row 0
        self.rebuild_next = True
        self.loc = np.full(mesh.n_gauss, np.nan)
        self.cn = np.full(mesh.n_gauss, np.nan)

    # -- state --------------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        return self.mesh.nodes + self.u

    @property
    def top_displacement(self) -> float:
        return float(-self.u[self.mesh.top, 1].mean()) + 0.0

    @property
    def energy_scale(self) -> float:
        """σ0² A0 / M: the elastic energy of a stress σ0 over the specimen, the order of what
        an initial imbalance of the REVs' stresses against σ0 can release as motion."""
        return self.sigma0 ** 2 * self.area0 / (DENSITY * self.c_wave ** 2)

    @property
    def ramp_strain(self) -> float:
        """Axial strain the platen applies while its speed ramps up from rest."""
        return 0.5 * self.opt.transit_strain * self.opt.ramp_transits

    @property
    def transit_time(self) -> float:
        return self.mesh.height / self.c_wave

    def platen_velocity(self, t: float) -> float:
        """Downward speed of the top platen at time t: a cosine ramp from rest, then V."""
        V = self.opt.transit_strain * self.c_wave
        tr = self.opt.ramp_transits * self.transit_time
        return V if t >= tr else 0.5 * V * (1.0 - math.cos(math.pi * t / tr))

    def checkpoint(self) -> dict:
        out = {"u": self.u.copy(), "v": self.v.copy(), "dev_strain": self.dev_strain.copy(),
               "step": np.array(self.step), "scalars": np.array(
                   [self.t, self.macro_step, self.row, self.work, self.dt, self.c_wave],
                   dtype=float), "cn": self.cn.copy(), "loc": self.loc.copy(),
               "c_base": self._c_base.copy()}
        out.update({f"state/{k}": v for k, v in self.law.state_arrays(self.state).items()})
        return out

    def restore(self, d: dict) -> None:
        self.u, self.v = np.array(d["u"]), np.array(d["v"])
        self.dev_strain = np.array(d["dev_strain"])
        self.step = int(d["step"])
        t, ms, row, work, dt, c = (float(x) for x in d["scalars"])
        self.t, self.macro_step, self.row, self.work, self.dt, self.c_wave = \
            t, int(ms), int(row), work, dt, c
        self.cn, self.loc = np.array(d["cn"]), np.array(d["loc"])
        self.state = self.law.restore_state(
            {k[6:]: np.array(v) for k, v in d.items() if k.startswith("state/")})
        self.rebuild_next = True          # rows rebuild neighbour lists: where the run did
        # checkpoints written before the secant indicator lack the initial operator
        self._c_base = (np.array(d["c_base"]) if "c_base" in d
                        else self.law.stiffness_bound(self.state))
        self._start_row()

    def _start_row(self) -> None:
        """Keep what the row's secant operator is measured from: configuration, displacement
        and stresses at the row's start."""
        self._row0 = (self.x.copy(), self.u.copy(), np.array(self.state["stress"]))

    def _row_secant(self) -> np.ndarray:
        """(ng, 4, 4): the initial operator (row 0's bound: the REVs' elastic stiffness)
        corrected along the row's own strain increment (``measures.secant_operator``), h from
        the displacement since the row's start on the row-start configuration. The initial
        operator, not the row's bound: a rank-one correction of the elastic operator is the
        form of an elasto-plastic tangent, while the bound of a strained REV is anisotropic
        enough (measured: it loses ellipticity by itself at 2.6 % in 5 × 10 CN-A) that the
        correction flagged 72 of 200 points of the IMP specimen at 0.3 %, half-way to its peak."""
        x0, u0, sig0 = self._row0
        c0 = self._c_base
        geo = step_geometry(x0, self.mesh.elements)
        du = (self.u - u0)[self.mesh.elements]
        h = np.einsum("eai,egaj->egij", du, geo.grad_n).reshape(-1, 2, 2)
        return measures.secant_operator(c0, h, np.array(self.state["stress"]) - sig0)

    # -- pieces -------------------------------------------------------------------------
    def _bound(self) -> np.ndarray:
        """Stiffness-bound operator (ng, 4, 4); sets dt (and, the first time, c)."""
        geo = step_geometry(self.x, self.mesh.elements)
        c = self.law.stiffness_bound(self.state)
        ne = self.mesh.n_elements
        kin = kinematics(geo, np.zeros((ne, 8, 2)))
        ke = element_stiffness(self.state["stress"].reshape(ne, 4, 2, 2), c.reshape(ne, 4, 4, 4),
                               kin)
        self.dt = self.opt.safety * stable_time_step(ke, self.me)
        if not np.isfinite(self.c_wave):
            self.c_wave = math.sqrt(float(np.max(c[:, 3, 3])) / DENSITY)
        return c

    def _record(self, r: np.ndarray, area: float, info: dict) -> StepRecord:
        scal = measures.global_response(self.x, self.u, r, self.mesh.top, self.bc.top_v,
                                        float(area), self.area0, self.mesh.height, self.sigma0)
        scal.update(info)
        return StepRecord(self.step, scal, self.u.copy(), np.array(self.state["stress"]),
                          self.dev_strain.copy(), self.cn.copy(), self.loc.copy(), [])

    def _kinetic(self) -> float:
        return 0.5 * float(np.sum(self.v ** 2 / self.inv_m))

    def _geometry(self) -> float:
        """∇N and dv of the current configuration into the work arrays; the smallest det J."""
        return kern.geometry(self.x, self._elements, self._dn, self._w, self._grad, self._dv)

    def _residual(self):
        """r (ndof,) = f_int − f_ext at the current configuration (``_geometry`` first), and
        the current area."""
        sig = np.ascontiguousarray(self.state["stress"]).reshape(-1, 4, 2, 2)
        kern.residual(self.x, sig, self._grad, self._dv, self._elements, self._edges, self._en,
                      self._edn, self._ew, self.sigma0, self._r)
        return self._r.copy(), float(self._dv.sum())

    def _ratios(self, r: np.ndarray) -> tuple[float, float]:
        rf = np.linalg.norm(r[self.free])
        rc = np.linalg.norm(r[~self.free])
        ef = rf / rc if rc > 0 else (0.0 if rf == 0 else np.inf)
        kr = self._kinetic() / self.work if self.work > 0 else 0.0
        return float(ef), float(kr)

    def initial_record(self) -> StepRecord:
        c = self._bound()
        self.loc = measures.localisation(c)
        self._c_base = c
        self._start_row()
        self._geometry()
        r, area = self._residual()
        ef, kr = self._ratios(r)
        return self._record(r, area, _info(0, self.dt, ef, kr, 0.0, 0.0, 0.0, 0.0, 0))

    # -- the run ------------------------------------------------------------------------
    def run(self, target: float, on_row: Callable[[StepRecord], None] | None = None
            ) -> tuple[str, str]:
        """Advance until the top displacement reaches ``target``; returns (status, cause),
        status ``completed`` or ``unstable``. ``on_row`` gets each row's record."""
        mesh, opt, bc = self.mesh, self.opt, self.bc
        H = mesh.height
        top_v = bc.top_v
        fixed = bc.fixed
        alpha = opt.damping
        cost0 = self.law.cost()
        t_row, tm, tf, steps_row = time.perf_counter(), 0.0, 0.0, 0
        r_sum = np.zeros(mesh.n_dofs)
        if not np.isfinite(self.dt):
            self._bound()
        self._geometry()
        r, _ = self._residual()
        while self.top_displacement < target - 1e-12 * H:
            if self.macro_step >= opt.max_macro_steps:
                return Status.UNSTABLE.value, (
                    f"macro step limit fem.explicit.max_macro_steps = {opt.max_macro_steps} "
                    f"reached at axial strain {self.top_displacement / H:.4g}")
            t0 = time.perf_counter()
            dt = self.dt
            vp = self.platen_velocity(self.t + 0.5 * dt)
            # the last step lands the platen exactly on the row (or the target)
            next_row = min((self.row + 1) * opt.row_every * H, target)
            to_go = next_row - self.top_displacement
            if vp * dt >= to_go - 1e-12 * H:
                dt = to_go / vp
                row_step = True
            else:
                row_step = False
            f = -r
            f[fixed] = 0.0
            if alpha > 0:
                f -= alpha * np.abs(f) * np.sign(self.v)
            v = self.v + dt * f * self.inv_m
            v[fixed] = 0.0
            v[top_v] = -vp
            du = (dt * v).reshape(-1, 2)
            h = self._h
            kern.step_gradients(du, self._grad, self._elements, h)
            if not (np.isfinite(du).all() and np.isfinite(h).all()):
                return Status.UNSTABLE.value, self._cause("a non-finite displacement increment")
            tf += time.perf_counter() - t0
            t1 = time.perf_counter()
            ev = self.law.advance(self.state, h.copy(), measure=row_step,
                                  refresh=self.rebuild_next)
            self.rebuild_next = False
            tm += time.perf_counter() - t1
            t2 = time.perf_counter()
            if ev.failed.any():
                g = int(np.nonzero(ev.failed)[0][0])
                why = ev.stats.get("cause", np.full(len(ev.failed), "failed"))[g]
                return Status.UNSTABLE.value, self._cause(f"Gauss point {g} ({self.gp_labels[g]}): {why}")
            self.work += float(np.sum(r[top_v] * du.reshape(-1)[top_v]))  # reaction x platen motion
            self.state = ev.state
            self.u = self.u + du
            self.v = v
            self.t += dt
            self.macro_step += 1
            steps_row += 1
            self.dev_strain = self.dev_strain + measures.deviatoric_strain_increment(h)
            if not self._geometry() > 0:
                return Status.UNSTABLE.value, self._cause("an element inverted (det J <= 0)")
            r, area = self._residual()
            if not np.isfinite(r).all():
                return Status.UNSTABLE.value, self._cause("non-finite stresses")
            r_sum += r
            ke = self._kinetic()
            if ke > opt.kinetic_limit * (self.work + self.energy_scale):
                return Status.UNSTABLE.value, self._cause(
                    f"kinetic energy {ke:.3g} exceeds {opt.kinetic_limit:g} x (platen work "
                    f"{self.work:.3g} + sigma0^2 A / M {self.energy_scale:.3g}): the time step "
                    f"{self.dt:.3g} is above the stability bound (fem.explicit.safety) or the "
                    "loading is far from quasi-static")
            tf += time.perf_counter() - t2
            if row_step:
                self.row += 1
                self.step += 1
                if "cn" in ev.stats:
                    self.cn = np.asarray(ev.stats["cn"], dtype=float)
                t3 = time.perf_counter()
                self._bound()                     # the next row's time step
                self.loc = measures.localisation(self._row_secant())
                self._start_row()
                tf += time.perf_counter() - t3
                cost = self.law.cost()
                ef, kr = self._ratios(r_sum / steps_row)
                r_sum[:] = 0.0
                rec = self._record(r, area, _info(
                    steps_row, self.dt, ef, kr, time.perf_counter() - t_row,
                    cost.particle_steps - cost0.particle_steps, tm, tf,
                    cost.not_equilibrium - cost0.not_equilibrium))
                self.rebuild_next = True
                if on_row is not None:
                    on_row(rec)
                cost0, t_row, tm, tf, steps_row = self.law.cost(), time.perf_counter(), 0.0, 0.0, 0
        return Status.COMPLETED.value, ""

    def _cause(self, what: str) -> str:
        return (f"macro step {self.macro_step + 1} at axial strain "
                f"{self.top_displacement / self.mesh.height:.6g}: {what}")


def _info(macro_steps, dt, ef, kr, wall, dem_steps, tm, tf, not_eq) -> dict:
    return {"iterations": macro_steps, "macro_steps": macro_steps, "step_size": dt,
            "ED": np.nan, "EF": ef, "kinetic_ratio": kr, "wall_time": wall,
            "dem_steps": dem_steps, "step_cuts": 0, "material_time": tm, "fe_time": tf,
            "dem_not_equilibrium": not_eq}
