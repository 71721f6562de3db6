"""The REVs of a set of Gauss points and the operations that run on them.

A shard holds, per point, the committed REV state (last converged step) and the trial state of
the last :meth:`RevShard.evaluate`. The explicit scheme instead advances the committed REVs in
place (:meth:`RevShard.advance`, a ``dem/resident.py`` batch built on the first call and kept:
there is no trial then). It is what a worker keeps resident: the driver sends
strain increments (already in each REV's frame) and receives stresses. Every operation is a
deterministic function of the committed states and its arguments, so where a shard runs
(in-process, a worker process, a dask actor) and how the points are split into shards does
not change a bit of the answer.
"""

from __future__ import annotations

import numba
import numpy as np

from femdem_cli.dem import engine
from femdem_cli.dem.resident import ResidentBatch
from femdem_cli.dem.rev import PointParams, rev_point_batch
from femdem_cli.dem.state import DemParams, RevState
from femdem_cli.dem.stiffness import contact_operator

MAX_GROWTH = 6  # pair-capacity doublings tried before an overflow counts as a failure


def _grown(st: RevState) -> RevState:
    """A copy with twice the pair capacity (the live pairs and their history kept)."""
    g = st.copy()
    cap = 2 * len(st.pi)
    for k in ("pi", "pj", "ft"):
        old = getattr(st, k)
        new = np.zeros(cap, old.dtype)
        new[:st.npair] = old[:st.npair]
        setattr(g, k, new)
    return g


class RevShard:
    """Committed and trial REVs of m Gauss points."""

    def __init__(self, states: list[RevState], material: DemParams, point: PointParams,
                 threads: int = 0):
        """``threads``: numba threads for the batch (0 or 1: one; the count is capped by
        NUMBA_NUM_THREADS)."""
        self.committed = [st.copy() for st in states]
        self.trial: list[RevState] | None = None
        self.material = material
        self.point = point
        self.threads = threads
        self.grains = np.array([st.n for st in states], np.int64)
        self.growths = 0
        self.resident: ResidentBatch | None = None

    def _run(self, states: list[RevState], hs: np.ndarray):
        """rev_point_batch, with overflowing REVs grown and rerun alone."""
        n = numba.config.NUMBA_NUM_THREADS
        numba.set_num_threads(1 if not self.threads else min(n, int(self.threads)))
        sig, new, stats = rev_point_batch(states, hs, self.material, self.point)
        status = np.array([s.status for s in stats], np.int64)
        steps = np.array([s.steps for s in stats], np.int64)
        reached = np.array([s.equilibrium_reached for s in stats])
        cn = np.array([_cn(s.criteria) for s in stats])
        forced = np.array([self._forced(s) for s in stats], np.int64)
        for b in np.nonzero(status == engine.PAIR_OVERFLOW)[0]:
            st = states[b]
            for _ in range(MAX_GROWTH):
                st = _grown(st)
                self.growths += 1
                # the same batched kernel as every other call, so the bits do not depend
                # on whether an REV overflowed
                s1, (n1,), (p1,) = rev_point_batch([st], hs[b:b + 1], self.material, self.point)
                s1 = s1[0]
                steps[b] += p1.steps
                if p1.status != engine.PAIR_OVERFLOW:
                    break
            sig[b], new[b] = s1, n1
            status[b], reached[b], cn[b] = p1.status, p1.equilibrium_reached, _cn(p1.criteria)
            forced[b] = self._forced(p1)
        return sig, new, status, steps, reached, cn, forced

    def _forced(self, s) -> int:
        """Relaxation steps that only ``min_iterations`` asked for: those past the first
        possible check of a call that was in equilibrium at its first check (0 when the call
        needed more than the minimum)."""
        min_relax = max(1, self.point.min_iterations - s.steps_strain)
        if not s.equilibrium_reached or s.steps_relax > min_relax:
            return 0
        return max(0, min_relax - self.point.check_every)

    def evaluate(self, hs: np.ndarray) -> dict:
        """Run every REV from its committed state with its h (m, 2, 2); keep the trials."""
        sig, new, status, steps, reached, cn, forced = self._run(self.committed, hs)
        self.trial = new
        return {"stress": sig, "status": status, "steps": steps, "reached": reached, "cn": cn,
                "forced": forced}

    def commit(self) -> None:
        if self.trial is None:
            raise RuntimeError("commit without a trial state")
        self.committed, self.trial = self.trial, None

    def advance(self, hs: np.ndarray, rebuild, measure: bool,
                active: np.ndarray | None = None) -> dict:
        """Strain every committed REV by its h (m, 2, 2) in place, no relaxation (the explicit
        scheme): stress (m, 2, 2) in the REV frames, status, steps, reached, cn, forced (m,).
        ``rebuild`` bool or (m,) bool; ``active`` (m,) bool: only those REVs run (None: all)."""
        if self.resident is None:
            self.resident = ResidentBatch(self.committed, self.material, self.point.IN,
                                          self.point.stress_window, self.point.rate_free_stress)
            rebuild = True
        n = numba.config.NUMBA_NUM_THREADS
        numba.set_num_threads(1 if not self.threads else min(n, int(self.threads)))
        out = self.resident.advance(hs, rebuild, measure, active)
        m = len(self.committed)
        out["reached"] = np.ones(m, np.bool_)
        out["forced"] = np.zeros(m, np.int64)
        return out

    def _sync(self) -> None:
        """Bring the resident batch's pair counts back into the committed states."""
        if self.resident is not None:
            self.resident.sync_pair_counts()

    def perturb(self, hs: np.ndarray) -> dict:
        """Stresses of k runs per REV from the committed states, hs (m, k, 2, 2); nothing kept."""
        m, k = hs.shape[:2]
        states = [self.committed[b] for b in range(m) for _ in range(k)]
        sig, _, status, steps, _, _, forced = self._run(states, hs.reshape(m * k, 2, 2))
        return {"stress": sig.reshape(m, k, 2, 2), "status": status.reshape(m, k),
                "steps": steps.reshape(m, k), "forced": forced.reshape(m, k)}

    def operator(self, which: str, condensed: bool, subset: np.ndarray | None = None
                 ) -> np.ndarray:
        """Contact-list operators (m, 4, 4) of the committed or the trial REVs; with
        ``subset`` (m,) bool only those (the others zero)."""
        self._sync()
        states = self.committed if which == "committed" or self.trial is None else self.trial
        if subset is None:
            return np.stack([contact_operator(st, self.material, condensed) for st in states])
        out = np.zeros((len(states), 4, 4))
        for b in np.nonzero(subset)[0]:
            out[b] = contact_operator(states[b], self.material, condensed)
        return out

    def states(self) -> list[RevState]:
        self._sync()
        return [st.copy() for st in self.committed]

    def load(self, states: list[RevState]) -> None:
        self.committed = [st.copy() for st in states]
        self.trial = None
        self.resident = None


def _cn(crit: dict) -> float:
    """CN = 2 N_c / n_c over grains with a contact (SPEC §4)."""
    nc = crit.get("grains_in_contact", 0.0)
    return 2.0 * crit.get("contacts", 0.0) / nc if nc > 0 else 0.0
