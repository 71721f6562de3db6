"""Builders shared by the DEM engine tests: constructed states, the two-disk collision, the
all-pairs overlap of a state (computed in numpy, independently of the engine), and the smoke REV
population (made once per session by the root conftest's ``smoke_files``)."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from femdem_cli.dem import engine, protocols
from femdem_cli.dem.equilibrium import N_CRIT
from femdem_cli.dem.prepare import draw_radii, grid_state
from femdem_cli.dem.state import DemParams, Packed, RevState, time_step

KN = 1000.0  # kappa = K_n / P = 1000 at P = 1 (paper Table II)
FAILED = (engine.NOT_FINITE, engine.OVERLAP_BLOWUP, engine.KINETIC_BLOWUP, engine.ENERGY_GROWTH)

# The kernels' argument lists grow (e.g. ``want_stiff``); the tests call them through these
# two adapters, by parameter name, so they do not depend on the positional layout.
_STEP_ARGS = tuple(inspect.signature(engine.step.py_func).parameters)


def step(pk: Packed, L: np.ndarray, measure: bool = False) -> int:
    """One engine step of a packed state (no servo stiffness sums needed by the tests)."""
    kw = {"measure": measure, "want_stiff": False, "want_stress": True}
    return engine.step(pk.st, pk.prm, L, *[kw[a] for a in _STEP_ARGS[3:]])


def contact_loop(ks, **kw):
    """contact_loop of kernel state ``ks`` with the other arguments by name; ``want_stiff``
    (when the kernel has it) on, the overlap limit (when it has one) the default's."""
    from femdem_cli.dem.contact import contact_loop as kernel

    names = tuple(inspect.signature(kernel.py_func).parameters)
    kw.setdefault("want_stiff", True)
    kw.setdefault("omax", DemParams().overlap_max)
    return kernel(ks, *[kw[a] for a in names[1:]])


def params(**kw) -> DemParams:
    base = dict(kn=KN, kt=KN, friction=0.5, damping=0.95, density=1.0, pressure=1.0, f_dt=0.1)
    base.update(kw)
    return DemParams(**base)


# ---- restitution ---------------------------------------------------------------------------

def e_analytic(zeta: float) -> float:
    """Restitution of the linear spring-dashpot with the no-tension condition (the contact ends
    when the total force vanishes), Schwager & Poeschel, Granular Matter 2007, in terms of the
    damping ratio zeta = c / (2 sqrt(k m_ij)) < 1."""
    if zeta == 0.0:
        return 1.0
    q = math.sqrt(1.0 - zeta * zeta)
    if zeta > 1.0 / math.sqrt(2.0):
        return math.exp(-zeta / q * math.atan(2.0 * zeta * q / (2.0 * zeta * zeta - 1.0)))
    return math.exp(-zeta / q * (math.pi - math.atan(2.0 * zeta * q / (1.0 - 2.0 * zeta * zeta))))


def collide(p: DemParams, phase: float = 0.0, r1: float = 0.5, r2: float = 0.5,
            v0: float = 0.05, cell: float = 20.0):
    """Head-on collision of two disks along x in a large fixed cell (they meet once).

    The initial gap is (5 + phase) steps of approach, so ``phase`` in [0, 1) sets where in a
    time step the first touch falls. Returns (restitution, state after, momentum before).
    """
    radius = np.array([r1, r2])
    dt = time_step(radius, p)
    gap = 2.0 * v0 * dt * (5.0 + phase)
    x1 = 0.5 * cell - 0.5 * (r1 + r2 + gap)
    x2 = x1 + r1 + r2 + gap
    st = RevState.new(radius, np.array([[x1 / cell, 0.5], [x2 / cell, 0.5]]), np.diag([cell, cell]))
    st.v[0] = [v0, 0.0]
    st.v[1] = [-v0, 0.0]
    m = p.density * np.pi * radius ** 2
    p0 = m @ st.v
    pk = Packed(st, p)
    assert engine.force_rebuild(pk.st, pk.prm) == engine.OK
    L = np.zeros((2, 2))
    touched = False
    for _ in range(1_000_000):
        assert step(pk, L) == engine.OK
        d = (st.s[1, 0] - st.s[0, 0]) * cell
        if d < r1 + r2:
            touched = True
        elif touched:
            break
    else:  # pragma: no cover
        raise AssertionError("the disks never separated")
    e = (st.v[1, 0] - st.v[0, 0]) / (2.0 * v0)
    return e, st, p0


# ---- independent geometry ------------------------------------------------------------------

def pair_geometry(s: np.ndarray, hc: np.ndarray, r: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Branch vectors l (k, 2) from i to the nearest image of j, distances d and overlaps
    R - d (negative: a gap), with the engine's arithmetic order (so marginal pairs agree)."""
    ds = s[j] - s[i]
    ds = ds - np.rint(ds)
    lx = hc[0, 0] * ds[:, 0] + hc[0, 1] * ds[:, 1]
    ly = hc[1, 0] * ds[:, 0] + hc[1, 1] * ds[:, 1]
    d = np.sqrt(lx * lx + ly * ly)
    return np.column_stack((lx, ly)), d, (r[i] + r[j]) - d


def all_pairs(n: int):
    return np.triu_indices(n, 1)


def overlaps(st: RevState) -> np.ndarray:
    """Overlap (> 0) or gap (< 0) of every pair i < j of a state."""
    i, j = all_pairs(st.n)
    return pair_geometry(st.s, st.hc, st.radius, i, j)[2]


def elastic_energy(st: RevState, kn: float) -> float:
    ov = overlaps(st)
    ov = ov[ov > 0.0]
    return 0.5 * kn * float(np.sum(ov * ov))


# ---- constructed states --------------------------------------------------------------------

def lattice(nx: int, ny: int, ax: float, ay: float, r: float = 0.5) -> RevState:
    """nx by ny equal disks on a rectangular lattice of spacings ax, ay (overlaps 2r - ax,
    2r - ay) filling a periodic cell nx*ax by ny*ay."""
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    s = np.column_stack(((ix.ravel() + 0.5) / nx, (iy.ravel() + 0.5) / ny))
    return RevState.new(np.full(nx * ny, r), s, np.diag([nx * ax, ny * ay]))


def gas(n: int = 40, seed: int = 1, overlap: float = 0.02) -> RevState:
    """Grains on the preparation grid with random velocities (zero net momentum) fast enough
    that a head-on collision of mean grains overlaps by ``overlap`` of a mean diameter."""
    rng = np.random.default_rng(seed)
    r = draw_radii(rng, n, 2.5, "uniform")
    st = grid_state(rng, r, 2.5)
    m = np.pi * r ** 2
    v = rng.normal(size=(n, 2))
    v -= (m[:, None] * v).sum(0) / m.sum()
    v0 = overlap * st.mean_diameter() * math.sqrt(KN / (0.5 * m.mean()))
    st.v[:] = v * v0 / math.sqrt((v ** 2).sum(1).mean())
    return st


def measure(st: RevState, p: DemParams):
    """Forces (n, 2), torques (n,), stress (2, 2), criteria and the pair arrays of one force
    evaluation of a copy of ``st`` (nothing moves; protocols.measure restores the history)."""
    pk = Packed(st.copy(), p)
    crit = np.zeros(N_CRIT)
    sig = np.zeros((2, 2))
    assert protocols.measure(pk.st, pk.prm, crit, sig) == engine.OK
    new = pk.sync()
    return pk.ks.F.copy(), pk.ks.T.copy(), sig, crit, new


# ---- the smoke population ------------------------------------------------------------------

@pytest.fixture(scope="session")
def smoke_revs_path(smoke_files):
    """revs.h5 of configs/smoke/revs.yaml (6 REVs of 40 disks), shared with the whole suite."""
    return smoke_files[0]


@pytest.fixture(scope="session")
def smoke_revs(smoke_revs_path):
    """[(name, state, material, attrs)] of the smoke population (material: friction 0.5)."""
    from femdem_cli.io.revs_file import load_revs

    return load_revs(smoke_revs_path)


@pytest.fixture
def dense(smoke_revs):
    """A fresh copy of the first smoke REV and its material."""
    _, st, mat, _ = smoke_revs[0]
    return st.copy(), mat
