"""The explicit scheme past the peak, measured (``femdem bench``: ``explicit_localised_*``).

A real localised run, not a pre-peak projection: a 4 × 8 specimen (128 Gauss points) of the
bench's small dense REV with one element of a loose REV of the same grains and contact law
(compacted with friction 0.3: the weaker one), one above the bottom-left quarter, the shipped
explicit numerics, to ``STRAIN`` (3 %, past the peak at about 1 %); and the same run with lazy
REVs (``coupling/lazy.py``, ``LAZY``).

* ``explicit_localised_floor_ratio``: the run's particle-steps over the floor, Σ over its
  Gauss points of the loading steps of a pure DEM test of their REV to the same strain
  (ε / (rate dt) each: the test's own rule, the major compressive rate at dem.IN, without the
  settling a test starts with) × its grains;
* ``net_floor_ratio`` (per run): its particle-steps over the *net* floor, Σ over the Gauss
  points of the DEM steps that strain each REV straight to where the run left it (the
  explicit call's rule on its net strain): what the path costs over the destination; the net
  floor over the floor is what the band's concentration of strain costs by itself;
* ``explicit_localised_lazy_floor_ratio``: the same for the lazy run, and its curve against the
  full run's (``explicit_localised_lazy_rms``: RMS of q/p over the rows, over the full run's
  peak);
* per run: the peak, the weak element's rank by deviatoric strain at the end (1: the most
  strained of 32), the reversing share and DEM steps per call past the peak, wall time.
"""

from __future__ import annotations

import os
import time

import numpy as np

from femdem_cli.coupling.executors import make_executor
from femdem_cli.coupling.lazy import LazyLaw, LazyOptions
from femdem_cli.coupling.rev_law import DemLaw
from femdem_cli.dem.prepare import Preparation, inertial_rate, measures, prepare
from femdem_cli.dem.rev import PointParams
from femdem_cli.dem.state import DemParams, RevState, time_step
from femdem_cli.fem.explicit import ExplicitOptions, ExplicitSimulation
from femdem_cli.fem.mesh import element_of_gauss_point, rectangle_mesh
from femdem_cli.progress import SILENT, Reporter

NX, NY, STRAIN, IN = 4, 8, 0.03, 1.0e-4
WEAK_ELEMENT = (1, 2)           # (ix, iy), iy from the bottom
LAZY = LazyOptions()
LOOSE_FRICTION = 0.3            # compaction friction of the weak REV (dense: 0)


def localised_revs(n: int, seed: int = 2016) -> tuple[dict[str, RevState], DemParams]:
    """{"dense", "loose"} REVs of n disks (same radii draw, same contact law)."""
    mat = DemParams()
    out = {}
    for name, friction in (("dense", None), ("loose", LOOSE_FRICTION)):
        st, _, _ = prepare(np.random.default_rng(seed), Preparation(n_particles=n,
                           friction=friction), mat, keep_stages=False)
        out[name] = st
    return out, mat


def element_labels(nx: int, ny: int, weak: tuple[int, int]) -> np.ndarray:
    labels = np.full(nx * ny, "dense", dtype=object)
    labels[weak[1] * nx + weak[0]] = "loose"
    return labels


def floor_particle_steps(revs: dict[str, RevState], mat: DemParams, labels: np.ndarray,
                         strain: float, IN: float) -> float:
    """Σ over Gauss points (4 per element of ``labels``) of grains × ε / (rate dt)."""
    total = 0.0
    for name, st in revs.items():
        rate = inertial_rate(IN, st.mean_diameter(), mat.density, mat.pressure)
        total += 4 * np.count_nonzero(labels == name) * st.n * strain / (rate * time_step(
            st.radius, mat))
    return float(total)


def displacement_gradients(mesh, u: np.ndarray) -> np.ndarray:
    """h = ∂u/∂X (..., ng, 2, 2) at the Gauss points of displacements u (..., nn, 2)."""
    from femdem_cli.fem.assembly import step_geometry

    geo = step_geometry(mesh.nodes, mesh.elements)
    h = np.einsum("...eai,egaj->...egij", u[..., mesh.elements, :], geo.grad_n)
    return h.reshape(*u.shape[:-2], -1, 2, 2)


def call_strain(h: np.ndarray) -> np.ndarray:
    """The strain (...,) an explicit REV call of increment h (..., 2, 2) is paced by
    (``resident._ceil_steps``, before its ceiling): the major compressive strain of sym(h), or
    the major extension over the allowance when that is larger."""
    from femdem_cli.dem.resident import EXTENSION_ALLOWANCE

    lam = np.linalg.eigvalsh(0.5 * (h + np.swapaxes(h, -1, -2)))
    return np.maximum(np.maximum(-lam[..., 0], lam[..., 1] / EXTENSION_ALLOWANCE), 0.0)


def particle_steps_per_strain(revs: dict[str, RevState], mat: DemParams, mesh, labels,
                              IN: float) -> np.ndarray:
    """(ng,) grains / (rate dt) of each Gauss point's REV: its DEM work per unit strain."""
    gp_labels = np.asarray(labels, dtype=object)[element_of_gauss_point(mesh)]
    w = np.zeros(len(gp_labels))
    for name, st in revs.items():
        rate = inertial_rate(IN, st.mean_diameter(), mat.density, mat.pressure)
        w[gp_labels == name] = st.n / (rate * time_step(st.radius, mat))
    return w


def net_floor_particle_steps(revs: dict[str, RevState], mat: DemParams, mesh, labels,
                             u: np.ndarray, IN: float) -> float:
    """Σ over Gauss points of grains × the DEM steps of their *net* strain at displacement u
    (nn, 2), by the explicit call's own rule (:func:`call_strain`) in one go: the least DEM
    work that strains every REV to where the run left it, whatever path it took."""
    return float(np.sum(call_strain(displacement_gradients(mesh, u))
                        * particle_steps_per_strain(revs, mat, mesh, labels, IN)))


def localised_run(revs: dict[str, RevState], mat: DemParams, lazy: LazyOptions | None,
                  workers: int, nx: int = NX, ny: int = NY, strain: float = STRAIN,
                  IN: float = IN, weak: tuple[int, int] = WEAK_ELEMENT,
                  options: ExplicitOptions | None = None,
                  reporter: Reporter = SILENT) -> dict:
    """One explicit run of the localised specimen; rows (dict of (k,) arrays), the last row's
    deviatoric strain per Gauss point, the cost."""
    mesh = rectangle_mesh(1.0, 2.0, nx, ny)
    labels = element_labels(nx, ny, weak)
    m = {name: measures(st, mat) for name, st in revs.items()}
    point = PointParams(IN=IN)

    def executor(states):
        return make_executor("process" if workers > 1 else "serial", states, mat, point,
                             workers)

    law = DemLaw(dict(revs), {k: np.asarray(v["stress"]) for k, v in m.items()},
                 {k: float(v["cn"]) for k, v in m.items()}, executor)
    law = law if lazy is None else LazyLaw(law, lazy)
    rows = []
    try:
        t0 = time.perf_counter()
        sim = ExplicitSimulation(mesh, labels, law, 1.0, "smooth",
                                 options or ExplicitOptions())
        rows.append(sim.initial_record())
        status, cause = sim.run(strain * mesh.height, rows.append)
        wall = time.perf_counter() - t0
        particle_steps = law.particle_steps
    finally:
        law.close()
    s = {k: np.array([r.scalars.get(k, np.nan) for r in rows]) for k in rows[-1].scalars}
    dev = rows[-1].gp_dev_strain
    el = element_of_gauss_point(mesh)
    by_element = np.bincount(el, weights=dev) / np.bincount(el)
    weak_index = weak[1] * nx + weak[0]
    rank = int(1 + np.count_nonzero(by_element > by_element[weak_index]))
    peak = int(np.argmax(s["q_over_p"]))
    past = np.arange(len(s["q_over_p"])) > peak
    floor = floor_particle_steps(revs, mat, labels, float(s["axial_strain"][-1]), IN)
    net = net_floor_particle_steps(revs, mat, mesh, labels, rows[-1].displacement, IN)
    out = {"status": status, "cause": cause, "wall_s": wall, "particle_steps": particle_steps,
           "floor_particle_steps": floor, "floor_ratio": particle_steps / floor,
           "net_floor_particle_steps": net, "net_floor_ratio": particle_steps / net,
           "peak_q_over_p": float(s["q_over_p"][peak]),
           "peak_strain": float(s["axial_strain"][peak]),
           "strain": float(s["axial_strain"][-1]), "weak_element_rank": rank,
           "elements": nx * ny,
           "sign_flip_share_past_peak": float(np.nanmean(s["sign_flip_share"][past]))
           if past.any() else np.nan,
           "dem_steps_per_call_past_peak": float(np.nanmean(s["dem_steps_per_call"][past]))
           if past.any() else np.nan}
    if lazy is not None:
        out["lazy_share_past_peak"] = float(np.nanmean(s["lazy_share"][past])) \
            if past.any() else np.nan
        out["lazy_error_max"] = float(np.nanmax(s["lazy_error_max"])) \
            if np.isfinite(s["lazy_error_max"]).any() else np.nan
        out["shard_imbalance_mean"] = float(np.nanmean(s["shard_imbalance"]))
    reporter.log(f"localised {nx}x{ny}{' lazy' if lazy else ''}: {status} to "
                 f"{out['strain']:.4g} in {wall:.1f} s, {out['floor_ratio']:.3f} x floor, weak "
                 f"element rank {rank}/{nx * ny}")
    return {"summary": out, "rows": s, "dev_strain": dev}


def rms_against(rows: dict, ref: dict) -> float:
    """RMS of q/p of ``rows`` against ``ref`` at ref's strains (linear interpolation), over
    ref's peak."""
    q = np.interp(ref["axial_strain"], rows["axial_strain"], rows["q_over_p"])
    return float(np.sqrt(np.mean((q - ref["q_over_p"]) ** 2)) / np.max(ref["q_over_p"]))


def run_localised_bench(quick: bool = False, reporter: Reporter = SILENT) -> dict:
    workers = os.cpu_count() or 1
    n, nx, ny, strain = (40, 1, 2, 0.001) if quick else (100, NX, NY, STRAIN)
    weak = (0, 0) if quick else WEAK_ELEMENT
    reporter.log(f"bench: localised specimen ({n}-disk REVs, {nx}x{ny})")
    revs, mat = localised_revs(n)
    full = localised_run(revs, mat, None, workers, nx, ny, strain, weak=weak, reporter=reporter)
    lazy = localised_run(revs, mat, LAZY, workers, nx, ny, strain, weak=weak,
                         reporter=reporter)
    return {"explicit_localised": full["summary"], "explicit_localised_lazy": lazy["summary"],
            "explicit_localised_floor_ratio": full["summary"]["floor_ratio"],
            "explicit_localised_floor_ratio_target": 1.3,
            "explicit_localised_lazy_floor_ratio": lazy["summary"]["floor_ratio"],
            "explicit_localised_lazy_floor_ratio_target": 0.6,
            "explicit_localised_lazy_rms": rms_against(lazy["rows"], full["rows"])}
