"""Lazy REVs (``fem.explicit.lazy``): a Gauss point that has been strained little since its
last DEM call, and is below its highest stress ratio, takes its stress from its REV's own
incremental operator instead of the DEM — "model no more than the scene needs".

Past the peak most Gauss points lie off the band and unload: their strain goes back and forth
by a fraction of the platen's increment while their REVs respond elastically. Each DEM call
costs at least one step, so the explicit scheme's calls follow that jitter (the path of an
off-band point was measured 3.1–3.5 times its net strain). A lazy point instead accumulates
its increments, ``a ← h + a + h a`` (the composition (I + h)(I + a) − I, exact), and its
REV stays where its last DEM call left it, so the REV is only ever strained through its net
deformation.

Predictor (decision): the REV's condensed contact operator C_r at its last DEM state
(``dem/stiffness.py``: the grains relaxed to incremental equilibrium, sliding contacts without
tangential stiffness) — the REV's elastic unloading operator, the response a point inside its
yield surface follows. In the REV's co-rotational frame (``frames``)::

    (h_r, R) = to_rev_frame(a, R_last),   σ_r = σ_r,last + C_r : h_r,   σ = R σ_r Rᵀ

C_r is computed when a point turns lazy (its REV has not moved since its last call) and then
kept while the point's REV has been strained by the DEM through less than
``operator_strain`` since (the sum of its calls' largest principal |ε|): a condensation costs
as much as thousands of DEM steps (measured 31 ms for a 400-disk REV, 5 000 of its steps;
the affine operator 0.5 ms, but it ignores the grains' relaxation), so it is computed a few
times per point over a run, not at every episode (``lazy_operators`` per row counts them).

``predictor: secant`` (an option, measured worse: docs/explicit.md): the same operator, corrected
after each DEM call of a point by the rank-one (Broyden) update that makes it return the stress
change its REV just gave for the call's increment (``broyden``; along the loading direction the
REV's plastic secant, across it still elastic), and every point stays lazy below ``threshold``,
loading ones too — the DEM calls sub-cycled over several macro steps. Its operators are never
recomputed (the updates keep them current); ``ratio_margin`` and ``operator_strain`` are unused.

A point runs the DEM (and is strained through its whole accumulated increment in one call, at
the rate of ``dem.IN`` as every call) when

* its accumulated strain (the largest principal |ε| of sym(a)) reaches ``threshold``, or
* (elastic predictor) its stress ratio q/p is within ``ratio_margin`` of the highest it
  reached at a DEM call (a loading point is plastic: the elastic predictor would be wrong;
  every point before the peak is one, so the run is unchanged there), or
* it is drawn for a check.

Error control: at the start of every ``check_every``-th row a random share ``check_share`` of
the lazy points (seeded by the row: resume draws the same) runs the DEM although it could have
stayed lazy, and its predictor's error ‖σ_DEM − σ_pred‖/p is recorded (row columns
``lazy_error_max``/``lazy_error_mean``); when the largest exceeds ``tolerance`` the threshold
halves (kept in the state, so a resumed run continues with it).

State (a mapping, never changed in place): ``stress`` (n, 2, 2) the current stress (DEM or
predicted), ``cn`` (n,), ``dem`` the wrapped :class:`DemLaw`'s state at each point's last DEM
call, ``pending`` (n, 2, 2) the accumulated increment a, ``c_r`` (n, 4, 4) and ``c_ok`` (n,)
the predictor operators, ``op_strain`` (n,) the DEM strain since each was computed,
``eta_max`` (n,), ``rebuild`` (n,) the neighbour-list rebuilds a lazy
point owes (a sync point it skipped: taken at its next call, so that a resumed run rebuilds
where the uninterrupted one did), ``threshold`` () and ``rows`` () the sync points so far.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femdem_cli.coupling.frames import to_global, to_rev_frame
from femdem_cli.coupling.rev_law import DemLaw
from femdem_cli.fem.material import State, Trial


@dataclass(frozen=True)
class LazyOptions:
    threshold: float = 1.0e-4
    ratio_margin: float = 0.05
    check_every: int = 10
    check_share: float = 0.1
    tolerance: float = 0.02
    operator_strain: float = 1.0e-3
    seed: int = 0
    predictor: str = "elastic"


def compose(h: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(I + h)(I + a) − I for (n, 2, 2) arrays, without forming I (exact for a = 0)."""
    return h + a + h @ a


def major_strain(a: np.ndarray) -> np.ndarray:
    """(n,): the largest principal |ε| of sym(a) (n, 2, 2)."""
    mean = 0.5 * (a[:, 0, 0] + a[:, 1, 1])
    c = 0.5 * (a[:, 0, 1] + a[:, 1, 0])
    rad = np.sqrt(0.25 * (a[:, 0, 0] - a[:, 1, 1]) ** 2 + c * c)
    return np.abs(mean) + rad


def stress_ratio(sig: np.ndarray) -> np.ndarray:
    """(n,): q/p of stresses (n, 2, 2), tension positive (p = −tr σ / 2; 0 where p ≤ 0)."""
    p = -0.5 * (sig[:, 0, 0] + sig[:, 1, 1])
    c = 0.5 * (sig[:, 0, 1] + sig[:, 1, 0])
    q = np.sqrt(0.25 * (sig[:, 0, 0] - sig[:, 1, 1]) ** 2 + c * c)
    return np.where(p > 0, q / np.where(p > 0, p, 1.0), 0.0)


def predict(dem: State, c_r: np.ndarray, a: np.ndarray) -> np.ndarray:
    """σ (m, 2, 2) predicted at accumulated increments a (m, 2, 2) from the DEM states ``dem``
    (their ``stress_rev``, ``rotation``, m points) and operators c_r (m, 4, 4)."""
    h_r, rot = to_rev_frame(a, dem["rotation"])
    sig_r = dem["stress_rev"] + (c_r @ h_r.reshape(-1, 4, 1)).reshape(-1, 2, 2)
    return to_global(sig_r, rot)


def broyden(c_r: np.ndarray, h_r: np.ndarray, dsig_r: np.ndarray) -> np.ndarray:
    """c_r (m, 4, 4) corrected by the rank-one (Broyden) update that makes it return the
    stress increments dsig_r (m, 2, 2) for the stretches h_r (m, 2, 2), unchanged across
    them: C + (Δσ − C h) ⊗ h / (h : h), all in the REV frame."""
    h = h_r.reshape(-1, 4)
    miss = dsig_r.reshape(-1, 4) - (c_r @ h[:, :, None])[:, :, 0]
    return c_r + miss[:, :, None] * h[:, None, :] / np.sum(h * h, axis=1)[:, None, None]


def _pick(state: State, idx: np.ndarray) -> dict:
    return {k: np.asarray(state[k])[idx] for k in ("stress_rev", "rotation")}


class LazyLaw:
    """A :class:`DemLaw` whose explicit calls leave lazy points out (module docstring). The
    implicit scheme's members are not offered: the config refuses lazy there."""

    name = "dem_lazy"

    def __init__(self, inner: DemLaw, options: LazyOptions):
        self.inner, self.opt = inner, options
        self._row = self._new_row()

    def __getattr__(self, name):
        # the wrapped law's counters and executor (particle_steps, kernel_time, ...)
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # -- states ---------------------------------------------------------------------------
    def initial_state(self, labels: np.ndarray, sigma0: float) -> State:
        dem = self.inner.initial_state(labels, sigma0)
        n = len(labels)
        return {"stress": dem["stress"], "cn": dem["cn"], "dem": dem,
                "pending": np.zeros((n, 2, 2)), "c_r": np.zeros((n, 4, 4)),
                "c_ok": np.zeros(n, bool), "op_strain": np.zeros(n),
                "eta_max": stress_ratio(dem["stress"]),
                "rebuild": np.zeros(n, bool), "threshold": np.array(self.opt.threshold),
                "rows": np.array(0, np.int64)}

    _OWN = ("stress", "cn", "pending", "c_r", "c_ok", "op_strain", "eta_max", "rebuild", "threshold", "rows")

    def state_arrays(self, state: State) -> dict:
        out = {k: np.array(state[k]) for k in self._OWN}
        out.update({f"dem/{k}": v for k, v in self.inner.state_arrays(state["dem"]).items()})
        return out

    def restore_state(self, arrays: dict) -> State:
        out = {k: np.array(arrays[k]) for k in self._OWN}
        out["dem"] = self.inner.restore_state({k[4:]: v for k, v in arrays.items()
                                               if k.startswith("dem/")})
        return out

    def stiffness_bound(self, state: State) -> np.ndarray:
        return self.inner.stiffness_bound(state["dem"])

    def cost(self):
        return self.inner.cost()

    def close(self) -> None:
        self.inner.close()

    # -- the explicit call ---------------------------------------------------------------------
    def advance(self, state: State, h: np.ndarray, measure: bool = False,
                refresh: bool = False) -> Trial:
        n = h.shape[0]
        o = self.opt
        a = compose(h, state["pending"])
        rows = int(state["rows"]) + (1 if refresh else 0)
        thr = float(state["threshold"])
        secant = o.predictor == "secant"
        lazy = major_strain(a) < thr
        if not secant:
            lazy &= stress_ratio(state["stress"]) < (1.0 - o.ratio_margin) * state["eta_max"]
        c_r, c_ok, op_strain = state["c_r"], state["c_ok"], state["op_strain"]
        need = lazy & ~c_ok
        if need.any():
            # the REV of a point turning lazy is where its last DEM call left it
            c_r = np.where(need[:, None, None],
                           self.inner.executor.operator("committed", True, need), c_r)
            c_ok = c_ok | need
            op_strain = np.where(need, 0.0, op_strain)
            self._row["operators"] += int(np.count_nonzero(need))
        check = np.zeros(n, bool)
        if refresh and rows % o.check_every == 0 and lazy.any():
            draw = np.random.default_rng([o.seed, rows]).random(n)
            check = lazy & (draw < o.check_share)
        active = ~lazy | check
        owed = state["rebuild"] | bool(refresh)
        tr = self.inner.advance(state["dem"], a, measure, owed & active, active)
        if tr.failed.any():
            return Trial(state, h, tr.stress, state, tr.failed, tr.stats)
        dem = tr.state
        stay = lazy & ~check
        stress = np.array(dem["stress"])
        if stay.any() or check.any():
            both = np.nonzero(lazy)[0]
            pred = predict(_pick(state["dem"], both), c_r[both], a[both])
            full = np.zeros((n, 2, 2))
            full[both] = pred
            stress[stay] = full[stay]
            if check.any() and self._record_check(dem["stress"][check],
                                                  full[check]) > o.tolerance:
                thr *= 0.5
        eta = stress_ratio(dem["stress"])
        op_strain = np.where(active, op_strain + major_strain(a), op_strain)
        if secant:
            c_r = self._learn(state["dem"], dem, a, active & c_ok & (major_strain(a) >= 0.5 * thr),
                              c_r)
        else:
            c_ok = c_ok & ~(op_strain > o.operator_strain)
        new = {"stress": stress, "cn": np.where(active, dem["cn"], state["cn"]), "dem": dem,
               "pending": np.where(active[:, None, None], 0.0, a), "c_r": c_r,
               "c_ok": c_ok, "op_strain": op_strain,
               "eta_max": np.where(active, np.maximum(state["eta_max"], eta), state["eta_max"]),
               "rebuild": owed & ~active, "threshold": np.array(thr),
               "rows": np.array(rows, np.int64)}
        self._tally(active, tr.stats["dem_steps"])
        stats = dict(tr.stats)
        if measure:
            stats["cn"] = new["cn"]
        return Trial(state, h, stress, new, tr.failed, stats)

    @staticmethod
    def _learn(before: State, after: State, a: np.ndarray, upd: np.ndarray,
               c_r: np.ndarray) -> np.ndarray:
        """The secant predictor's operators after a DEM call: those of the points ``upd``
        (n,) corrected (``broyden``) to the response their REVs just gave to the increment a."""
        if not upd.any():
            return c_r
        i = np.nonzero(upd)[0]
        h_r, _ = to_rev_frame(a[i], np.asarray(before["rotation"])[i])
        dsig = np.asarray(after["stress_rev"])[i] - np.asarray(before["stress_rev"])[i]
        out = np.array(c_r)
        out[i] = broyden(c_r[i], h_r, dsig)
        return out

    # -- per-row figures -------------------------------------------------------------------
    @staticmethod
    def _new_row() -> dict:
        return {"points": 0, "lazy": 0, "operators": 0, "errors": [], "work": None}

    def _record_check(self, sig_dem: np.ndarray, sig_pred: np.ndarray) -> float:
        """Record the checked points' ‖σ_DEM − σ_pred‖/p; returns the largest."""
        p = -0.5 * (sig_dem[:, 0, 0] + sig_dem[:, 1, 1])
        err = np.linalg.norm((sig_dem - sig_pred).reshape(-1, 4), axis=1) / np.abs(p)
        self._row["errors"].extend(err.tolist())
        return float(err.max())

    def _tally(self, active: np.ndarray, steps: np.ndarray) -> None:
        r = self._row
        r["points"] += active.size
        r["lazy"] += int(np.count_nonzero(~active))
        full = np.zeros(active.size)
        full[active] = steps
        work = full * self.inner.executor.grains
        per_shard = np.array([work[idx].sum() for idx in self.inner.executor.parts])
        r["work"] = per_shard if r["work"] is None else r["work"] + per_shard

    def row_scalars(self) -> dict:
        """The row's lazy figures, and a fresh tally: ``lazy_share`` (of the point calls, the
        lazy ones), ``lazy_error_max``/``lazy_error_mean`` (the checks' ‖Δσ‖/p; NaN without
        a check), ``lazy_checks``, ``lazy_operators`` (predictor operators computed),
        ``shard_imbalance`` (the busiest shard's DEM work over the mean, less 1)."""
        r, self._row = self._row, self._new_row()
        err = np.array(r["errors"])
        w = r["work"]
        return {"lazy_share": r["lazy"] / r["points"] if r["points"] else np.nan,
                "lazy_error_max": float(err.max()) if err.size else np.nan,
                "lazy_error_mean": float(err.mean()) if err.size else np.nan,
                "lazy_checks": int(err.size), "lazy_operators": int(r["operators"]),
                "shard_imbalance": (float(w.max() / w.mean() - 1.0)
                                    if w is not None and w.mean() > 0 else np.nan)}
