"""The DEM REV as a Gauss-point law (the protocol of ``fem/material.py``).

Each Gauss point owns a copy of its element's REV. Every evaluation reruns each REV from its
committed state: the step's h is taken into the REV's co-rotational frame (``frames``), applied
at the rate of ``dem.IN`` and relaxed to ``dem.LE`` (at least ``dem.min_iterations`` steps,
``dem/rev.py``); the stress comes back rotated into the global frame. The REVs themselves live
in the run's executor; the state the FE holds is a small mapping::

    stress (n, 2, 2)      global Cauchy stress (tension positive)
    stress_rev (n, 2, 2)  the same in each REV's frame
    rotation (n, 2, 2)    R_n, REV frame -> global
    cn (n,)               coordination number
    token ()              which evaluation a trial state came from (commit and tangent check it)

An h that is not finite, inverts the cell (det(I + h) ≤ 0), or stretches it by more than
``H_MAX`` in one load step fails that point at once, with its cause, before any DEM runs.

How C is computed (``how``): ``perturbation`` (forward differences of magnitude PM, three
extra REV runs per point from the state the operator is asked at, relaxed to LE like every
call),
``contact_stiffness`` or ``condensed`` (from the contact list, ``dem/stiffness.py``). When it is
asked for is the Newton policy's business (``fem/newton.py``). The state it is asked at is the
committed one (no trial) or the trial handed in; the executor holds only the last evaluation's
trial REVs, so an older trial is re-evaluated first (its REV runs counted like any other).
"""

from __future__ import annotations

import numpy as np

from femdem_cli.coupling import state_store
from femdem_cli.coupling.executors import Executor
from femdem_cli.coupling.frames import EYE, operator_to_global, to_global, to_rev_frame
from femdem_cli.dem import engine
from femdem_cli.dem.state import RevState
from femdem_cli.fem.material import LawCost, State, Trial, check_base
from femdem_cli.fem.tangent_methods import HOWS

# Largest stretch |U − I|_max one load step may ask of an REV. A biaxial step of the paper is
# 1e-3 of strain; a Newton iterate after a bad predictor may be ten times that. Past 5 % the
# REV would spend 0.05 / (rate dt) ≈ 1e5 or more DEM steps (at IN 1e-4) on an iterate Newton
# is going to reject: the step is cut instead.
H_MAX = 0.05
_SYM = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 1.0]], [[0.0, 0.5], [0.5, 0.0]]])


class DemLaw:
    name = "dem"

    def __init__(self, revs: dict[str, RevState], rev_stress: dict[str, np.ndarray],
                 rev_cn: dict[str, float], make_executor, how: str = "perturbation",
                 PM: float = 1.5e-5):
        """``revs``/``rev_stress``/``rev_cn`` by REV label; ``make_executor(states)`` builds
        the run's executor over the points' initial states."""
        if how not in HOWS:
            raise ValueError(f"tangent how must be one of {HOWS}, got {how!r}")
        self.revs, self.rev_stress, self.rev_cn = revs, rev_stress, rev_cn
        self.make_executor = make_executor
        self.how, self.PM = how, float(PM)
        self.executor: Executor | None = None
        self.particle_steps = 0.0
        self.forced_particle_steps = 0.0   # of those, steps only dem.min_iterations asked for
        self.rev_calls = 0
        self.not_equilibrium_calls = 0
        self.tangent_fallbacks = 0
        self.kernel_time = 0.0             # explicit calls: seconds in the DEM kernel, all workers
        self._token = 0
        self._last: Trial | None = None    # the trial whose REVs the executor holds

    # -- states ---------------------------------------------------------------------------
    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        """Each point starts from its REV as prepared (its own measured stress, so the FE's
        initial state is the REVs' equilibrium, residual shear stress RS included)."""
        unknown = sorted({str(l) for l in labels} - set(self.revs))
        if unknown:
            raise KeyError(f"no REV labelled {', '.join(unknown)}")
        states = [self.revs[str(l)].copy() for l in labels]
        if self.executor is not None:
            self.executor.close()
        self.executor = self.make_executor(states)
        self._last = None
        n = len(labels)
        sig = np.stack([np.asarray(self.rev_stress[str(l)], dtype=float) for l in labels])
        return {"stress": sig, "stress_rev": sig.copy(), "rotation": np.tile(EYE, (n, 1, 1)),
                "cn": np.array([float(self.rev_cn[str(l)]) for l in labels]),
                "token": np.array(-1)}

    def state_arrays(self, state: State) -> dict:
        out = {k: np.array(state[k]) for k in ("stress", "stress_rev", "rotation", "cn")}
        out.update({f"rev/{k}": v for k, v in state_store.pack(self.executor.states()).items()})
        return out

    def restore_state(self, arrays: dict) -> State:
        self.executor.load(state_store.unpack({k[4:]: v for k, v in arrays.items()
                                               if k.startswith("rev/")}))
        self._last = None
        out = {k: np.array(arrays[k]) for k in ("stress", "stress_rev", "rotation", "cn")}
        out["token"] = np.array(-1)
        return out

    def _is_last(self, trial: Trial) -> bool:
        last = self._last
        return last is not None and int(trial.state["token"]) == int(last.state["token"])

    def commit(self, trial: Trial) -> None:
        if not self._is_last(trial):
            raise RuntimeError("commit of a trial that is not the last evaluation's")
        self.executor.commit()
        self._last = None

    def cost(self) -> LawCost:
        return LawCost(self.particle_steps, self.rev_calls, self.not_equilibrium_calls,
                       self.forced_particle_steps, self.tangent_fallbacks)

    @property
    def grains(self) -> int:
        """Grains of the largest REV (the scale check of ``experiments/advice.py``)."""
        return max(st.n for st in self.revs.values())

    def close(self) -> None:
        if self.executor is not None:
            self.executor.close()
            self.executor = None

    # -- evaluation -----------------------------------------------------------------------
    def _guard(self, h: np.ndarray, rotation: np.ndarray):
        """(h_r, R_{n+1}, failed (n,), cause (n,)) with the points that may not run flagged."""
        n = h.shape[0]
        cause = np.full(n, "", dtype=object)
        finite = np.isfinite(h).all(axis=(1, 2))
        cause[~finite] = "non-finite strain increment h"
        hs = np.where(finite[:, None, None], h, 0.0)
        det = np.linalg.det(EYE + hs)
        for i in np.nonzero(finite & ~(det > 0))[0]:
            cause[i] = f"h inverts the cell (det(I + h) = {det[i]:.3g})"
        ok = finite & (det > 0)
        h_r, rot = to_rev_frame(np.where(ok[:, None, None], hs, 0.0), rotation)
        big = np.abs(h_r).max(axis=(1, 2))
        for i in np.nonzero(ok & (big > H_MAX))[0]:
            cause[i] = (f"stretch {big[i]:.3g} in one load step exceeds {H_MAX} "
                        "(the step is cut instead of running the REV)")
        return h_r, rot, cause != "", cause

    def _count(self, res: dict, calls: int | None = None) -> None:
        """Add a call's DEM work (grains x steps) to the running totals (``calls``: the
        points that ran, when not all did)."""
        steps = res["steps"]
        grains = self.executor.grains.reshape((-1,) + (1,) * (steps.ndim - 1))
        self.particle_steps += float(np.sum(grains * steps))
        self.forced_particle_steps += float(np.sum(grains * res["forced"]))
        self.rev_calls += int(steps.size) if calls is None else int(calls)

    def evaluate(self, state: State, h: np.ndarray) -> Trial:
        n = h.shape[0]
        h = np.array(h, copy=True)      # the trial's h must stay what was run (tangent reruns it)
        h_r, rot, failed, cause = self._guard(h, state["rotation"])
        if failed.any():
            return Trial(state, h, np.full((n, 2, 2), np.nan), state, failed, {"cause": cause})
        res = self.executor.evaluate(h_r)
        self._count(res)
        bad = res["status"] != engine.OK
        for i in np.nonzero(bad)[0]:
            cause[i] = f"REV {engine.STATUS_TEXT.get(int(res['status'][i]), 'failed')}"
        not_eq = int(np.sum(~res["reached"] & ~bad))
        self.not_equilibrium_calls += not_eq
        self._token += 1
        sig = to_global(res["stress"], rot)
        new = {"stress": sig, "stress_rev": res["stress"], "rotation": rot, "cn": res["cn"],
               "token": np.array(self._token)}
        self._last = Trial(state, h, sig, new, bad, {"cn": res["cn"], "cause": cause,
                                                    "not_equilibrium": not_eq})
        return self._last

    def advance(self, state: State, h: np.ndarray, measure: bool = False,
                refresh=False, active: np.ndarray | None = None) -> Trial:
        """The explicit scheme's call: each REV strained by h (in its co-rotational frame)
        from where it is, in place, at ``dem.IN`` and without relaxation; the Trial returned
        is already committed, its state the new committed one (``cn`` only with ``measure``,
        else the last measured). ``refresh`` bool or (n,) bool per point; ``active`` (n,)
        bool: only those points run (``coupling/lazy.py``), the others keep their state and
        take no DEM step (their h is ignored)."""
        n = h.shape[0]
        if active is not None:
            h = np.where(active[:, None, None], h, 0.0)
        h_r, rot, failed, cause = self._guard(h, state["rotation"])
        if failed.any():
            return Trial(state, h, np.full((n, 2, 2), np.nan), state, failed, {"cause": cause})
        # the committed REVs move in place: no earlier evaluation's trial may be committed now
        self._last = None
        res = self.executor.advance(h_r, refresh, measure, active)
        self._count(res, None if active is None else int(np.count_nonzero(active)))
        self.kernel_time += float(np.sum(res["kernel_s"]))
        bad = res["status"] != engine.OK
        for i in np.nonzero(bad)[0]:
            cause[i] = f"REV {engine.STATUS_TEXT.get(int(res['status'][i]), 'failed')}"
        sig_r = res["stress"]
        cn = res["cn"] if measure else state["cn"]
        if active is not None:
            keep = ~np.asarray(active, dtype=bool)
            sig_r = np.where(keep[:, None, None], state["stress_rev"], sig_r)
            rot = np.where(keep[:, None, None], state["rotation"], rot)
            cn = np.where(keep, state["cn"], cn)
        sig = to_global(sig_r, rot)
        new = {"stress": sig, "stress_rev": sig_r, "rotation": rot, "cn": cn,
               "token": np.array(-1)}
        # dem_steps (n,): each REV's DEM steps in this call (the explicit rows' per-call figures)
        steps = np.asarray(res["steps"])
        stats = {"cause": cause, "not_equilibrium": 0,
                 "dem_steps": steps if active is None else steps[np.asarray(active, bool)]}
        if measure:
            stats["cn"] = cn
        return Trial(state, h, sig, new, bad, stats)

    def stiffness_bound(self, state: State) -> np.ndarray:
        """The affine contact operator of every REV where it is (sliding contacts keep their
        k_t, no relaxation of the grains): stiffer than the REV's true response."""
        c_r = self.executor.operator("committed", False)
        return operator_to_global(c_r, state["stress_rev"], state["rotation"])

    # -- tangent ---------------------------------------------------------------------------
    def tangent(self, state: State, trial: Trial | None = None) -> np.ndarray:
        check_base(state, trial)
        if trial is not None and not self._is_last(trial):
            # the executor holds only the last evaluation's trial REVs: rebuild this one's
            trial = self.evaluate(trial.base, trial.h)
            if trial is not self._last:           # the guard refused h: no REVs to ask
                raise ValueError("tangent asked at a trial whose h no REV may run: "
                                 + next(c for c in trial.stats["cause"] if c))
        at = state if trial is None else trial.state
        which = "committed" if trial is None else "trial"
        if self.how == "perturbation":
            c_r = self._perturbed(state, trial, at, which)
        else:
            c_r = self.executor.operator(which, self.how == "condensed")
        return operator_to_global(c_r, at["stress_rev"], at["rotation"])

    def _perturbed(self, state: State, trial: Trial | None, at: State, which: str) -> np.ndarray:
        """C_r (n, 4, 4) in the REV frames by forward differences: three runs per point from
        the committed REV with the stretch of the trial's h (none at the committed state) plus
        PM times a symmetric basis stretch. The REV never sees a rotation (``frames``), so C_r
        acts on sym(h_r) alone and a fourth run would only repeat the shear one; the spin of
        the prestress is added analytically (``operator_to_global``)."""
        n = at["stress_rev"].shape[0]
        base = np.zeros((n, 2, 2)) if trial is None else to_rev_frame(trial.h, state["rotation"])[0]
        res = self.executor.perturb(base[:, None] + self.PM * _SYM[None])
        self._count(res)
        d = ((res["stress"] - at["stress_rev"][:, None]) / self.PM).reshape(n, 3, 4)
        c_r = np.stack([d[:, 0], d[:, 2], d[:, 2], d[:, 1]], axis=2)
        ok = (res["status"] == engine.OK).all(axis=1)
        if not ok.all():
            # an REV that cannot be perturbed gets its condensed operator (counted, reported)
            self.tangent_fallbacks += int(np.sum(~ok))
            c_r[~ok] = self.executor.operator(which, True)[~ok]
        return c_r
