"""The Gauss-point material protocol the FE sees (it knows nothing of DEM).

A law is a batched session over Gauss points with explicit trial handles::

    evaluate(state, h)         -> Trial(base=state, h, stress, state=trial_state, failed, stats)
    tangent(state, trial=None) -> C     # (n, 4, 4), C[2i+j, 2k+l] = dσ_ij/dh_kl
    commit(trial)                       # the step converged with this trial

``state`` is always the *committed* state. ``tangent`` takes it beside the trial because an
analytic law holds no state of its own, so the operator at the committed state (``trial``
None) needs it passed; a trial must say it was computed from that very state
(``trial.base is state``, else ``ValueError``).

Its *answers* are pure — a function of the committed state and h, whatever ran before (so any
backend gives bitwise the same numbers) — but it need not be stateless: the DEM law keeps its
REVs resident in workers, and ``commit`` promotes the trial it is handed, which must be the
last evaluation's (it checks, and raises otherwise). A tangent asked at an older trial is
still that trial's: the DEM law re-evaluates ``trial.h`` from ``trial.base`` first (counted in
its cost). The analytic laws hold nothing; their states are the arrays.

* ``h`` (n, 2, 2) is the *total* displacement-gradient increment of the current step,
  h = ∂Δu/∂x_n on the step-start configuration (full, non-symmetric: it carries rotation).
  Every Newton iterate re-evaluates every point from its committed (step-start) state.
* A :class:`Trial` carries what it is a trial of (``base``, the committed state it was computed
  from, and ``h``), its Cauchy ``stress`` (tension positive), the trial ``state``, ``failed``
  and ``stats``. After ``commit(trial)`` the committed state is ``trial.state``.
* C is the full non-symmetric 4 × 4 operator; nobody symmetrises it.
* A state is a mapping whose ``state["stress"]`` (n, 2, 2) is the stress of that state, so the
  residual at h = 0 needs no evaluation; everything else in it is the law's own business (the
  DEM law keeps its REVs in its executor, which need not share one leading axis). Because
  evaluation is pure, a failed step restores nothing: the committed state is simply kept.
* ``tangent`` is separate from ``evaluate`` because for a DEM REV it costs extra REV runs;
  the Newton policy decides *when* to ask for it, the law decides *how* it is computed.
* ``failed`` (n,) flags points that could not produce a stress (e.g. an unstable REV); the
  Newton step is then cut. ``stats["cause"]`` (n,) str, when present, says why per point.
* ``stats`` may carry per-point ``cn`` (n,) (stored as gp_cn) and ``not_equilibrium`` (the
  number of calls that ended without reaching their equilibrium level); analytic laws give none.

Declared members every law has (:class:`AnalyticLaw` gives the trivial ones):

* ``commit(trial)`` — the step converged with this trial (the one returned by the last
  ``evaluate``); a law that keeps REVs resident in workers promotes its trial copies then;
* ``close()`` — release workers (called once, at the end of a run or on any error);
* ``particle_steps`` — cumulative DEM particle-steps (grains × time steps, tangent runs
  included): the machine-independent cost read around each step for ``dem_steps``;
* ``not_equilibrium_calls`` — cumulative count of REV calls that ended on max_iterations
  without their equilibrium level (recorded per step, never hidden);
* ``state_arrays(state)`` / ``restore_state(arrays)`` — a state as a flat dict of arrays for
  the checkpoint, and back (bitwise);
* ``cost()`` — a :class:`LawCost` record (particle-steps, point calls, calls without
  equilibrium, ...), the same on every law, the verification laws included (their ``calls``
  count every point of every ``evaluate`` and ``advance``), so a cost chart never mixes
  counted and uncounted runs.

The explicit scheme (``fem/explicit.py``) uses two more members:

* ``advance(state, h, measure=False, refresh=False) -> Trial`` — strain every point by h
  (n, 2, 2) *from its current state* and keep the result: the returned Trial (``base`` the
  state it advanced from) is already committed, its ``state`` the new committed state; it is
  not handed to ``commit`` (nothing to restore: an explicit step is never retried). For an
  REV this is one call of a few DEM steps at ``dem.IN`` with no relaxation
  (``dem/resident.py``); ``measure`` asks for per-point statistics (``cn``) on this call;
  ``refresh`` marks the driver's fixed sync points (its first call, and the first after each
  output row or a restore), where a law may refresh its caches (an REV rebuilds its neighbour
  lists) so that a resumed run does so exactly where the uninterrupted one did;
* ``stiffness_bound(state)`` — an operator C (n, 4, 4) at least as stiff as the material at
  ``state``, for the stable time step (the affine contact operator of an REV; an analytic
  law's exact tangent at ``state``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol, runtime_checkable

import numpy as np

State = Mapping  # at least "stress" (n, 2, 2)


@dataclass
class Trial:
    """A law's answer at ``h`` from the committed state ``base``: the handle that ``tangent``
    and ``commit`` take, so a law never has to guess which evaluation is meant."""
    base: State                              # the committed state it was computed from
    h: np.ndarray                            # (n, 2, 2) the increment it is a trial of
    stress: np.ndarray                       # (n, 2, 2) Cauchy, tension positive
    state: State                             # trial state (the committed one once committed)
    failed: np.ndarray                       # (n,) bool
    stats: dict = field(default_factory=dict)


def check_base(state: State, trial: Trial | None) -> None:
    """``tangent``'s guard: an operator at a trial of another state would be silently wrong."""
    if trial is not None and trial.base is not state:
        raise ValueError("tangent asked at a trial that was not evaluated from the given "
                         "state")


@dataclass
class LawCost:
    """What a law has cost so far: DEM particle-steps (grains × time steps, tangent runs
    included), point calls (one point evaluated once), and calls that ended on
    ``max_iterations`` without their equilibrium level."""
    particle_steps: float = 0.0
    calls: int = 0
    not_equilibrium: int = 0
    forced_particle_steps: float = 0.0   # of particle_steps, those only dem.min_iterations asked for
    tangent_fallbacks: int = 0           # points whose perturbation failed (condensed C instead)


@runtime_checkable
class GaussPointLaw(Protocol):
    name: str
    particle_steps: float
    not_equilibrium_calls: int
    grains: int | None          # grains of the largest REV behind a point (None: no REV)

    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        """Committed state for points with REV labels (n,), confined at σ0."""

    def evaluate(self, state: State, h: np.ndarray) -> Trial:
        ...

    def tangent(self, state: State, trial: Trial | None = None) -> np.ndarray:
        ...

    def commit(self, trial: Trial) -> None:
        ...

    def close(self) -> None:
        ...

    def state_arrays(self, state: State) -> dict:
        ...

    def restore_state(self, arrays: dict) -> State:
        ...

    def advance(self, state: State, h: np.ndarray, measure: bool = False,
                refresh: bool = False) -> Trial:
        ...

    def stiffness_bound(self, state: State) -> np.ndarray:
        ...

    def cost(self) -> LawCost:
        ...


class AnalyticLaw:
    """Base of the verification laws: states are dicts of arrays with leading axis n, nothing
    is resident anywhere, no DEM cost. A subclass gives ``_evaluate(state, h) -> (stress,
    trial_state, failed)`` and ``_tangent(state, h) -> C`` (the operator at h from ``state``);
    the base builds the :class:`Trial` and counts the calls, so no law can forget to."""

    particle_steps = 0.0
    not_equilibrium_calls = 0
    calls = 0

    def evaluate(self, state: State, h: np.ndarray) -> Trial:
        self.calls += h.shape[0]
        stress, trial_state, failed = self._evaluate(state, h)
        return Trial(state, np.array(h, copy=True), stress, trial_state, failed)

    def tangent(self, state: State, trial: Trial | None = None) -> np.ndarray:
        check_base(state, trial)
        h = np.zeros((state["stress"].shape[0], 2, 2)) if trial is None else trial.h
        return self._tangent(state, h)

    def commit(self, trial: Trial) -> None:
        pass

    def advance(self, state: State, h: np.ndarray, measure: bool = False,
                refresh: bool = False) -> Trial:
        return self.evaluate(state, h)

    def stiffness_bound(self, state: State) -> np.ndarray:
        return self.tangent(state)

    def cost(self) -> LawCost:
        return LawCost(0.0, int(self.calls), 0)

    grains = None  # no grains behind an analytic point

    def close(self) -> None:
        pass

    def state_arrays(self, state: State) -> dict:
        return copy_state(state)

    def restore_state(self, arrays: dict) -> State:
        return copy_state(arrays)


def copy_state(state: State) -> dict:
    return {k: np.array(v, copy=True) for k, v in state.items()}


def numerical_tangent(law: GaussPointLaw, state: State, h: np.ndarray,
                      eps: float = 1e-6) -> np.ndarray:
    """Central-difference C (n, 4, 4) of a law's stress, for tests and for laws without one."""
    n = h.shape[0]
    c = np.empty((n, 4, 4))
    for kl in range(4):
        dh = np.zeros((2, 2))
        dh.flat[kl] = eps
        sp = law.evaluate(state, h + dh).stress.reshape(n, 4)
        sm = law.evaluate(state, h - dh).stress.reshape(n, 4)
        c[:, :, kl] = (sp - sm) / (2 * eps)
    return c
