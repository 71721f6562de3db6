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

Code: the run's state is one frozen record, :class:`ExplicitState` (the checkpoint is that
record, field by field: ``to_checkpoint``/``from_checkpoint``), and a macro step is a function
of it, :func:`macro_step` (problem, state, frame) -> new state and frame, where the
:class:`ExplicitProblem` holds what never changes (mesh, law, masses, quadrature) and the
:class:`Frame` what the current configuration gives (∇N, det J, residual). The law's REVs are
the one part kept elsewhere (resident in workers); the record holds the law's state handle.
:class:`ExplicitSimulation` only drives: rows, their diagnostics and records.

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

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable, Mapping, NamedTuple

import numpy as np

from femdem_cli.fem import element_q8 as q8
from femdem_cli.fem import explicit_kernels as kern
from femdem_cli.fem import measures
from femdem_cli.fem.assembly import element_stiffness, kinematics, step_geometry
from femdem_cli.fem.boundary import BiaxialBC, biaxial_bc
from femdem_cli.fem.lumped_mass import element_masses, nodal_masses, stable_time_step
from femdem_cli.fem.material import GaussPointLaw
from femdem_cli.fem.mesh import RectangleMesh, element_of_gauss_point
from femdem_cli.fem.quadrature import gauss_1d, gauss_square
from femdem_cli.fem.record import RowRecord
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


@dataclass(frozen=True)
class ExplicitProblem:
    """What does not change during a run: mesh, law, loading, masses, quadrature."""
    mesh: RectangleMesh
    law: GaussPointLaw
    sigma0: float
    opt: ExplicitOptions
    bc: BiaxialBC
    gp_labels: np.ndarray       # (ng,) REV label per Gauss point
    me: np.ndarray              # (ne, 8) HRZ element masses
    inv_m: np.ndarray           # (ndof,) inverse lumped mass per dof
    free: np.ndarray            # (ndof,) bool: dofs not prescribed
    dn: np.ndarray              # (4, 8, 2) reference shape derivatives at the Gauss points
    w: np.ndarray               # (4,) Gauss weights
    en: np.ndarray              # (2, 3) edge shape functions at the edge Gauss points
    edn: np.ndarray             # (2, 3) their derivatives
    ew: np.ndarray              # (2,) edge Gauss weights
    elements: np.ndarray        # (ne, 8) contiguous
    edges: np.ndarray           # (m, 3) lateral edges, contiguous

    @property
    def area0(self) -> float:
        return self.mesh.width * self.mesh.height


def explicit_problem(mesh: RectangleMesh, element_labels: np.ndarray, law: GaussPointLaw,
                     sigma0: float, platens: str = "smooth",
                     options: ExplicitOptions | None = None) -> ExplicitProblem:
    bc = biaxial_bc(mesh, platens)
    pts, w = gauss_square(2)
    s_e, ew = gauss_1d(2)
    en, edn = (np.ascontiguousarray(a) for a in q8.edge_shape(s_e))
    return ExplicitProblem(
        mesh=mesh, law=law, sigma0=float(sigma0), opt=options or ExplicitOptions(), bc=bc,
        gp_labels=np.asarray(element_labels, dtype=object)[element_of_gauss_point(mesh)],
        me=element_masses(mesh.nodes, mesh.elements, DENSITY),
        inv_m=np.repeat(1.0 / nodal_masses(mesh, DENSITY), 2), free=~bc.fixed,
        dn=np.ascontiguousarray(q8.shape_grad(pts)), w=w, en=en, edn=edn, ew=ew,
        elements=np.ascontiguousarray(mesh.elements),
        edges=np.ascontiguousarray(mesh.lateral_edges))


@dataclass(frozen=True)
class ExplicitState:
    """Everything a run continues from, after a row or a macro step: the checkpoint is this
    record (:func:`to_checkpoint`), field by field. Arrays are never changed in place: a step
    makes a new record, so an older one (the row's start) stays valid."""
    u: np.ndarray               # (nn, 2) displacement
    v: np.ndarray               # (ndof,) velocity v_{n−1/2}
    dev_strain: np.ndarray      # (ng,) cumulative deviatoric strain
    cn: np.ndarray              # (ng,) coordination number of the last row's REV call
    loc: np.ndarray             # (ng,) localisation indicator of the last row
    c_base: np.ndarray          # (ng, 4, 4) row 0's stiffness bound (the secant's base)
    law_state: Mapping          # the law's state: "stress" (ng, 2, 2) and its own arrays
    t: float                    # time
    macro_step: int             # macro steps since the start
    row: int                    # rows after row 0
    work: float                 # platen work
    dt: float                   # time step of the current row
    c_wave: float               # P-wave speed of the initial bound (sets the platen speed)


# the checkpoint's "scalars" dataset, in this order (the files' layout)
_SCALARS = ("t", "macro_step", "row", "work", "dt", "c_wave")
_INTS = ("macro_step", "row")


def to_checkpoint(s: ExplicitState, law: GaussPointLaw) -> dict:
    """The state as the checkpoint's flat dict of arrays (``row`` also as ``step``: the old
    files' name of the same counter)."""
    out: dict = {}
    for f in dataclasses.fields(s):
        val = getattr(s, f.name)
        if f.name == "law_state":
            out.update({f"state/{k}": v for k, v in law.state_arrays(val).items()})
        elif f.name not in _SCALARS:
            out[f.name] = np.array(val, copy=True)
    out["scalars"] = np.array([getattr(s, k) for k in _SCALARS], dtype=float)
    out["step"] = np.array(s.row)
    return out


def from_checkpoint(d: Mapping, law: GaussPointLaw) -> ExplicitState:
    scal = dict(zip(_SCALARS, (float(x) for x in d["scalars"])))
    for k in _INTS:
        scal[k] = int(scal[k])
    law_state = law.restore_state(
        {k[6:]: np.array(v) for k, v in d.items() if k.startswith("state/")})
    # checkpoints written before the secant indicator lack the initial operator
    c_base = np.array(d["c_base"]) if "c_base" in d else law.stiffness_bound(law_state)
    return ExplicitState(u=np.array(d["u"]), v=np.array(d["v"]),
                         dev_strain=np.array(d["dev_strain"]), cn=np.array(d["cn"]),
                         loc=np.array(d["loc"]), c_base=c_base, law_state=law_state, **scal)


class Frame(NamedTuple):
    """What the current configuration gives: ∇N (ne, 4, 8, 2), Gauss weight × det J (ne, 4),
    the residual r = f_int − f_ext (ndof,), the area, and the smallest det J."""
    grad: np.ndarray
    dv: np.ndarray
    r: np.ndarray
    area: float
    jmin: float


def frame(p: ExplicitProblem, u: np.ndarray, stress: np.ndarray) -> Frame:
    """The frame of displacement u (nn, 2) under Gauss-point stresses (ng, 2, 2)."""
    ne = p.mesh.n_elements
    grad, dv, r = np.zeros((ne, 4, 8, 2)), np.zeros((ne, 4)), np.zeros(p.mesh.n_dofs)
    x = p.mesh.nodes + u
    jmin = kern.geometry(x, p.elements, p.dn, p.w, grad, dv)
    sig = np.ascontiguousarray(stress).reshape(-1, 4, 2, 2)
    kern.residual(x, sig, grad, dv, p.elements, p.edges, p.en, p.edn, p.ew, p.sigma0, r)
    return Frame(grad, dv, r, float(dv.sum()), jmin)


def stiffness_bound(p: ExplicitProblem, u: np.ndarray, law_state: Mapping
                    ) -> tuple[np.ndarray, float]:
    """The law's stiffness-bound operator (ng, 4, 4) and the stable time step it gives,
    safety × 2/ω_max over the elements (``lumped_mass.stable_time_step``)."""
    geo = step_geometry(p.mesh.nodes + u, p.mesh.elements)
    c = p.law.stiffness_bound(law_state)
    ne = p.mesh.n_elements
    kin = kinematics(geo, np.zeros((ne, 8, 2)))
    ke = element_stiffness(law_state["stress"].reshape(ne, 4, 2, 2), c.reshape(ne, 4, 4, 4),
                           kin)
    return c, p.opt.safety * stable_time_step(ke, p.me)


def initial_state(p: ExplicitProblem, law_state: Mapping) -> ExplicitState:
    """At rest, undeformed, under the REVs' own stresses; the first row's time step set."""
    c, dt = stiffness_bound(p, np.zeros((p.mesh.n_nodes, 2)), law_state)
    ng = p.mesh.n_gauss
    return ExplicitState(u=np.zeros((p.mesh.n_nodes, 2)), v=np.zeros(p.mesh.n_dofs),
                         dev_strain=np.zeros(ng), cn=np.full(ng, np.nan),
                         loc=measures.localisation(c), c_base=c, law_state=law_state,
                         t=0.0, macro_step=0, row=0, work=0.0, dt=dt,
                         c_wave=math.sqrt(float(np.max(c[:, 3, 3])) / DENSITY))


def top_displacement(p: ExplicitProblem, u: np.ndarray) -> float:
    return float(-u[p.mesh.top, 1].mean()) + 0.0


def platen_velocity(p: ExplicitProblem, c_wave: float, t: float) -> float:
    """Downward speed of the top platen at time t: a cosine ramp from rest, then V."""
    V = p.opt.transit_strain * c_wave
    tr = p.opt.ramp_transits * p.mesh.height / c_wave
    return V if t >= tr else 0.5 * V * (1.0 - math.cos(math.pi * t / tr))


def kinetic_energy(p: ExplicitProblem, v: np.ndarray) -> float:
    return 0.5 * float(np.sum(v ** 2 / p.inv_m))


def energy_scale(p: ExplicitProblem, c_wave: float) -> float:
    """σ0² A0 / M: the elastic energy of a stress σ0 over the specimen, the order of what an
    initial imbalance of the REVs' stresses against σ0 can release as motion."""
    return p.sigma0 ** 2 * p.area0 / (DENSITY * c_wave ** 2)


class Step(NamedTuple):
    """One macro step's outcome: the new state and frame (None when ``cause`` says why the
    step failed), whether it ended on an output row, the law's per-point stats, the seconds
    in the law and in the FE."""
    state: ExplicitState | None
    frame: Frame | None
    row_done: bool
    stats: dict
    material_time: float
    fe_time: float
    cause: str | None


def macro_step(p: ExplicitProblem, s: ExplicitState, fr: Frame, target: float,
               refresh: bool) -> Step:
    """Advance s (with fr its frame) by one macro step of central differences, landing the
    platen on the next output row (or ``target``) exactly; ``refresh``: the law's sync point
    (``material.py``)."""
    t0 = time.perf_counter()
    H = p.mesh.height
    top_v, fixed, alpha = p.bc.top_v, p.bc.fixed, p.opt.damping
    dt = s.dt
    vp = platen_velocity(p, s.c_wave, s.t + 0.5 * dt)
    top = top_displacement(p, s.u)
    next_row = min((s.row + 1) * p.opt.row_every * H, target)
    to_go = next_row - top
    row_done = vp * dt >= to_go - 1e-12 * H
    if row_done:
        dt = to_go / vp
    f = -fr.r
    f[fixed] = 0.0
    if alpha > 0:
        f -= alpha * np.abs(f) * np.sign(s.v)
    v = s.v + dt * f * p.inv_m
    v[fixed] = 0.0
    v[top_v] = -vp
    du = (dt * v).reshape(-1, 2)
    h = np.zeros((p.mesh.n_gauss, 2, 2))
    kern.step_gradients(du, fr.grad, p.elements, h)
    if not (np.isfinite(du).all() and np.isfinite(h).all()):
        return _failed("a non-finite displacement increment")
    tf = time.perf_counter() - t0
    t1 = time.perf_counter()
    ev = p.law.advance(s.law_state, h.copy(), measure=row_done, refresh=refresh)
    tm = time.perf_counter() - t1
    t2 = time.perf_counter()
    if ev.failed.any():
        g = int(np.nonzero(ev.failed)[0][0])
        why = ev.stats.get("cause", np.full(len(ev.failed), "failed"))[g]
        return _failed(f"Gauss point {g} ({p.gp_labels[g]}): {why}")
    work = s.work + float(np.sum(fr.r[top_v] * du.reshape(-1)[top_v]))  # reaction x platen motion
    u = s.u + du
    new = dataclasses.replace(
        s, u=u, v=v, law_state=ev.state, t=s.t + dt, macro_step=s.macro_step + 1, work=work,
        dev_strain=s.dev_strain + measures.deviatoric_strain_increment(h))
    nf = frame(p, u, new.law_state["stress"])
    cause = None
    if not nf.jmin > 0:
        cause = "an element inverted (det J <= 0)"
    elif not np.isfinite(nf.r).all():
        cause = "non-finite stresses"
    else:
        ke = kinetic_energy(p, v)
        scale = energy_scale(p, s.c_wave)
        if ke > p.opt.kinetic_limit * (work + scale):
            cause = (f"kinetic energy {ke:.3g} exceeds {p.opt.kinetic_limit:g} x (platen work "
                     f"{work:.3g} + sigma0^2 A / M {scale:.3g}): the time step {s.dt:.3g} is "
                     "above the stability bound (fem.explicit.safety) or the loading is far "
                     "from quasi-static")
    if cause is not None:
        return _failed(cause)
    return Step(new, nf, row_done, ev.stats, tm, tf + time.perf_counter() - t2, None)


def _failed(what: str) -> Step:
    return Step(None, None, False, {}, 0.0, 0.0, what)


class ExplicitSimulation:
    """The explicit scheme (a :class:`~femdem_cli.fem.record.Scheme`): the problem, the
    current :class:`ExplicitState`, and the state its row started from."""

    checkpoint_each_row = False

    def __init__(self, mesh: RectangleMesh, element_labels: np.ndarray, law: GaussPointLaw,
                 sigma0: float, platens: str = "smooth", options: ExplicitOptions | None = None):
        self.problem = explicit_problem(mesh, element_labels, law, sigma0, platens, options)
        self._law_state0 = law.initial_state(self.problem.gp_labels, self.problem.sigma0)
        self.state: ExplicitState | None = None      # set by initial_record or restore
        self._row_start: tuple[np.ndarray, np.ndarray] | None = None
        self._refresh = True                          # the law's next call is a sync point

    # -- what the runner reads ----------------------------------------------------------
    @property
    def mesh(self) -> RectangleMesh:
        return self.problem.mesh

    @property
    def law(self) -> GaussPointLaw:
        return self.problem.law

    @property
    def gp_labels(self) -> np.ndarray:
        return self.problem.gp_labels

    @property
    def row(self) -> int:
        return 0 if self.state is None else self.state.row

    @property
    def top_displacement(self) -> float:
        return 0.0 if self.state is None else top_displacement(self.problem, self.state.u)

    @property
    def ramp_strain(self) -> float:
        """Axial strain the platen applies while its speed ramps up from rest."""
        return 0.5 * self.problem.opt.transit_strain * self.problem.opt.ramp_transits

    def checkpoint(self) -> dict:
        return to_checkpoint(self.state, self.law)

    def restore(self, d: dict) -> None:
        self.state = from_checkpoint(d, self.law)
        self._refresh = True       # rows rebuild neighbour lists: where the run did
        self._start_row()

    def initial_record(self) -> RowRecord:
        p = self.problem
        self.state = s = initial_state(p, self._law_state0)
        self._start_row()
        fr = frame(p, s.u, s.law_state["stress"])
        ef, kr = _ratios(p, s, fr.r)
        return self._record(fr, _info(0, s.dt, ef, kr, 0.0, 0.0, 0.0, 0.0, 0))

    # -- the run ------------------------------------------------------------------------
    def run(self, target: float, on_row: Callable[[RowRecord], None] | None = None,
            on_note: Callable[[str], None] | None = None) -> tuple[str, str]:
        """Advance until the top displacement reaches ``target``; returns (status, cause),
        status ``completed`` or ``unstable``. ``on_row`` gets each row's record."""
        p = self.problem
        H = p.mesh.height
        cost0 = self.law.cost()
        t_row, tm, tf, steps_row = time.perf_counter(), 0.0, 0.0, 0
        r_sum = np.zeros(p.mesh.n_dofs)
        fr = frame(p, self.state.u, self.state.law_state["stress"])
        while self.top_displacement < target - 1e-12 * H:
            s = self.state
            if s.macro_step >= p.opt.max_macro_steps:
                return Status.UNSTABLE.value, (
                    f"macro step limit fem.explicit.max_macro_steps = {p.opt.max_macro_steps} "
                    f"reached at axial strain {self.top_displacement / H:.4g}")
            out = macro_step(p, s, fr, target, self._refresh)
            self._refresh = False
            if out.cause is not None:
                return Status.UNSTABLE.value, (
                    f"macro step {s.macro_step + 1} at axial strain "
                    f"{self.top_displacement / H:.6g}: {out.cause}")
            self.state, fr = out.state, out.frame
            tm += out.material_time
            tf += out.fe_time
            steps_row += 1
            r_sum += fr.r
            if out.row_done:
                t3 = time.perf_counter()
                self._end_row(out.stats)
                tf += time.perf_counter() - t3
                cost = self.law.cost()
                ef, kr = _ratios(p, self.state, r_sum / steps_row)
                r_sum[:] = 0.0
                rec = self._record(fr, _info(
                    steps_row, self.state.dt, ef, kr, time.perf_counter() - t_row,
                    cost.particle_steps - cost0.particle_steps, tm, tf,
                    cost.not_equilibrium - cost0.not_equilibrium))
                self._refresh = True
                if on_row is not None:
                    on_row(rec)
                cost0, t_row, tm, tf, steps_row = self.law.cost(), time.perf_counter(), 0.0, 0.0, 0
        return Status.COMPLETED.value, ""

    # -- rows ---------------------------------------------------------------------------
    def _start_row(self) -> None:
        """Keep what the row's secant operator is measured from: displacement and stresses
        at the row's start."""
        self._row_start = (self.state.u, np.array(self.state.law_state["stress"]))

    def _end_row(self, stats: dict) -> None:
        """The row's coordination numbers, the next row's time step, the row's secant
        localisation indicator; the next row starts here."""
        p, s = self.problem, self.state
        cn = np.asarray(stats["cn"], dtype=float) if "cn" in stats else s.cn
        _, dt = stiffness_bound(p, s.u, s.law_state)
        s = dataclasses.replace(s, row=s.row + 1, cn=cn, dt=dt)
        self.state = dataclasses.replace(s, loc=measures.localisation(self._row_secant(s)))
        self._start_row()

    def _row_secant(self, s: ExplicitState) -> np.ndarray:
        """(ng, 4, 4): the initial operator (row 0's bound: the REVs' elastic stiffness)
        corrected along the row's own strain increment (``measures.secant_operator``), h from
        the displacement since the row's start on the row-start configuration. The initial
        operator, not the row's bound: a rank-one correction of the elastic operator is the
        form of an elasto-plastic tangent, while the bound of a strained REV is anisotropic
        enough (measured: it loses ellipticity by itself at 2.6 % in 5 × 10 CN-A) that the
        correction flagged 72 of 200 points of the IMP specimen at 0.3 %, half-way to its peak."""
        u0, sig0 = self._row_start
        mesh = self.problem.mesh
        geo = step_geometry(mesh.nodes + u0, mesh.elements)
        du = (s.u - u0)[mesh.elements]
        h = np.einsum("eai,egaj->egij", du, geo.grad_n).reshape(-1, 2, 2)
        return measures.secant_operator(s.c_base, h, np.array(s.law_state["stress"]) - sig0)

    def _record(self, fr: Frame, info: dict) -> RowRecord:
        p, s = self.problem, self.state
        x = p.mesh.nodes + s.u
        scal = measures.global_response(x, s.u, fr.r, p.mesh.top, p.bc.top_v, fr.area,
                                        p.area0, p.mesh.height, p.sigma0)
        scal.update(info)
        return RowRecord(s.row, scal, s.u.copy(), np.array(s.law_state["stress"]),
                         s.dev_strain.copy(), s.cn.copy(), s.loc.copy(), [])


def _ratios(p: ExplicitProblem, s: ExplicitState, r: np.ndarray) -> tuple[float, float]:
    """The out-of-balance ratio ‖r_free‖/‖r_constrained‖ of r, and kinetic energy over
    platen work."""
    rf = np.linalg.norm(r[p.free])
    rc = np.linalg.norm(r[~p.free])
    ef = rf / rc if rc > 0 else (0.0 if rf == 0 else np.inf)
    kr = kinetic_energy(p, s.v) / s.work if s.work > 0 else 0.0
    return float(ef), float(kr)


def _info(macro_steps, dt, ef, kr, wall, particle_steps, tm, tf, not_eq) -> dict:
    # "iterations" and "dem_steps": the file's names (``record.py``)
    return {"iterations": macro_steps, "macro_steps": macro_steps, "step_size": dt,
            "ED": np.nan, "EF": ef, "kinetic_ratio": kr, "wall_time": wall,
            "dem_steps": particle_steps, "step_cuts": 0, "material_time": tm, "fe_time": tf,
            "dem_not_equilibrium": not_eq}
