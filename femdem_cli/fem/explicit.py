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
* **Time step**: dt = safety · 2/(ω_max √(1+α)) with ω_max from the element bound
  (``lumped_mass.stable_time_step``) of the law's ``stiffness_bound`` (for REVs the affine
  contact operator, stiffer than the true one), re-estimated at every output row and every
  ``BOUND_EVERY`` of axial strain. The √(1+α): in the odd–even mode, the one that goes unstable
  first, the velocity has the sign of the displacement, so the local damping *adds* α|f| to the
  restoring force and the central-difference limit is ω dt < 2/√(1+α) in the linear worst
  case (1.53 at α = 0.7, not 2). Measured on a linear elastic 2 × 4 specimen
  (tests/fem/test_explicit.py): unstable from safety 1.06 at α = 0 and 1.20 at α = 0.7 with
  this scaling — 0.92 without it, so a safety of 1 was unstable with damping; with it, a
  safety up to 1 is stable whatever α.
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

from femdem_cli import interrupts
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
from femdem_cli.fem.second_gradient import SecondGradient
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
    platen_motion: str = "top"          # top: the top platen moves at V; both: each at V/2
    damping_frame: str = "absolute"     # absolute: α|f| against v; affine: against v − v_affine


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
    sg: SecondGradient | None = None   # the second-gradient regularisation (None: none)

    @property
    def area0(self) -> float:
        return self.mesh.width * self.mesh.height


def explicit_problem(mesh: RectangleMesh, element_labels: np.ndarray, law: GaussPointLaw,
                     sigma0: float, platens: str = "smooth",
                     options: ExplicitOptions | None = None,
                     regularisation: SecondGradient | None = None) -> ExplicitProblem:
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
        edges=np.ascontiguousarray(mesh.lateral_edges), sg=regularisation)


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
    if p.sg is not None:
        r += p.sg.force_flat(u)      # a function of u alone: nothing new to checkpoint
    return Frame(grad, dv, r, float(dv.sum()), jmin)


def stiffness_bound(p: ExplicitProblem, u: np.ndarray, law_state: Mapping
                    ) -> tuple[np.ndarray, float]:
    """The law's stiffness-bound operator (ng, 4, 4) and the stable time step it gives,
    safety × 2/(ω_max √(1+α)) over the elements (``lumped_mass.stable_time_step``). With the
    second gradient, ω²_max ≤ ω²_law + λ_max(M⁻¹ K_sg) (Weyl's inequality: both operators are
    symmetric positive semi-definite in the mass metric; λ_sg is computed once)."""
    geo = step_geometry(p.mesh.nodes + u, p.mesh.elements)
    c = p.law.stiffness_bound(law_state)
    ne = p.mesh.n_elements
    kin = kinematics(geo, np.zeros((ne, 8, 2)))
    ke = element_stiffness(law_state["stress"].reshape(ne, 4, 2, 2), c.reshape(ne, 4, 4, 4),
                           kin)
    dt0 = stable_time_step(ke, p.me)
    if p.sg is not None:
        dt0 = 2.0 / math.sqrt((2.0 / dt0) ** 2 + p.sg.max_eigenvalue(p.inv_m, p.free))
    return c, p.opt.safety * dt0 / math.sqrt(1.0 + p.opt.damping)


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
    """The platens' approach (> 0 in compression): the top's downward displacement when only
    the top moves (the bottom's mean is then exactly 0)."""
    return float(u[p.mesh.bottom, 1].mean() - u[p.mesh.top, 1].mean()) + 0.0


# the time step is re-estimated at every row and whenever the axial strain passes a multiple
# of this (the shipped row spacing, over which the bound was measured to move little): a
# coarse row_every must not leave dt at a bound the REVs have long left
BOUND_EVERY = 5.0e-4


def bound_mark(p: ExplicitProblem, u: np.ndarray) -> int:
    """How many multiples of ``BOUND_EVERY`` of axial strain the platen has passed."""
    return int(math.floor(top_displacement(p, u) / (BOUND_EVERY * p.mesh.height) + 1e-9))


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
    step failed), whether it ended on an output row, the Gauss points' increments h
    (ng, 2, 2), the law's per-point stats, the seconds in the law and in the FE."""
    state: ExplicitState | None
    frame: Frame | None
    row_done: bool
    h: np.ndarray | None
    stats: dict
    material_time: float
    fe_time: float
    cause: str | None


def affine_velocity(p: ExplicitProblem, v: np.ndarray) -> np.ndarray:
    """(ndof,): the platens' affine vertical field under velocities v (ndof,), linear in the
    reference height between the bottom's and the top's prescribed speeds; 0 laterally (the
    lateral faces move as the material wants)."""
    y = p.mesh.nodes[:, 1] / p.mesh.height
    v_bot, v_top = v[p.bc.bottom_v[0]], v[p.bc.top_v[0]]
    out = np.zeros(p.mesh.n_dofs)
    out[1::2] = v_bot + (v_top - v_bot) * y
    return out


def macro_step(p: ExplicitProblem, s: ExplicitState, fr: Frame, target: float,
               refresh: bool, hold: bool = False) -> Step:
    """Advance s (with fr its frame) by one macro step of central differences, landing the
    platens on the next output row (or ``target``) exactly; ``refresh``: the law's sync point
    (``material.py``); ``hold``: the platens stand still (no row is reached)."""
    t0 = time.perf_counter()
    H = p.mesh.height
    top_v, fixed, alpha = p.bc.top_v, p.bc.fixed, p.opt.damping
    dt = s.dt
    vp = 0.0 if hold else platen_velocity(p, s.c_wave, s.t + 0.5 * dt)
    top = top_displacement(p, s.u)
    next_row = min((s.row + 1) * p.opt.row_every * H, target)
    to_go = next_row - top
    row_done = not hold and vp * dt >= to_go - 1e-12 * H
    if row_done:
        dt = to_go / vp
    f = -fr.r
    f[fixed] = 0.0
    if alpha > 0:
        # "affine": a node moving with the platens' field is not resisted for it (local
        # damping against v alone pulls the upper specimen back whenever its force is not
        # zero, and the REVs' stress noise keeps it from zero)
        rel = s.v - affine_velocity(p, s.v) if p.opt.damping_frame == "affine" else s.v
        f -= alpha * np.abs(f) * np.sign(rel)
    v = s.v + dt * f * p.inv_m
    v[fixed] = 0.0
    if p.opt.platen_motion == "both":
        v[top_v] = -0.5 * vp
        v[p.bc.bottom_v] = 0.5 * vp
    else:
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
    dflat = du.reshape(-1)
    work = s.work + float(np.sum(fr.r[top_v] * dflat[top_v]))   # reaction x platen motion
    if p.opt.platen_motion == "both":
        work += float(np.sum(fr.r[p.bc.bottom_v] * dflat[p.bc.bottom_v]))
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
    return Step(new, nf, row_done, h, ev.stats, tm, tf + time.perf_counter() - t2, None)


def _failed(what: str) -> Step:
    return Step(None, None, False, None, {}, 0.0, 0.0, what)


class ExplicitSimulation:
    """The explicit scheme (a :class:`~femdem_cli.fem.record.Scheme`): the problem, the
    current :class:`ExplicitState`, and the state its row started from."""

    checkpoint_each_row = False

    def __init__(self, mesh: RectangleMesh, element_labels: np.ndarray, law: GaussPointLaw,
                 sigma0: float, platens: str = "smooth", options: ExplicitOptions | None = None,
                 regularisation: SecondGradient | None = None):
        self.problem = explicit_problem(mesh, element_labels, law, sigma0, platens, options,
                                        regularisation)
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
        status ``completed``, ``unstable`` (after a last, partial row with the work since the
        last row) or ``budget_reached``. ``on_row`` gets each row's record."""
        p = self.problem
        H = p.mesh.height
        tally = _RowTally(p, self.law.cost())
        fr = frame(p, self.state.u, self.state.law_state["stress"])
        mark = bound_mark(p, self.state.u)
        while self.top_displacement < target - 1e-12 * H:
            interrupts.check()
            s = self.state
            if s.macro_step >= p.opt.max_macro_steps:
                # a budget, not a failure: the runner keeps the rows of the last checkpoint
                # and --resume with a larger budget continues (bitwise: rows restart whole)
                return Status.BUDGET_REACHED.value, (
                    f"fem.explicit.max_macro_steps = {p.opt.max_macro_steps} reached at axial "
                    f"strain {self.top_displacement / H:.4g}; --resume with a larger "
                    "fem.explicit.max_macro_steps continues")
            out = macro_step(p, s, fr, target, self._refresh)
            self._refresh = False
            if out.cause is not None:
                cause = (f"macro step {s.macro_step + 1} at axial strain "
                         f"{self.top_displacement / H:.6g}: {out.cause}")
                if tally.steps and on_row is not None:
                    # the work since the last row is the run's too: one last, partial row
                    # (an unstable run is not resumed, so rows need not restart whole)
                    on_row(self._partial_row(fr, tally))
                return Status.UNSTABLE.value, cause
            self.state, fr = out.state, out.frame
            tally.add(out)
            now = bound_mark(p, self.state.u)
            passed, mark = now > mark, now
            if passed and not out.row_done:
                # the stiffness may have moved since the row began (row_every can be coarse)
                t3 = time.perf_counter()
                self.state = dataclasses.replace(
                    self.state, dt=stiffness_bound(p, self.state.u, self.state.law_state)[1])
                tally.fe_time += time.perf_counter() - t3
            if out.row_done:
                t3 = time.perf_counter()
                self._end_row(out.stats)
                tally.fe_time += time.perf_counter() - t3
                rec = self._record(fr, tally.info(self.state, self.law.cost()))
                self._refresh = True
                if on_row is not None:
                    on_row(rec)
                tally = _RowTally(p, self.law.cost())
        return Status.COMPLETED.value, ""

    def hold(self, steps: int) -> dict:
        """Keep the platens still for ``steps`` macro steps (a relaxation: nothing is written,
        no row is reached). Returns per step (steps,) arrays: ``kinetic`` energy,
        ``sign_flip_share`` (of the Gauss points whose strain increment reverses against the
        step before), ``particle_steps`` and the instantaneous ``EF``; and ``cause``, why a
        step failed ("" if none did)."""
        p = self.problem
        fr = frame(p, self.state.u, self.state.law_state["stress"])
        out = {k: [] for k in ("kinetic", "sign_flip_share", "particle_steps", "EF")}
        eps_prev, cost0, cause = None, self.law.cost().particle_steps, ""
        for _ in range(steps):
            st = macro_step(p, self.state, fr, math.inf, self._refresh, hold=True)
            self._refresh = False
            if st.cause is not None:
                cause = st.cause
                break
            self.state, fr = st.state, st.frame
            eps = _strain(st.h)
            flips = np.nan if eps_prev is None else _reversing_share(eps, eps_prev)
            eps_prev = eps
            cost = self.law.cost().particle_steps
            out["kinetic"].append(kinetic_energy(p, self.state.v))
            out["sign_flip_share"].append(flips)
            out["particle_steps"].append(cost - cost0)
            out["EF"].append(_out_of_balance(p, fr.r))
            cost0 = cost
        res = {k: np.array(v, dtype=float) for k, v in out.items()}
        res["cause"] = cause
        return res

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

    def _record(self, fr: Frame, info: dict, row: int | None = None) -> RowRecord:
        p, s = self.problem, self.state
        x = p.mesh.nodes + s.u
        bottom = p.mesh.bottom if p.opt.platen_motion == "both" else None
        scal = measures.global_response(x, s.u, fr.r, p.mesh.top, p.bc.top_v, fr.area,
                                        p.area0, p.mesh.height, p.sigma0, bottom)
        scal.update(info)
        extra = {} if p.sg is None else p.sg.gauss_fields(s.u)
        return RowRecord(s.row if row is None else row, scal, s.u.copy(),
                         np.array(s.law_state["stress"]), s.dev_strain.copy(), s.cn.copy(),
                         s.loc.copy(), [], extra)

    def _partial_row(self, fr: Frame, tally: "_RowTally") -> RowRecord:
        """The last good state as a row of its own, with the work since the last row."""
        return self._record(fr, tally.info(self.state, self.law.cost()), self.state.row + 1)


class _RowTally:
    """What a row adds up over its macro steps: the residual (for the row-averaged E_F), the
    instantaneous E_F, the Gauss points whose strain increment reverses from one macro step to
    the next, the REVs' DEM steps per call; and its cost and time split. Pairs of steps are
    taken within the row only, so that a run resumed at a row counts what the uninterrupted
    one did."""

    def __init__(self, p: ExplicitProblem, cost0):
        self.p, self.cost0, self.t_start = p, cost0, time.perf_counter()
        self.r_sum = np.zeros(p.mesh.n_dofs)
        self.steps, self.material_time, self.fe_time = 0, 0.0, 0.0
        self.ef2, self.flips, self.pairs = 0.0, 0.0, 0
        self.calls, self.dem_steps, self.one_step = 0, 0.0, 0
        self._eps = None

    def add(self, out: Step) -> None:
        self.steps += 1
        self.material_time += out.material_time
        self.fe_time += out.fe_time
        r = out.frame.r
        self.r_sum += r
        self.ef2 += _out_of_balance(self.p, r) ** 2
        eps = _strain(out.h)
        if self._eps is not None:
            self.flips += _reversing_share(eps, self._eps)
            self.pairs += 1
        self._eps = eps
        n = out.stats.get("dem_steps")
        if n is not None:
            self.calls += len(n)
            self.dem_steps += float(np.sum(n))
            self.one_step += int(np.count_nonzero(n == 1))

    def info(self, s: ExplicitState, cost) -> dict:
        """The row's scalars besides the response (``_info``'s and :meth:`jitter`'s)."""
        ef, kr = _ratios(self.p, s, self.r_sum / self.steps)
        out = _info(self.steps, s.dt, ef, kr, time.perf_counter() - self.t_start,
                    cost.particle_steps - self.cost0.particle_steps, self.material_time,
                    self.fe_time, cost.not_equilibrium - self.cost0.not_equilibrium)
        out.update(self.jitter())
        row_scalars = getattr(self.p.law, "row_scalars", None)
        if row_scalars is not None:      # a law's own row figures (coupling/lazy.py)
            out.update(row_scalars())
        return out

    def jitter(self) -> dict:
        """sign_flip_share: of the Gauss points, the mean share whose strain increment
        reverses (ε_n : ε_{n−1} < 0) between consecutive macro steps; EF_instant_rms: the RMS
        of the instantaneous out-of-balance ratio; dem_steps_per_call and
        one_step_call_share: the REV calls' mean DEM steps and the share that took one (NaN
        for a law without DEM)."""
        nan = math.nan
        return {"sign_flip_share": self.flips / self.pairs if self.pairs else nan,
                "EF_instant_rms": math.sqrt(self.ef2 / self.steps) if self.steps else nan,
                "dem_steps_per_call": self.dem_steps / self.calls if self.calls else nan,
                "one_step_call_share": self.one_step / self.calls if self.calls else nan}


def _strain(h: np.ndarray) -> np.ndarray:
    """sym(h) (ng, 2, 2) of the increments h (ng, 2, 2)."""
    return 0.5 * (h + np.swapaxes(h, 1, 2))


def _reversing_share(eps: np.ndarray, eps_prev: np.ndarray) -> float:
    """The share of Gauss points whose strain increment reverses: ε_n : ε_{n−1} < 0."""
    return float(np.mean(np.einsum("gij,gij->g", eps, eps_prev) < 0.0))


def _out_of_balance(p: ExplicitProblem, r: np.ndarray) -> float:
    """‖r_free‖/‖r_constrained‖."""
    rf = np.linalg.norm(r[p.free])
    rc = np.linalg.norm(r[~p.free])
    return float(rf / rc if rc > 0 else (0.0 if rf == 0 else np.inf))


def _ratios(p: ExplicitProblem, s: ExplicitState, r: np.ndarray) -> tuple[float, float]:
    """The out-of-balance ratio ‖r_free‖/‖r_constrained‖ of r, and kinetic energy over
    platen work."""
    kr = kinetic_energy(p, s.v) / s.work if s.work > 0 else 0.0
    return _out_of_balance(p, r), float(kr)


def _info(macro_steps, dt, ef, kr, wall, particle_steps, tm, tf, not_eq) -> dict:
    # "iterations" and "dem_steps": the file's names (``record.py``)
    return {"iterations": macro_steps, "macro_steps": macro_steps, "step_size": dt,
            "ED": np.nan, "EF": ef, "kinetic_ratio": kr, "wall_time": wall,
            "dem_steps": particle_steps, "step_cuts": 0, "material_time": tm, "fe_time": tf,
            "dem_not_equilibrium": not_eq}
