"""The Gauss-point material protocol the FE sees (it knows nothing of DEM).

A law is a **pure** batched map over Gauss points::

    evaluate(committed_state, h) -> Evaluation(stress, trial_state, failed, stats)
    tangent(committed_state, h)  -> C            # (n, 4, 4), C[2i+j, 2k+l] = dσ_ij/dh_kl

* ``h`` (n, 2, 2) is the *total* displacement-gradient increment of the current step,
  h = ∂Δu/∂x_n on the step-start configuration (full, non-symmetric: it carries rotation).
  Every Newton iterate re-evaluates every point from its committed (step-start) state.
* Stress is Cauchy, tension positive. C is the full non-symmetric 4 × 4 operator; nobody
  symmetrises it.
* A state is a dict of numpy arrays with leading axis n; ``state["stress"]`` (n, 2, 2) is the
  stress of that state, so the residual at h = 0 needs no evaluation. Because evaluation is
  pure, a failed step restores nothing: the committed dict is simply kept. The dicts are what
  a checkpoint stores.
* ``tangent`` is separate from ``evaluate`` because for a DEM REV it costs extra REV runs;
  the Newton policy decides when to ask for it.
* ``failed`` (n,) flags points that could not produce a stress (e.g. an unstable REV); the
  Newton step is then cut.
* ``stats`` may carry per-point ``cn`` (n,) (stored as gp_cn); non-DEM laws give none.
* Optional hooks: ``commit(trial_state)`` is called once when a step converges (a backend
  that keeps REVs resident in workers promotes its trial copies then); an attribute
  ``particle_steps`` (cumulative DEM particle-steps, tangent runs included) is read around
  each step for the cost record ``dem_steps``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

State = dict  # dict[str, np.ndarray], every array with leading axis n


@dataclass
class Evaluation:
    stress: np.ndarray                       # (n, 2, 2) Cauchy, tension positive
    state: State                             # trial state (n, ...)
    failed: np.ndarray                       # (n,) bool
    stats: dict = field(default_factory=dict)


@runtime_checkable
class GaussPointLaw(Protocol):
    name: str

    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        """Committed state at σ = −σ0·I for points with REV labels (n,)."""

    def evaluate(self, state: State, h: np.ndarray) -> Evaluation:
        ...

    def tangent(self, state: State, h: np.ndarray) -> np.ndarray:
        ...


def select(state: State, index) -> State:
    """Rows ``index`` of every array of a state (for farming out a subset of points)."""
    return {k: v[index] for k, v in state.items()}


def copy_state(state: State) -> State:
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
