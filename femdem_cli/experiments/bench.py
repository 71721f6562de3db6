"""``femdem bench``: the performance figures of SPEC section 13, as medians of repeats.

* ``dem_step_us``: microseconds per DEM step of one dense 400-disk REV with mu = 0.5 being
  sheared, one thread, the time loop inside numba;
* ``dem_step_us_by_n``: the same for 400, 1600 and 6400 disks (the 400-disk REV tiled 2 x 2
  and 4 x 4: the same packing, so the same contacts per grain) and
  ``dem_step_ns_per_particle_by_n`` / ``dem_step_per_particle_ratio`` (largest over 400);
  ``single_rev_vs_step_ratio`` (rev_point's REV-steps per second over 1 / dem_step) and
  ``dem_step_repeat_ratio`` (the size series' first figure over dem_step): the same speed
  measured twice, about 1 on a quiet machine;
* ``batched_rev_steps_per_s`` (16 and 200 REVs, all cores, numba prange over REVs) and the
  ``parallel_efficiency`` = throughput on all threads / (threads x throughput on one), the
  median over rounds that time the two back to back;
  ``batch_cost_ratio_200``: one thread's cost per REV-step of the 200-REV batch over that of
  the same call on one REV;
* ``load_average_before`` / ``_after``: os.getloadavg() around the DEM figures (a figure taken
  while other processes held the cores is recognisable: efficiency halves then);
* ``fe_iteration_ms``: FE assembly + solve of the 5 x 10 mesh;
* ``dem_biaxial_8pct_s``: wall time of one paper-size DEM biaxial test (IN 1e-4, to 8%);
* ``rev_call_ms``: the REV call of ``paper_fem_dem_estimate`` in ms; the coupled figures
  (``fem_dem_iterations_per_s``,
  ``paper_scale_estimate_h`` from a real 5 x 10 run, ``state_transfer``):
  ``experiments/bench_coupled.py``; the explicit scheme's (``explicit_paper_scale_min``,
  ``explicit_floor_ratio``, ``explicit_overhead_fraction``, ``explicit_call_profile``):
  ``experiments/bench_explicit.py``; past the peak (``explicit_localised_floor_ratio`` and
  its lazy twin, from a real localised 4 × 8 run to 3 %): ``experiments/bench_localised.py``.
``quick`` shrinks everything (100 disks, one repeat, 0.5% strain) for smoke tests.
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import llvmlite.binding as ll
import numba
import numpy as np

from femdem_cli.dem import protocols
from femdem_cli.dem.codegen import host_features
from femdem_cli.dem.prepare import Preparation, prepare
from femdem_cli.dem.rev import PointParams, rev_point_batch
from femdem_cli.dem.state import DemParams, Packed, RevState
from femdem_cli.progress import SILENT, Reporter


def _machine() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    # what the kernels were compiled for: the widest vectors and the CPU LLVM tuned for (the
    # same figures differed by ~1.2x between an AVX-512 Intel and an AVX2 AMD core)
    feats = host_features()
    isa = "avx512" if "+avx512f" in feats else "avx2" if "+avx2" in feats else "sse"
    return {"cpu": cpu, "cores": os.cpu_count(), "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "platform": platform.platform(),
            "llvm_cpu": numba.config.CPU_NAME or ll.get_host_cpu_name(), "vector_isa": isa,
            "cpu_features_set": numba.config.CPU_FEATURES is not None,
            # some rounds of two threads of one process ran 10-40 % slow here on some days
            # (two processes did not), bound threads less often: a figure says which it had
            "omp_binding": {k: os.environ.get(k) for k in ("OMP_PROC_BIND", "OMP_PLACES")}}


def bench_rev(n: int, seed: int = 2016) -> tuple[RevState, DemParams]:
    """A dense REV of n disks prepared by the paper protocol, with the test friction 0.5."""
    mat = DemParams()
    st, _, _ = prepare(np.random.default_rng(seed), Preparation(n_particles=n), mat, keep_stages=False)
    return st, mat


def dem_step_us(st: RevState, mat: DemParams, steps: int, repeats: int,
                shear_per_step: float = 5.0e-8) -> float:
    """Median microseconds per step while shearing at a constant rate (numba, one thread)."""
    times = []
    h = np.array([[0.0, shear_per_step * steps], [0.0, 0.0]])
    numba.set_num_threads(1)
    for r in range(repeats + 1):
        pk = Packed(st.copy(), mat)
        t0 = time.perf_counter()
        status, _ = protocols.apply_h(pk.st, pk.prm, h, steps)
        if status != 0:
            raise RuntimeError(f"bench: the sheared REV failed: status {status}")
        if r > 0:  # the first run warms up (and compiles when the cache is cold)
            times.append((time.perf_counter() - t0) / steps * 1e6)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return float(np.median(times))


def _rates(run, thread_counts: tuple[int, ...], repeats: int) -> list[list[float]]:
    """REV-steps per second of ``run()`` (-> its total steps), for each numba thread count in
    turn, ``repeats`` rounds after a warm one: rates[t][r]. The counts alternate within a
    round, so a ratio of two of them is taken a moment apart (measured back to back, one
    thread's rate drifted by up to 10 % between blocks and the efficiency read 0.87-1.04)."""
    rates: list[list[float]] = [[] for _ in thread_counts]
    try:
        for r in range(repeats + 1):
            for t, threads in enumerate(thread_counts):
                numba.set_num_threads(threads)
                t0 = time.perf_counter()
                steps = run()
                wall = time.perf_counter() - t0
                if r > 0:
                    rates[t].append(steps / wall)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return rates


def _throughput_point(steps: int) -> PointParams:
    return PointParams(IN=1e-4, LE=5, min_iterations=steps, max_iterations=steps // 2,
                       check_every=max(1, steps // 4))


def batched_throughput(st: RevState, mat: DemParams, batch: int, steps: int, threads: int,
                       repeats: int) -> dict:
    """REV-steps per second of rev_point_batch on one and on ``threads`` numba threads (medians)
    and the parallel efficiency, the median of the ratios of each round."""
    point = _throughput_point(steps)
    states = [st] * batch
    hs = 1e-5 * np.random.default_rng(0).standard_normal((batch, 2, 2))
    one, allc = _rates(lambda: sum(s.steps for s in rev_point_batch(states, hs, mat, point)[2]),
                       (1, threads), repeats)
    eff = [a / (threads * o) for o, a in zip(one, allc)]
    return {"one": float(np.median(one)), "all": float(np.median(allc)),
            "efficiency": float(np.median(eff))}


def paper_fem_dem_estimate(st: RevState, mat: DemParams, threads: int, efficiency: float,
                           quick: bool) -> dict:
    """Wall time of the paper-scale homogeneous FEM x DEM run estimated from one measured REV call.

    Assumptions (the paper's settings, SPEC 13): 200 Gauss points, IN 1e-4, LE 2 with 10 000
    minimum iterations per call, 8% axial strain in steps of 5e-4 top displacement on H = 2
    (320 steps), 3 Newton iterations per step, 3 extra perturbation runs per point in each of the
    first 10 steps, the REV calls spread over all cores at the measured parallel efficiency.
    """
    from femdem_cli.dem.rev import rev_point

    point = PointParams(IN=1e-4, LE=2, min_iterations=10_000, max_iterations=200_000)
    h = np.array([[1.0e-4, 0.0], [0.0, -2.5e-4]])   # one step's strain at a Gauss point
    if quick:
        point = PointParams(IN=1e-3, LE=1, min_iterations=500, max_iterations=2000)
    rev_point(st, h, mat, point)  # warm (loads the compiled kernel)
    times = []
    for _ in range(1 if quick else 5):
        t0 = time.perf_counter()
        _, _, stats = rev_point(st, h, mat, point)
        times.append(time.perf_counter() - t0)
    call_s = float(np.median(times))
    steps, iters, gps = 320, 3, 200
    calls = gps * (steps * iters + 10 * 3)  # 3: DemLaw's forward differences (rev_law.py)
    return {"rev_call_s": call_s, "rev_call_steps": stats.steps,
            "rev_call_equilibrium_reached": stats.equilibrium_reached,
            "fem_dem_paper_calls": calls,
            "fem_dem_paper_estimate_h": calls * call_s / (threads * min(efficiency, 1.0)) / 3600.0,
            "fem_dem_paper_target_h": 2.0}


def tiled(st: RevState, k: int) -> RevState:
    """The periodic REV repeated k x k times (k^2 n grains, the cell k times larger)."""
    shifts = np.array([(a, b) for a in range(k) for b in range(k)], dtype=float)
    s = ((st.s[None, :, :] + shifts[:, None, :]) / k).reshape(-1, 2)
    out = RevState.new(np.tile(st.radius, k * k), s, k * st.hc)
    out.v[:] = np.tile(st.v, (k * k, 1))
    out.w[:] = np.tile(st.w, k * k)
    return out


def dem_step_by_n(st: RevState, mat: DemParams, tiles: tuple[int, ...], steps: int,
                  repeats: int) -> dict:
    """dem_step_us of the REV tiled k x k for each k: {n: us}, ns per particle-step, ratio."""
    by_n, per_particle = {}, {}
    for k in tiles:
        big = tiled(st, k)
        us = dem_step_us(big, mat, max(200, steps // (k * k)), repeats)
        by_n[str(big.n)] = us
        per_particle[str(big.n)] = 1e3 * us / big.n
    first, last = per_particle[str(st.n * tiles[0] ** 2)], per_particle[str(st.n * tiles[-1] ** 2)]
    return {"dem_step_us_by_n": by_n, "dem_step_ns_per_particle_by_n": per_particle,
            "dem_step_per_particle_ratio": last / first, "dem_step_per_particle_ratio_target": 1.5}


def single_rev_throughput(st: RevState, mat: DemParams, steps: int, repeats: int) -> float:
    """REV-steps per second of rev_point on one thread with the batch bench's point settings."""
    from femdem_cli.dem.rev import rev_point

    point = _throughput_point(steps)
    h = 1e-5 * np.random.default_rng(0).standard_normal((2, 2))
    return float(np.median(_rates(lambda: rev_point(st, h, mat, point)[2].steps, (1,),
                                  repeats)[0]))


def dem_keys(st: RevState, mat: DemParams, quick: bool, repeats: int,
             reporter: Reporter = SILENT) -> dict:
    """The DEM engine's figures of SPEC 13 (step time, scaling with n, batches)."""
    res: dict = {"load_average_before": list(os.getloadavg())}
    res["rev_contacts_pairs"] = int(Packed(st.copy(), mat).npair[0])
    reporter.log("bench: DEM step")
    res["dem_step_us"] = dem_step_us(st, mat, 2000 if quick else 20000, repeats)
    res["dem_step_target_us"] = 6.0
    reporter.log("bench: DEM step against the number of grains")
    res.update(dem_step_by_n(st, mat, (1, 2) if quick else (1, 2, 4), 2000 if quick else 20000,
                             repeats))
    threads = numba.config.NUMBA_NUM_THREADS
    res["threads"] = threads
    for batch in ((4,) if quick else (16, 200)):
        steps = 200 if quick else (2000 if batch == 16 else 400)
        reporter.log(f"bench: batched {batch} REVs")
        rates = batched_throughput(st, mat, batch, steps, threads, repeats)
        res[f"batched_rev_steps_per_s_{batch}"] = rates["all"]
        res[f"batched_rev_steps_per_s_{batch}_1thread"] = rates["one"]
        res[f"parallel_efficiency_{batch}"] = rates["efficiency"]
    big = 4 if quick else 200
    res["batched_rev_steps_per_s"] = res[f"batched_rev_steps_per_s_{big}"]
    res["parallel_efficiency"] = res[f"parallel_efficiency_{big}"]
    res["parallel_efficiency_target"] = 0.9
    single = single_rev_throughput(st, mat, 200 if quick else 400, repeats)
    res["single_rev_steps_per_s_1thread"] = single
    res["batch_cost_ratio"] = single / res[f"batched_rev_steps_per_s_{big}_1thread"]
    res["batch_cost_ratio_target"] = 1.1
    # the same REV's speed measured twice by other code (a bare engine step and REV calls
    # through rev_point; the engine step again in the size series): reported, not asserted,
    # since on a shared machine either can be taken while other processes hold the cores
    res["single_rev_vs_step_ratio"] = single * res["dem_step_us"] / 1e6
    res["dem_step_repeat_ratio"] = res["dem_step_us_by_n"][str(st.n)] / res["dem_step_us"]
    res["rev_state_bytes"] = int(sum(a.nbytes for a in st.to_arrays().values()))
    res["rev_state_target_bytes"] = 100_000
    res["load_average_after"] = list(os.getloadavg())
    return res


def run_bench(out: Path | None, quick: bool = False, reporter: Reporter = SILENT) -> dict:
    from femdem_cli.config.dem_biaxial import DemBiaxialConfig
    from femdem_cli.experiments.bench_fe import bench_fe
    from femdem_cli.experiments.dem_biaxial import biaxial_one

    n = 100 if quick else 400
    repeats = 1 if quick else 5
    res: dict = {"machine": _machine(), "quick": quick, "n_particles": n}
    reporter.log(f"bench: preparing a {n}-disk REV")
    st, mat = bench_rev(n)
    res.update(dem_keys(st, mat, quick, repeats, reporter))
    res["machine"]["threading_layer"] = numba.threading_layer()  # known after a parallel call
    threads = res["threads"]
    reporter.log("bench: REV point operation")
    res.update(paper_fem_dem_estimate(st, mat, threads, res["parallel_efficiency"], quick))
    reporter.log("bench: FE iteration")
    res.update(bench_fe(repeats=repeats, iterations=5 if quick else 20))
    reporter.log("bench: DEM biaxial test")
    strain = 0.005 if quick else 0.08
    cfg = DemBiaxialConfig(IN=1e-4, max_axial_strain=strain, sample_every=strain / 50).model_dump(mode="json")
    matd = {k: getattr(mat, k) for k in ("kn", "kt", "friction", "damping", "density", "pressure")}
    r = biaxial_one(("bench", st.to_arrays(), matd, cfg))
    res["dem_biaxial_strain"] = strain
    res["dem_biaxial_8pct_s" if not quick else "dem_biaxial_s"] = r["wall_time"]
    res["dem_biaxial_steps"] = r["dem_steps"]
    reporter.log("bench: coupled FEM x DEM run")
    from femdem_cli.experiments.bench_coupled import run_coupled_bench

    res.update(run_coupled_bench(st, mat, quick, reporter))
    reporter.log("bench: explicit FEM x DEM run")
    from femdem_cli.experiments.bench_explicit import run_explicit_bench

    res.update(run_explicit_bench(st, mat, r["wall_time"], r["dem_steps"], quick, reporter))
    reporter.log("bench: explicit FEM x DEM run past the peak")
    from femdem_cli.experiments.bench_localised import run_localised_bench

    res.update(run_localised_bench(quick, reporter))
    res["rev_call_ms"] = 1e3 * res["rev_call_s"]   # the REV call timed above, in ms
    res["paper_scale_target_h"] = 2.0
    res["load_average_end"] = list(os.getloadavg())
    if out is not None:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=2))
    return res
