"""REV preparation (paper section 3.2, Fig. 3): grid, frictionless shaking, isotropic compaction,
servo hold at the confining pressure.

1. radii drawn (uniform in radius or in area, r_max / r_min = radius_ratio, scaled so the mean
   diameter is 1), grains on a square grid of spacing d_max (Fig. 3a);
2. random velocities with zero net momentum, no friction and no damping, shaken in the fixed
   cell until every grain has travelled ``shake_diameters`` of its own diameters (Fig. 3b),
   then all velocities zeroed. The rms speed is chosen so that a head-on collision overlaps
   by about 1% of a mean diameter: fast enough to shake, far from the stability limit;
3. isotropic strain-controlled compaction, no friction (or ``friction``, a study option: see
   docs/pf_question.md), damping on, zero shear rate, at the
   rate of the preparation inertial number until the mean pressure reaches P; then
   sigma_xx = sigma_yy = -P held by the servo (shear strain still fixed) until equilibrium
   level LE and |sigma_ii + P| <= stress_tolerance * P (Fig. 3c).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from femdem_cli.dem import engine, protocols
from femdem_cli.dem.equilibrium import N_CRIT, coordination_number, criteria_dict
from femdem_cli.dem.state import DemParams, Packed, RevState


@dataclasses.dataclass
class Preparation:
    n_particles: int = 400
    radius_ratio: float = 2.5
    distribution: str = "uniform"
    shake_diameters: float = 100.0
    IN: float = 1.0e-3
    LE: int = 2
    min_iterations: int = 10_000
    max_iterations: int = 2_000_000
    check_every: int = 100
    stress_tolerance: float = 1.0e-3
    servo_gain: float = 0.2
    friction: float | None = None  # Coulomb coefficient of compaction and hold; None: 0 (paper)


def draw_radii(rng: np.random.Generator, n: int, ratio: float, distribution: str) -> np.ndarray:
    """Radii (n,) with r_max / r_min = ratio, rescaled to a mean diameter of 1."""
    u = rng.random(n)
    if distribution == "uniform":
        r = 1.0 + (ratio - 1.0) * u
    elif distribution == "uniform_area":
        r = np.sqrt(1.0 + (ratio ** 2 - 1.0) * u)
    else:
        raise ValueError(f"unknown radius distribution {distribution!r}")
    return r / (2.0 * r.mean())


def grid_state(rng: np.random.Generator, radius: np.ndarray, ratio: float) -> RevState:
    """Grains on a square grid of spacing d_max (the largest possible diameter)."""
    n = len(radius)
    ncol = int(math.ceil(math.sqrt(n)))
    nrow = int(math.ceil(n / ncol))
    dmax = 2.0 * radius.min() * ratio
    sites = rng.permutation(ncol * nrow)[:n]
    s = np.column_stack(((sites % ncol + 0.5) / ncol, (sites // ncol + 0.5) / nrow))
    return RevState.new(radius, s, np.diag([ncol * dmax, nrow * dmax]))


def inertial_rate(IN: float, dmean: float, density: float, pressure: float) -> float:
    """Strain rate of inertial number IN: I = rate * d * sqrt(rho / P)."""
    return IN / (dmean * math.sqrt(density / pressure))


def _check(status: int, phase: str) -> None:
    engine.raise_if_stopped(status)  # a signal, not a failed REV
    if status != engine.OK:
        raise RuntimeError(f"{phase}: {engine.STATUS_TEXT[status]}")


def prepare(rng: np.random.Generator, prep: Preparation, material: DemParams,
            keep_stages: bool = True) -> tuple[RevState, dict, dict]:
    """Run the whole protocol. Returns (state, info, stages).

    info holds the step counts, the equilibrium reached flag and criteria, wall time; stages
    the (position, cell) of the grid and the shaken packing for the Fig. 3 pictures.
    """
    t0 = time.perf_counter()
    radius = draw_radii(rng, prep.n_particles, prep.radius_ratio, prep.distribution)
    st = grid_state(rng, radius, prep.radius_ratio)
    stages = {"grid": (st.s.copy(), st.hc.copy())} if keep_stages else {}
    dmean = st.mean_diameter()
    m = material.density * np.pi * radius ** 2
    # shaking: rms speed giving a head-on overlap of ~1% of d for a mean pair
    v0 = 0.01 * dmean * math.sqrt(material.kn / (0.5 * m.mean()))
    v = rng.normal(size=(st.n, 2))
    v -= (m[:, None] * v).sum(0) / m.sum()
    v *= v0 / math.sqrt((v ** 2).sum(1).mean())
    st.v[:] = v
    shake_p = material.with_(friction=0.0, damping=0.0)
    pk = Packed(st, shake_p)
    travelled = np.zeros(st.n)
    target = prep.shake_diameters * 2.0 * radius
    est = int(2 * target.max() / (v0 * pk.dt)) + 1000
    status, n_shake = protocols.shake(pk.st, pk.prm, target, travelled, 20 * est)
    _check(status, "shaking")
    if np.any(travelled < target):
        raise RuntimeError("shaking: grains did not travel the required distance")
    st = pk.sync()
    if keep_stages:
        stages["shaken"] = (st.s.copy(), st.hc.copy())
    st.v[:] = 0.0
    st.w[:] = 0.0
    for k in ("acc", "jerk", "wacc", "wjerk"):  # gear3: the shaking's derivatives are stale
        if getattr(st, k) is not None:
            getattr(st, k)[:] = 0.0
    # the paper compacts frictionless (section 3.2); a friction here gives looser packings and
    # its tangential history stays in the stored state (docs/pf_question.md)
    prep_p = material.with_(friction=prep.friction or 0.0)
    pk = Packed(st, prep_p)
    rate = inertial_rate(prep.IN, dmean, material.density, material.pressure)
    # area can shrink by e^{-2 eps}; compaction from the grid needs |eps| < ~0.4
    max_c = int(1.5 / (rate * pk.dt))
    status, n_comp, reached = protocols.compress(pk.st, pk.prm, rate, material.pressure, max_c)
    _check(status, "compaction")
    if not reached:
        raise RuntimeError("compaction: mean pressure never reached P")
    hold = protocols.make_hold(
        mask=protocols.BOTH_AXES, target=-material.pressure * np.eye(2), gain=prep.servo_gain,
        ki=prep.servo_gain / 100.0, max_rate=rate, level=prep.LE,
        min_steps=prep.min_iterations, max_steps=prep.max_iterations,
        check_every=prep.check_every, stress_tol=prep.stress_tolerance)
    crit = np.zeros(N_CRIT)
    sig = np.zeros((2, 2))
    status, n_hold, eq = protocols.relax(pk.st, pk.prm, hold, crit, sig)
    _check(status, "servo hold")
    st = pk.sync()
    info = {"steps_shake": int(n_shake), "steps_compaction": int(n_comp),
            "steps_hold": int(n_hold), "equilibrium_reached": bool(eq),
            "criteria": criteria_dict(crit), "dt": pk.dt,
            "wall_time": time.perf_counter() - t0}
    return st, info, stages


def measures(st: RevState, material: DemParams) -> dict:
    """PF, CN, RS, rattlers, stress, criteria of a state (nothing moves)."""
    pk = Packed(st.copy(), material)
    crit = np.zeros(N_CRIT)
    sig = np.zeros((2, 2))
    _check(protocols.measure(pk.st, pk.prm, crit, sig), "measure")
    c = criteria_dict(crit)
    return {"pf": st.packing_fraction(), "cn": coordination_number(c["contacts"], c["grains_in_contact"]), "rs": -sig[0, 1] / material.pressure,
            "rattlers": int(c["rattlers"]), "stress": sig.copy(), "criteria": c}
