"""Runner of ``dem-biaxial``: the pure DEM biaxial test of each REV (paper section 5.1, Fig. 5).

The REV, given its test friction, first settles at sigma = -sigma0 I (servo on both axes) to
equilibrium level ``dem.LE``; then L_yy = -rate (inertial number IN),
sigma_xx servo-held at -sigma0 (or L_xx chosen so the cell area is constant), no shear rate,
up to ``max_axial_strain``. Reported per REV: the sampled curves, the peak q/sigma0 and its
strain, the residual (mean q/sigma0 over the last 2% of axial strain, or the last half of the
test when it is shorter than 4%), the achieved lateral-stress error, wall time and DEM steps.
REVs are ranked strong / weak by peak.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from femdem_cli import interrupts
from femdem_cli.config.dem_biaxial import DemBiaxialConfig
from femdem_cli.dem import engine, protocols
from femdem_cli.dem.equilibrium import CRITERIA, N_CRIT, coordination_number
from femdem_cli.dem.prepare import inertial_rate
from femdem_cli.dem.state import DemParams, Packed, RevState, time_step
from femdem_cli.dem.warmup import warm_up
from femdem_cli.errors import InputError
from femdem_cli.experiments.runner import BatchRun, run_batch
from femdem_cli.io.dem_biaxial_file import write_run, write_summary
from femdem_cli.io.outputs import check_writable
from femdem_cli.io.revs_file import load_revs
from femdem_cli.io.schema import TMP, attributes
from femdem_cli.progress import SILENT, Reporter
from femdem_cli.status import Status, is_completed, write as write_status

RESIDUAL_WINDOW = 0.02
SETTLE_MIN, SETTLE_MAX = 10_000, 200_000  # steps of the settling hold (Table I minimum)
# the settling servo: the preparation's defaults (prepare.Preparation), checks every 100 steps
SETTLE_GAIN, SETTLE_CHECK_EVERY, SETTLE_STRESS_TOL = 0.2, 100, 1e-3


def residual_window(max_strain: float) -> float:
    return RESIDUAL_WINDOW if max_strain >= 2 * RESIDUAL_WINDOW else 0.5 * max_strain


def biaxial_curves(samples: np.ndarray, radius: np.ndarray, pressure: float) -> dict:
    """Turn kernel samples (k, 6 + N_CRIT) into the stored curves."""
    eps = samples[:, 0]
    stress = np.stack([samples[:, 1], samples[:, 2], samples[:, 3], samples[:, 4]], 1).reshape(-1, 2, 2)
    area = samples[:, 5]
    crit = {name: samples[:, 6 + i] for i, name in enumerate(CRITERIA)}
    return {"axial_strain": eps, "q_over_p": (stress[:, 0, 0] - stress[:, 1, 1]) / pressure,
            "volumetric_strain": area / area[0] - 1.0, "stress": stress,
            "pf": np.pi * np.sum(radius ** 2) / area,
            "cn": coordination_number(crit["contacts"], crit["grains_in_contact"]),
            "sliding_fraction": crit["sliding_fraction"], "kinetic_energy": crit["kinetic_energy"]}


def peak_and_residual(eps: np.ndarray, q: np.ndarray, max_strain: float) -> dict:
    k = int(np.argmax(q))
    tail = eps >= eps[-1] - residual_window(max_strain) - 1e-12
    return {"peak_q": float(q[k]), "strain_at_peak": float(eps[k]),
            "residual_q": float(np.mean(q[tail]))}


def biaxial_one(task: tuple) -> dict:
    """One REV's test: a pure function of (label, state arrays, material, config)."""
    label, arrays, mat_dict, cfg_dict = task
    cfg = DemBiaxialConfig.model_validate(cfg_dict)
    mat = DemParams(**mat_dict).with_(f_dt=cfg.dem.f_dt, integrator=cfg.dem.integrator)
    st = RevState.from_arrays(arrays)
    with interrupts.deferred():  # a Ctrl-C inside numba's compiler can crash the process
        warm_up(mat.integrator)
    t0 = time.perf_counter()
    pk = Packed(st, mat)
    rate = inertial_rate(cfg.IN, st.mean_diameter(), mat.density, mat.pressure)
    # settle at sigma = -sigma0 I with the test friction to level dem.LE before loading; with
    # free shear the shear stress the REV carries at rest is released here too (released in the
    # first loading steps instead, it kicks the lateral servo past its 1 % on small REVs)
    crit0, sig0 = np.zeros(N_CRIT), np.zeros((2, 2))
    settle = protocols.make_hold(
        mask=protocols.AXES_AND_SHEAR if cfg.shear == "free" else protocols.BOTH_AXES, target=-mat.pressure * np.eye(2), gain=SETTLE_GAIN,
        ki=SETTLE_GAIN / 100.0, max_rate=rate, level=cfg.dem.LE, min_steps=SETTLE_MIN,
        max_steps=SETTLE_MAX, check_every=SETTLE_CHECK_EVERY, stress_tol=SETTLE_STRESS_TOL)
    status0, steps0, settled = protocols.relax(pk.st, pk.prm, settle, crit0, sig0)
    engine.raise_if_stopped(status0)  # a signal, not a failed test
    if status0 != engine.OK:
        return {"label": label, "status": Status.FAILED.value, "cause": engine.STATUS_TEXT[int(status0)],
                "dem_steps": int(steps0), "particle_steps": int(steps0) * st.n,
                "wall_time": time.perf_counter() - t0, "lateral_error_max": np.nan,
                "lateral_error_mean": np.nan, "lateral_error_max_at": np.nan,
                "shear_error_max": np.nan, "shear_error_mean": np.nan, "settled": False,
                "curves": None, "peak_q": np.nan, "strain_at_peak": np.nan, "residual_q": np.nan}
    cap = int(np.floor(cfg.max_axial_strain / cfg.sample_every + 1e-9)) + 2
    samples = np.zeros((cap, 6 + N_CRIT))
    err = np.zeros(6)
    status, steps, ns = protocols.biaxial(
        pk.st, pk.prm, rate, cfg.lateral == "constant_volume", cfg.shear == "free",
        -mat.pressure, cfg.servo_gain,
        cfg.servo_rate_factor * rate, cfg.max_axial_strain,
        cfg.sample_every, samples, err)
    engine.raise_if_stopped(status)
    wall = time.perf_counter() - t0
    if cfg.lateral == "constant_volume":  # the lateral stress is free: no servo error
        err[:4] = np.nan
    if cfg.shear == "fixed":  # the shear stress is free: no servo error
        err[4:] = np.nan
    steps += steps0
    res = {"label": label, "status": (Status.COMPLETED if status == engine.OK else Status.FAILED).value,
           "cause": engine.STATUS_TEXT[int(status)], "dem_steps": int(steps),
           "particle_steps": int(steps) * st.n, "wall_time": wall, "settled": bool(settled),
           "lateral_error_max": float(err[0]), "lateral_error_mean": float(err[1]),
           "lateral_error_max_at": float(err[3]), "shear_error_max": float(err[4]),
           "shear_error_mean": float(err[5])}
    if ns < 2:
        res.update(status=Status.FAILED.value, curves=None, peak_q=np.nan, strain_at_peak=np.nan,
                   residual_q=np.nan)
        return res
    curves = biaxial_curves(samples[:ns], st.radius, mat.pressure)
    res["curves"] = curves
    res.update(peak_and_residual(curves["axial_strain"], curves["q_over_p"], cfg.max_axial_strain))
    return res


RESULT_ATTRS = ("peak_q", "strain_at_peak", "residual_q", "wall_time", "dem_steps",
                "particle_steps", "lateral_error_max", "lateral_error_mean", "shear_error_max",
                "shear_error_mean", "status", "cause", "settled")


def _write_item(f, label: str, r: dict, meta: dict) -> None:
    attrs = {k: r[k] for k in RESULT_ATTRS}
    attrs.update(meta)
    if r["curves"] is None:  # failed before two samples: its cause is all there is to keep
        g = f["failures"].require_group(label)
        for k, v in attrs.items():
            g.attrs[k] = v
        return
    write_run(f["runs"], label, r["curves"], attrs)


def _finish(f, order: list[str]) -> list[dict]:
    """Ranking, summary and status from what the file holds, in the config's label order."""
    groups = {**{n: f["failures"][n] for n in f["failures"]},
              **{n: f["runs"][n] for n in f["runs"] if not n.startswith(TMP)}}
    runs = []
    for label in order:
        r = attributes(groups[label].attrs)
        r["label"] = label
        r["has_curves"] = label in f["runs"]
        runs.append(r)
    good = [r for r in runs if is_completed(r["status"])]  # "ok" in older files
    strong = max(good, key=lambda r: r["peak_q"])["label"] if good else ""
    weak = min(good, key=lambda r: r["peak_q"])["label"] if good else ""
    for r in runs:
        r["rank"] = "strong" if r["label"] == strong else ("weak" if r["label"] == weak else "")
        groups[r["label"]].attrs["rank"] = r["rank"]
    if "summary" in f:
        del f["summary"]
    write_summary(f, [r for r in runs if r["has_curves"]])
    f.attrs["strong"] = strong
    f.attrs["weak"] = weak
    write_status(f.attrs, Status.COMPLETED if len(good) == len(runs) else Status.PARTIAL, "")
    f.attrs["failures"] = "; ".join(f"{r['label']}: {r['cause']}" for r in runs
                                    if not is_completed(r["status"]))
    return runs


def run_dem_biaxial(cfg: DemBiaxialConfig, out: Path, *, revs: Path | str | None = None,
                    overwrite: bool = False, resume: bool = False,
                    reporter: Reporter = SILENT) -> list[dict]:
    """Test the REVs named by cfg.labels (all when None); write dem_biaxial.h5, each test as it
    finishes. ``resume`` continues an interrupted file, skipping finished tests."""
    out = Path(out)
    src = revs if revs is not None else cfg.revs
    if src is None:
        raise InputError("dem-biaxial: no REV file: set `revs:` in the config or pass --revs")
    # before reading the REVs
    check_writable(out, overwrite or resume, inputs=[src], kind="dem_biaxial")
    loaded = load_revs(src, cfg.labels)
    cfg_dict = cfg.model_dump(mode="json")
    tasks, meta = {}, {}
    for label, st, mat, attrs in loaded:
        mat_dict = {k: getattr(mat, k) for k in ("kn", "kt", "friction", "damping", "density", "pressure")}
        tasks[label] = (label, st.to_arrays(), mat_dict, cfg_dict)
        meta[label] = {"rev_pf": float(attrs.get("pf", np.nan)), "rev_cn": float(attrs.get("cn", np.nan)),
                       "rev_rs": float(attrs.get("rs", np.nan))}
    order = list(tasks)
    warnings = _sampling_warnings(cfg, loaded)
    for w in warnings:
        reporter.warn(w)

    def failure(f, runs: list[dict]) -> str | None:
        bad = [r for r in runs if not is_completed(r["status"])]
        return f"{out}: " + "; ".join(f"{r['label']}: {r['cause']}" for r in bad) if bad else None

    spec = BatchRun(
        kind="dem_biaxial", cfg=cfg, inputs={"revs": src}, groups=("runs", "failures"),
        attrs={"source": str(src), "warnings": "\n".join(warnings)}, items=tasks,
        work=biaxial_one,
        write=lambda f, label, r: _write_item(f, label, r, meta[label]),
        summarise=lambda f: _finish(f, order), failure=failure, executor=cfg.executor,
        title="dem-biaxial", noun="tests done",
        info=lambda r: f"{r['label']}: peak {r['peak_q']:.3f} ({r['status']})")
    return run_batch(spec, out, overwrite=overwrite, resume=resume, reporter=reporter)


def _sampling_warnings(cfg: DemBiaxialConfig, loaded) -> list[str]:
    """advice.sampling_warning for the REV with the largest strain per time step."""
    from femdem_cli.experiments.advice import sampling_warning

    per_step = 0.0
    for _, st, mat, _ in loaded:
        m = mat.with_(f_dt=cfg.dem.f_dt, integrator=cfg.dem.integrator)
        rate = inertial_rate(cfg.IN, st.mean_diameter(), m.density, m.pressure)
        per_step = max(per_step, rate * time_step(st.radius, m))
    w = sampling_warning(cfg.sample_every, per_step) if per_step > 0 else None
    return [w] if w else []


def summary_markdown(runs: list[dict]) -> str:
    lines = ["| REV | peak q/σ0 | ε_a at peak | residual q/σ0 | lateral err max / mean | rank | wall s |",
             "|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['label']} | {r['peak_q']:.3f} | {r['strain_at_peak']:.4f} | "
                     f"{r['residual_q']:.3f} | {100 * r['lateral_error_max']:.2f}% / "
                     f"{100 * r['lateral_error_mean']:.3f}% | {r.get('rank', '')} | {r['wall_time']:.1f} |")
    return "\n".join(lines) + "\n"
