"""Newton–Raphson for one load step, the operator policy, and the adaptive step controller.

One step (top displacement increment Δ) from the committed state:

1. **predictor** (iteration 1): Δu_c = prescribed, Δu_f = −K_ff⁻¹ (R_f(0) + K_fc Δu_c), with
   K built at h = 0 from the step operator — a linear extrapolation, so no material point is
   ever fed the jolt of a top row moved alone;
2. each later iterate: evaluate **all** points from their committed state with the iterate's
   total h, assemble R, test convergence, else solve K_ff δu = −R_f and update.

Convergence (paper App. A.2), tested after each evaluation so the accepted displacement and
the accepted stresses belong together: E_D = ‖δu_f‖/‖Δu_f‖ ≤ ED (δu the last correction;
unless ED is None, the paper's "NA") and,
unless EF is None, E_F = ‖R_f‖/‖R_c‖ ≤ EF (R_c the reactions at constrained dofs). Iterations
count linear solves. E_D after the predictor is 1 (its correction is all of Δu_f), so with ED
set the fastest step takes 2; with ED None a step whose predictor balances the forces takes 1.

A step fails on: no convergence in ``max_iterations``; NaN/inf; an inverted Gauss point
(det ΔF ≤ 0); a singular K_ff; a material point reporting failure; a growing error (E_D, or
E_F when E_F alone decides convergence, rising ``max_growth`` times in a row, by
``growth_ratio`` overall, while above round-off, or E_D > ``blowup``). Nothing needs
restoring on failure: the material map is pure and the committed states are untouched.

Acceleration (``NewtonOptions.acceleration``): ``none`` applies each correction δu = −K⁻¹R
whole (the paper's scheme). ``aitken`` relaxes it, u += ω_k δu_k, with the Irons–Tuck (vector
Aitken Δ²) factor ω_k = −ω_{k−1} δu_{k−1}·(δu_k − δu_{k−1}) / |δu_k − δu_{k−1}|², ω_1 = 1,
|ω| ≤ ``OMEGA_MAX``. A modified Newton whose operator is stiffer than the material converges
linearly at the rate 1 − K_true/K_used, which tends to 1 at a peak of strength (K_true → 0)
and exceeds 1 past it (K_true < 0): it stalls there whatever the step size. On one stiffness
direction Aitken's ω is K_used/K_true exactly (negative past the peak), so the relaxed
iteration converges in two corrections. E_D is measured on the unrelaxed correction δu, so a
small ω cannot fake convergence.

Operator policies (``OPERATORS``), i.e. which C enters K:

* ``exact``        – the law's tangent at every iterate's trial (full Newton; quadratic for an
  exact law);
* ``initial``      – the tangent at the initial state, frozen for the whole run;
* ``every_step``   – the tangent at the committed state (no trial), once per step;
* ``averaged_first_n`` – per step the tangent at the committed state for the first n converged
  steps, then their average frozen (the paper's modified Newton).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from femdem_cli.fem.assembly import Assembler, StepGeometry
from femdem_cli.fem.boundary import BiaxialBC
from femdem_cli.fem.material import GaussPointLaw, State, Trial

OPERATORS = ("exact", "initial", "every_step", "averaged_first_n")
ACCELERATIONS = ("none", "aitken")
OMEGA_MAX = 50.0


class TangentPolicy:
    """When to request C from the law and which C Newton uses. Its state is checkpointable."""

    def __init__(self, kind: str = "exact", n_steps: int = 10):
        if kind not in OPERATORS:
            raise ValueError(f"operator policy must be one of {OPERATORS}, got {kind!r}")
        self.kind = kind
        self.n_steps = int(n_steps)
        self.sum: np.ndarray | None = None       # (ng, 4, 4) running sum (averaged_first_n)
        self.count = 0                            # converged steps summed
        self.frozen: np.ndarray | None = None     # (ng, 4, 4)
        self._cache: tuple[int, np.ndarray] | None = None
        self.tangent_calls = 0

    def _tangent(self, law, committed, trial=None):
        self.tangent_calls += 1
        return law.tangent(committed, trial)

    def step_operator(self, law: GaussPointLaw, committed: State, step_id: int) -> np.ndarray:
        """C (ng, 4, 4) for the predictor (and, unless exact, the whole step). Cached per
        committed state so a retried step does not recompute it."""
        if self.frozen is not None:
            return self.frozen
        if self._cache is not None and self._cache[0] == step_id:
            return self._cache[1]
        c = self._tangent(law, committed)
        if self.kind == "initial":
            self.frozen = c
        self._cache = (step_id, c)
        return c

    def iterate_operator(self, law: GaussPointLaw, committed: State, trial: Trial,
                         c_step: np.ndarray) -> np.ndarray:
        """C at the iterate's trial (exact), else the step operator."""
        return self._tangent(law, committed, trial) if self.kind == "exact" else c_step

    def converged(self, c_step: np.ndarray) -> None:
        if self.kind != "averaged_first_n" or self.frozen is not None:
            return
        self.sum = c_step.copy() if self.sum is None else self.sum + c_step
        self.count += 1
        if self.count >= self.n_steps:
            self.frozen = self.sum / self.count

    def state(self) -> dict:
        out = {"count": np.array(self.count)}
        if self.sum is not None:
            out["sum"] = self.sum
        if self.frozen is not None:
            out["frozen"] = self.frozen
        return out

    def load_state(self, d: dict) -> None:
        self.count = int(d.get("count", 0))
        self.sum = d.get("sum")
        self.frozen = d.get("frozen")
        self._cache = None


@dataclass
class StepController:
    """Adaptive top-displacement step: grow ×``growth`` after a step converged within
    ``easy_iterations``; halve after a failure; never below ``minimum`` (the minimum itself is
    tried once before giving up)."""
    initial: float
    minimum: float
    maximum: float
    growth: float = 1.5
    easy_iterations: int = 6
    size: float = field(default=0.0)
    cuts: int = 0

    def __post_init__(self):
        if not (0 < self.minimum <= self.initial <= self.maximum):
            raise ValueError("need 0 < min_step <= initial_step <= max_step")
        if self.size == 0.0:
            self.size = self.initial

    def propose(self, remaining: float) -> float:
        return min(self.size, remaining)

    def accepted(self, iterations: int) -> None:
        if iterations <= self.easy_iterations:
            self.size = min(self.size * self.growth, self.maximum)

    def failed(self, attempted: float) -> bool:
        """Cut after a failure; False when the step may not be cut any further."""
        self.cuts += 1
        if attempted <= self.minimum * (1 + 1e-9):
            return False
        self.size = max(0.5 * attempted, self.minimum)
        return True

    def state(self) -> dict:
        return {"size": np.array(self.size), "cuts": np.array(self.cuts)}

    def load_state(self, d: dict) -> None:
        self.size = float(d["size"])
        self.cuts = int(d["cuts"])


@dataclass
class NewtonOptions:
    ED: float | None = 0.01
    EF: float | None = None
    max_iterations: int = 25
    max_growth: int = 2
    growth_ratio: float = 2.0      # ... and by this factor overall: a DEM stress carries
                                   # relaxation noise, and E_D wobbling at its noise floor is
                                   # not divergence (it ends on max_iterations instead)
    blowup: float = 1e2
    noise_floor: float = 1e-10     # E_D below this is round-off: its wobble is not divergence
    acceleration: str = "none"     # "aitken": relax each correction (see module docstring)


@dataclass
class StepResult:
    converged: bool
    cause: str                                # "" when converged
    du: np.ndarray                            # (nn, 2) step increment (last iterate)
    trial: Trial | None                       # accepted material trial (to commit)
    residual: np.ndarray | None               # (ndof,) at the accepted iterate
    h: np.ndarray | None                      # (ng, 2, 2)
    dv: np.ndarray | None                     # (ng,) current Gauss-point volumes
    operator: np.ndarray | None               # (ng, 4, 4) the last C used
    iterations: int
    ED: float
    EF: float
    history: list = field(default_factory=list)   # per iterate: (E_D, E_F, ‖R_f‖)
    material_time: float = 0.0
    fe_time: float = 0.0


def _fail(cause, du, it, ed, ef, hist, tm, tf):
    return StepResult(False, cause, du, None, None, None, None, None, it, ed, ef, hist, tm, tf)


def _norm_ratio(a: np.ndarray, b: np.ndarray) -> float:
    nb = np.linalg.norm(b)
    return float(np.linalg.norm(a) / nb) if nb > 0 else (0.0 if np.linalg.norm(a) == 0 else np.inf)


def _linear_solve(asm: Assembler, ke: np.ndarray, rhs: np.ndarray, sg) -> np.ndarray:
    """K_ff⁻¹ rhs, or with the second gradient (K_ff + K_sg,ff)⁻¹ rhs from the sparse block
    system in (u_f, v) (its v part is dropped: v is recomputed from u)."""
    k = asm.free_matrix(ke)
    if sg is None:
        return spla.splu(k).solve(rhs)
    return sg.block_solve(k, asm.free, rhs)


def solve_step(asm: Assembler, bc: BiaxialBC, law: GaussPointLaw, committed: State,
               geo: StepGeometry, delta: float, policy: TangentPolicy, step_id: int,
               opts: NewtonOptions, sg=None, u_n: np.ndarray | None = None) -> StepResult:
    """Solve one step of top displacement increment ``delta`` from the committed state.

    ``sg``: a ``second_gradient.SecondGradient`` (None: none), with ``u_n`` (nn, 2) the total
    displacement at the step's start. Its force r C u − Bᵀ v(u) joins the residual, and each
    linear solve takes u and v together (``SecondGradient.block_solve``): the exact Newton
    correction of the condensed problem, the added terms being quadratic."""
    mesh = asm.mesh
    ne, nn = mesh.n_elements, mesh.n_nodes
    free, cons = asm.free, asm.constrained
    tm = tf = 0.0

    t0 = time.perf_counter()
    c_step = policy.step_operator(law, committed, step_id)
    tm += time.perf_counter() - t0

    t0 = time.perf_counter()
    du = bc.increment(delta)                                  # constrained part, free = 0
    zero = np.zeros((nn, 2))
    kin = asm.kinematics(geo, zero)
    sig = committed["stress"].reshape(ne, 4, 2, 2)
    r0 = asm.residual(geo, kin, sig, zero)
    ke = asm.element_matrices(kin, sig, c_step.reshape(ne, 4, 4, 4))
    rhs = -(r0 + asm.matvec(ke, du))[free]
    if sg is not None:
        # f_sg is linear in u: f_sg(u_n) + K_sg Δu_c = f_sg(u_n + Δu_c)
        rhs = rhs - sg.force_flat(u_n + du.reshape(nn, 2))[free]
    try:
        d = _linear_solve(asm, ke, rhs, sg)
    except RuntimeError as exc:
        return _fail(f"singular stiffness in the predictor ({exc})", du.reshape(nn, 2), 1,
                     np.nan, np.nan, [], tm, tf + time.perf_counter() - t0)
    du[free] += d
    tf += time.perf_counter() - t0
    it, hist, c_used = 1, [], c_step
    ed = ef = np.nan
    prev, omega = None, 1.0   # last unrelaxed correction and its relaxation factor (aitken)

    while True:
        t0 = time.perf_counter()
        kin = asm.kinematics(geo, du.reshape(nn, 2))
        tf += time.perf_counter() - t0
        if not np.all(kin.J > 0):
            bad = np.nonzero(~(kin.J.ravel() > 0))[0]
            return _fail(f"inverted Gauss point(s) {bad[:5].tolist()} (det dF <= 0)",
                         du.reshape(nn, 2), it, ed, ef, hist, tm, tf)
        h = kin.h.reshape(-1, 2, 2)
        t0 = time.perf_counter()
        trial = law.evaluate(committed, h)
        tm += time.perf_counter() - t0
        if np.any(trial.failed):
            bad = np.nonzero(trial.failed)[0]
            causes = trial.stats.get("cause")
            why = f": {causes[bad[0]]}" if causes is not None else ""
            return _fail(f"material failure at Gauss point(s) {bad[:5].tolist()}"
                         + (f" (+{len(bad) - 5})" if len(bad) > 5 else "") + why,
                         du.reshape(nn, 2), it, ed, ef, hist, tm, tf)
        t0 = time.perf_counter()
        sig = trial.stress.reshape(ne, 4, 2, 2)
        r = asm.residual(geo, kin, sig, du.reshape(nn, 2))
        if sg is not None:
            r = r + sg.force_flat(u_n + du.reshape(nn, 2))
        ed = _norm_ratio(d, du[free])
        ef = _norm_ratio(r[free], r[cons])
        hist.append((ed, ef, float(np.linalg.norm(r[free]))))
        tf += time.perf_counter() - t0
        if not (np.isfinite(ed) and np.isfinite(ef)):
            return _fail("NaN or inf in the residual", du.reshape(nn, 2), it, ed, ef, hist, tm, tf)
        if (opts.ED is None or ed <= opts.ED) and (opts.EF is None or ef <= opts.EF):
            return StepResult(True, "", du.reshape(nn, 2), trial, r, h, kin.dv.ravel(), c_used,
                              it, ed, ef, hist, tm, tf)
        if it >= opts.max_iterations:
            return _fail(f"no convergence in {it} iterations (E_D={ed:.3g}, E_F={ef:.3g})",
                         du.reshape(nn, 2), it, ed, ef, hist, tm, tf)
        # divergence is judged on the criterion in use: with E_F alone, E_D's wobble where an
        # REV's stress jumps with the iterate is not divergence while the forces balance better
        col = 0 if opts.ED is not None else 1
        errs = [x[col] for x in hist]
        window = errs[-opts.max_growth - 1:]
        growing = (len(errs) > opts.max_growth and errs[-1] > opts.noise_floor
                   and all(b > a for a, b in zip(window, window[1:]))
                   and errs[-1] >= opts.growth_ratio * window[0])
        if growing or (len(errs) > 1 and ed > opts.blowup):
            return _fail(f"diverging Newton iterations (E_D={ed:.3g}, E_F={ef:.3g} at "
                         f"iteration {it})",
                         du.reshape(nn, 2), it, ed, ef, hist, tm, tf)
        t0 = time.perf_counter()
        c_used = policy.iterate_operator(law, committed, trial, c_step)
        tm += time.perf_counter() - t0
        t0 = time.perf_counter()
        ke = asm.element_matrices(kin, sig, c_used.reshape(ne, 4, 4, 4))
        try:
            d = _linear_solve(asm, ke, -r[free], sg)
        except RuntimeError as exc:
            return _fail(f"singular stiffness ({exc})", du.reshape(nn, 2), it, ed, ef, hist, tm, tf)
        if opts.acceleration == "aitken":
            if prev is not None:
                dd = d - prev
                den = float(dd @ dd)
                if den > 0.0:
                    omega = float(np.clip(-omega * float(prev @ dd) / den, -OMEGA_MAX, OMEGA_MAX))
            prev = d.copy()
        du[free] += omega * d
        it += 1
        tf += time.perf_counter() - t0
