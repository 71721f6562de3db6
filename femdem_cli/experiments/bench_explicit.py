"""The explicit scheme's figures of ``femdem bench`` (SPEC §13, §7b).

A real explicit run of the paper's size — the 5 × 10 mesh, 200 Gauss points, each a copy of the
bench's 400-disk REV, IN 1e-4, the default executor on all cores, the shipped explicit
numerics — over a first part of the strain (``STRAIN``), and a pure DEM biaxial test of the same
REV over the same strain, timed in the same bench:

* ``explicit_paper_scale_min``: the run's wall time to its strain plus the rest to 8 % at its
  cost past the platen's ramp (wall time per particle-step × particle-steps per unit strain of
  the rows after ``PROJECT_FROM``);
* ``explicit_floor_s``: the floor of any FEM×DEM scheme with these REVs: 200 × one REV's pure
  DEM test to 8 % (``dem_biaxial_8pct_s``, timed by the caller) / cores, the test's time
  scaled to its loading steps (ε / (rate dt): the test first settles the REV at rest, ~1e4
  steps that no FEM×DEM REV call repeats);
  ``explicit_floor_ratio`` = projected / floor; ``explicit_floor_ratio_measured`` the same
  over the measured strain alone (the DEM test timed to that strain here);
* ``explicit_overhead_fraction``: 1 − (seconds in the compiled DEM kernel, summed over
  workers) / (wall × workers): FE, the law's frames, IPC, rows and load imbalance together;
* ``explicit_call_profile``: per macro step, where the time went (ms);
* ``explicit_call_overhead_fraction``: one REV call alone — 200 copies of the REV on all cores,
  each strained by the same increment of ``CALL_STEPS`` DEM steps, median of
  ``CALL_REPEATS`` calls — 1 − (the slowest shard's kernel time) / (the call's wall time):
  packing, Python and IPC, without the run's load imbalance between shards.
``quick``: the 1 × 2 mesh and the caller's small REV to 0.2 %.
"""

from __future__ import annotations

import os
import time

import numpy as np

from femdem_cli.dem.rev import PointParams
from femdem_cli.dem.state import DemParams, RevState
from femdem_cli.experiments.bench_coupled import _law
from femdem_cli.fem.explicit import ExplicitOptions, ExplicitSimulation
from femdem_cli.fem.mesh import rectangle_mesh
from femdem_cli.progress import SILENT, Reporter

CALL_STEPS, CALL_REPEATS = 20, 50
STRAIN = 0.006          # measured part of the run (the ramp ends at 1e-3)
PROJECT_FROM = 0.002    # rows past this strain set the cost per unit strain
TARGET_MIN = 15.0


def explicit_run(st: RevState, mat: DemParams, workers: int, nx: int, ny: int, strain: float,
                 IN: float, reporter: Reporter = SILENT) -> dict:
    from femdem_cli.dem.resident import ResidentBatch

    # compile (or load from the cache) the resident kernel here, so that workers only load it
    ResidentBatch([st.copy()], mat, IN).advance(np.zeros((1, 2, 2)), rebuild=True)
    mesh = rectangle_mesh(1.0, 2.0, nx, ny)
    labels = np.full(mesh.n_elements, "bench", dtype=object)
    law = _law(st, mat, PointParams(IN=IN), workers)
    rows = []
    try:
        t0 = time.perf_counter()
        sim = ExplicitSimulation(mesh, labels, law, 1.0, "smooth",
                                 ExplicitOptions(row_every=2.5e-4))
        rows.append(sim.initial_record())
        status, cause = sim.run(strain * mesh.height, rows.append)
        wall = time.perf_counter() - t0
    finally:
        law.close()
    s = {k: np.array([r.scalars[k] for r in rows]) for k in rows[0].scalars}
    reporter.log(f"explicit {nx}x{ny}: {status} to {s['axial_strain'][-1]:.4g} in {wall:.1f} s, "
                 f"{int(s['macro_steps'].sum())} macro steps")
    return {"status": status, "cause": cause, "wall_s": wall, "rows": s,
            "kernel_s": law.kernel_time, "particle_steps": law.particle_steps,
            "gauss_points": mesh.n_gauss, "macro_steps": int(s["macro_steps"].sum())}


def call_overhead(st: RevState, mat: DemParams, workers: int, points: int, IN: float,
                  repeats: int = CALL_REPEATS) -> dict:
    """Wall time of one explicit REV call over ``points`` copies of ``st`` against the slowest
    shard's time in the compiled kernel (medians)."""
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step

    law = _law(st, mat, PointParams(IN=IN), workers)
    try:
        law.initial_state(np.full(points, "bench", dtype=object), 1.0)
        ex = law.executor
        step = inertial_rate(IN, st.mean_diameter(), mat.density, mat.pressure) * \
            time_step(st.radius, mat)
        h = np.tile(np.diag([0.4, -1.0]) * CALL_STEPS * step * (1 - 1e-9), (points, 1, 1))
        ex.advance(h, True, False)                        # warm: kernels loaded, lists built
        walls, kernels = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            parts = ex._call("advance", [(a, False, False) for (a,) in ex._split(h)])
            walls.append(time.perf_counter() - t0)
            kernels.append(max(float(p["kernel_s"].sum()) for p in parts))
        steps = int(parts[0]["steps"][0])
    finally:
        law.close()
    wall, kernel = float(np.median(walls)), float(np.median(kernels))
    return {"explicit_call_ms": 1e3 * wall, "explicit_call_kernel_ms": 1e3 * kernel,
            "explicit_call_steps": steps, "explicit_call_points": points,
            "explicit_call_overhead_fraction": 1.0 - kernel / wall,
            "explicit_call_overhead_target": 0.10}


def loading_fraction(st: RevState, mat: DemParams, IN: float, strain: float,
                     total_steps: int) -> float:
    """Share of a pure DEM biaxial test's steps that load it (the rest settle it first)."""
    from femdem_cli.dem.prepare import inertial_rate
    from femdem_cli.dem.state import time_step

    rate = inertial_rate(IN, st.mean_diameter(), mat.density, mat.pressure)
    return min(1.0, strain / (rate * time_step(st.radius, mat)) / total_steps)


def run_explicit_bench(st: RevState, mat: DemParams, dem_8pct_s: float, dem_8pct_steps: int,
                       quick: bool = False, reporter: Reporter = SILENT) -> dict:
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.experiments.dem_biaxial import biaxial_one

    workers = os.cpu_count() or 1
    nx, ny, strain, start, IN = (1, 2, 0.002, 0.001, 1e-3) if quick else (5, 10, STRAIN,
                                                                          PROJECT_FROM, 1e-4)
    run = explicit_run(st, mat, workers, nx, ny, strain, IN, reporter)
    s = run["rows"]
    ea, wall, ps = s["axial_strain"], s["wall_time"], s["dem_steps"]
    past = ea > start + 1e-12
    span = ea[past][-1] - ea[~past][-1]
    s_per_ps = wall[past].sum() / ps[past].sum()
    ps_per_strain = ps[past].sum() / span
    projected = run["wall_s"] + max(0.0, 0.08 - ea[-1]) * ps_per_strain * s_per_ps
    # the pure DEM floor over the measured strain, timed here
    cfg = DemBiaxialConfig(IN=IN, max_axial_strain=float(ea[-1]),
                           sample_every=float(ea[-1]) / 20).model_dump(mode="json")
    matd = {k: getattr(mat, k) for k in ("kn", "kt", "friction", "damping", "density", "pressure")}
    biaxial_one(("warm", st.to_arrays(), matd, dict(cfg, max_axial_strain=1e-4, sample_every=1e-5)))
    dem = biaxial_one(("bench", st.to_arrays(), matd, cfg))
    g = run["gauss_points"]
    floor_measured = g * dem["wall_time"] * loading_fraction(
        st, mat, IN, float(ea[-1]), dem["dem_steps"]) / workers
    floor = g * dem_8pct_s * loading_fraction(st, mat, 1e-4, 0.08, dem_8pct_steps) / workers
    steps = max(run["macro_steps"], 1)
    fe, mat_t = s["fe_time"].sum(), s["material_time"].sum()
    out = {
        "explicit_run": {k: v for k, v in run.items() if k != "rows"},
        "explicit_strain": float(ea[-1]),
        "explicit_paper_scale_min": projected / 60.0,
        "explicit_paper_scale_target_min": TARGET_MIN,
        "explicit_particle_steps_per_strain": ps_per_strain,
        "explicit_floor_particle_steps_per_strain": g * st.n * dem["dem_steps"] * loading_fraction(
            st, mat, IN, float(ea[-1]), dem["dem_steps"]) / float(ea[-1]),
        "explicit_floor_s": floor,
        "explicit_floor_ratio": projected / floor,
        "explicit_floor_ratio_target": 1.25,
        "explicit_floor_ratio_measured": run["wall_s"] / floor_measured,
        "explicit_dem_test_s": dem["wall_time"],
        "explicit_overhead_fraction": 1.0 - run["kernel_s"] / (run["wall_s"] * workers),
        "explicit_call_profile": {
            "macro_steps": steps,
            "ms_per_macro_step": 1e3 * run["wall_s"] / steps,
            "dem_kernel_ms": 1e3 * run["kernel_s"] / workers / steps,
            "law_call_ms": 1e3 * mat_t / steps,
            "law_outside_kernel_ms": 1e3 * (mat_t - run["kernel_s"] / workers) / steps,
            "fe_ms": 1e3 * fe / steps,
            "rest_ms": 1e3 * (run["wall_s"] - mat_t - fe) / steps,
        },
    }
    out.update(call_overhead(st, mat, workers, g, IN, 5 if quick else CALL_REPEATS))
    reporter.log(f"explicit: projected {out['explicit_paper_scale_min']:.1f} min to 8 %, floor "
                 f"ratio {out['explicit_floor_ratio']:.3f}, overhead "
                 f"{out['explicit_overhead_fraction']:.3f} (one call alone "
                 f"{out['explicit_call_overhead_fraction']:.3f})")
    return out
