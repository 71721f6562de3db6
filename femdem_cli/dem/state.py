"""The REV state (structure of arrays) and the DEM parameters, and their packing for numba.

A :class:`RevState` is everything a Gauss point needs to continue its REV: radii, reduced
positions, fluctuating velocities, spins, the Gear derivatives, the cell and the neighbour pairs
with their tangential-force history. Masses, damping coefficients and the scratch arrays are
derived, so a state stores only what cannot be recomputed (about 40 kB for 400 disks).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from femdem_cli import interrupts
from femdem_cli.dem.integrators import INTEGRATORS
from femdem_cli.dem.kernel_state import kernel_state
from femdem_cli.dem.scalars import DemScalars, dem_scalars

PAIR_CAPACITY_PER_GRAIN = 8  # Verlet pairs per grain: dense packings need about 3
# unsigned pair indices: the compiled contact loop then skips negative-index wraparound (-5%)
PAIR_INDEX = np.uint32


@dataclasses.dataclass
class DemParams:
    """Contact law and numerics. Stiffnesses are absolute (k_n = kappa * P)."""

    kn: float = 1000.0
    kt: float = 1000.0
    friction: float = 0.5
    damping: float = 0.95
    density: float = 1.0
    pressure: float = 1.0
    f_dt: float = 0.1
    integrator: str = "verlet"
    skin_factor: float = 0.1        # Verlet skin as a fraction of the mean diameter
    overlap_max: float = 0.25       # overlap / centre distance counted as a blow-up
    estar_max: float = 1.0          # E* counted as a kinetic blow-up

    @classmethod
    def from_material(cls, kappa: float, kt_over_kn: float, friction: float, damping: float,
                      density: float, pressure: float, f_dt: float, integrator: str) -> "DemParams":
        kn = kappa * pressure
        return cls(kn=kn, kt=kt_over_kn * kn, friction=friction, damping=damping,
                   density=density, pressure=pressure, f_dt=f_dt, integrator=integrator)

    def with_(self, **kw) -> "DemParams":
        return dataclasses.replace(self, **kw)


@dataclasses.dataclass
class RevState:
    """One periodic assembly. Shapes: n grains, cap pair slots."""

    radius: np.ndarray      # (n,)
    s: np.ndarray           # (n, 2) reduced coordinates in [0, 1)
    v: np.ndarray           # (n, 2) fluctuating velocities
    w: np.ndarray           # (n,) spins
    hc: np.ndarray          # (2, 2) cell, columns are cell vectors
    pi: np.ndarray          # (cap,) uint32 first grain of pair
    pj: np.ndarray          # (cap,) uint32 second grain of pair (pi < pj)
    ft: np.ndarray          # (cap,) tangential force history
    npair: int = 0
    acc: np.ndarray | None = None    # (n, 2) Gear: acceleration
    jerk: np.ndarray | None = None   # (n, 2) Gear: third derivative
    wacc: np.ndarray | None = None   # (n,)
    wjerk: np.ndarray | None = None  # (n,)

    @classmethod
    def new(cls, radius: np.ndarray, s: np.ndarray, hc: np.ndarray) -> "RevState":
        n = len(radius)
        cap = PAIR_CAPACITY_PER_GRAIN * n
        # always copies: a state owns its arrays (kernels mutate them in place)
        return cls(radius=np.array(radius, dtype=np.float64, order="C"),
                   s=np.array(s, dtype=np.float64, order="C"),
                   v=np.zeros((n, 2)), w=np.zeros(n), hc=np.array(hc, dtype=np.float64),
                   pi=np.zeros(cap, PAIR_INDEX), pj=np.zeros(cap, PAIR_INDEX), ft=np.zeros(cap))

    @property
    def n(self) -> int:
        return len(self.radius)

    def copy(self) -> "RevState":
        return RevState(**{f.name: (getattr(self, f.name).copy()
                                    if isinstance(getattr(self, f.name), np.ndarray)
                                    else getattr(self, f.name))
                           for f in dataclasses.fields(self)})

    def mean_diameter(self) -> float:
        return float(2.0 * self.radius.mean())

    def area(self) -> float:
        return float(abs(np.linalg.det(self.hc)))

    def x(self) -> np.ndarray:
        """Cartesian positions (n, 2)."""
        return self.s @ self.hc.T

    def packing_fraction(self) -> float:
        return float(np.pi * np.sum(self.radius ** 2) / self.area())

    def to_arrays(self) -> dict:
        """Only the live part of the pair list; Gear derivatives when present."""
        d = {"radius": self.radius, "position": self.s, "velocity": self.v, "spin": self.w,
             "cell": self.hc, "pair_i": self.pi[:self.npair], "pair_j": self.pj[:self.npair],
             "pair_ft": self.ft[:self.npair]}
        for k in ("acc", "jerk", "wacc", "wjerk"):
            if getattr(self, k) is not None:
                d[k] = getattr(self, k)
        return d

    @classmethod
    def from_arrays(cls, d: dict) -> "RevState":
        st = cls.new(np.asarray(d["radius"]), np.asarray(d["position"]), np.asarray(d["cell"]))
        st.v[:] = d["velocity"]
        st.w[:] = d["spin"]
        npair = len(d["pair_i"])
        if npair > len(st.pi):
            grow = npair + PAIR_CAPACITY_PER_GRAIN * st.n
            st.pi, st.pj, st.ft = np.zeros(grow, PAIR_INDEX), np.zeros(grow, PAIR_INDEX), np.zeros(grow)
        st.pi[:npair] = d["pair_i"]
        st.pj[:npair] = d["pair_j"]
        st.ft[:npair] = d["pair_ft"]
        st.npair = npair
        for k in ("acc", "jerk", "wacc", "wjerk"):
            if k in d:
                setattr(st, k, np.array(d[k], dtype=np.float64))
        return st


def time_step(radius: np.ndarray, p: DemParams) -> float:
    """dt = f_dt * min_i sqrt(m_i / k_n)."""
    m_min = p.density * math.pi * float(np.min(radius)) ** 2
    return p.f_dt * math.sqrt(m_min / p.kn)


def dem_params(st: RevState, p: DemParams) -> DemScalars:
    """The kernels' scalar parameters of state st under p (``scalars.DemScalars``)."""
    dmean = st.mean_diameter()
    skin = p.skin_factor * dmean
    return dem_scalars(kn=p.kn, kt=p.kt, mu=p.friction, alpha=p.damping,
                       dt=time_step(st.radius, p), skin=skin,
                       reach=2.0 * float(st.radius.max()) + skin, pressure=p.pressure,
                       dmean=dmean, overlap_max=p.overlap_max, estar_max=p.estar_max,
                       integrator=INTEGRATORS[p.integrator])


class Packed:
    """The numba view of a RevState: its kernel state (``kernel_state.KernelState``, views of
    the state's arrays plus derived and scratch arrays) and its scalar parameters ``.prm``
    (``scalars.DemScalars``).

    Build it, run kernels on ``.st`` (also ``.ks``), then call :meth:`sync` to copy the pair
    count back.
    """

    def __init__(self, state: RevState, p: DemParams):
        if p.integrator == "gear3":
            for k, shape in (("acc", (state.n, 2)), ("jerk", (state.n, 2)),
                             ("wacc", (state.n,)), ("wjerk", (state.n,))):
                if getattr(state, k) is None:
                    setattr(state, k, np.zeros(shape))
        self.state = state
        self.prm = dem_params(state, p)
        self.npair = np.array([state.npair], dtype=np.int64)
        # leapfrog: one empty array per Gear field (each field its own memory, see kernel_state)
        gear = [getattr(state, k) if getattr(state, k) is not None else np.zeros(shape)
                for k, shape in (("acc", (0, 2)), ("jerk", (0, 2)), ("wacc", 0), ("wjerk", 0))]
        # signals held: numba boxes the returned arrays and named tuple by unpickling their
        # types in Python code, whose errors it does not check, so a Ctrl-C landing there
        # segfaulted the process (seen in 2 of 5 Ctrl-C tests; tests/dem/test_packed_sigint.py)
        with interrupts.deferred():
            self.st = kernel_state(state.s, state.v, state.w, *gear, state.radius, state.hc,
                                   state.pi, state.pj, state.ft, self.npair, p.density,
                                   interrupts.STOP)

    @property
    def ks(self):
        return self.st

    @property
    def dt(self) -> float:
        return self.prm.dt

    def sync(self) -> RevState:
        self.state.npair = int(self.npair[0])
        return self.state
